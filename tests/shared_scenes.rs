//! Every model in the external corpus (`ASHLIGHT_SCENES`, in CI `../shared/scenes`: Khronos samples and
//! others; skipped with a note when the variable is unset, failed when it names no folder) loads and
//! renders at 64x64 with a few spp, lit by a constant background where it has no emitter: no error,
//! no non-finite sample, no ray cut by a loop cap, and a warning for each feature it uses that
//! ashlight does not render yet (clearcoat, orthographic cameras...), never silence.

mod common;

use ashlight::integrator::{render_scene, RenderSettings};
use ashlight::scene::{load_gltf, LoadOptions};
use glam::Vec3;

fn models(corpus: &std::path::Path) -> Vec<std::path::PathBuf> {
    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if matches!(p.extension().and_then(|e| e.to_str()), Some("gltf" | "glb")) {
                out.push(p);
            }
        }
    }
    let mut v = Vec::new();
    walk(corpus, &mut v);
    v.sort();
    v
}

/// Features each model is known to use that are not rendered yet, as words its warnings must contain.
fn expected_warnings(name: &str) -> &'static [&'static str] {
    match name {
        "DamagedHelmet.glb" => &["occlusion textures"],
        "SpecularTest.glb" => &["KHR_materials_specular"],
        "Cameras.gltf" => &["orthographic"],
        "ClearCoatTest.glb" => &["KHR_materials_clearcoat"],
        _ => &[],
    }
}

#[test]
fn every_shared_model_loads_and_renders() {
    let Some(corpus) = common::scene_corpus("the external model corpus suite (tests/shared_scenes.rs)") else {
        return;
    };
    let ctx = common::validated_context();
    let list = models(&corpus);
    assert!(list.len() >= 15, "expected the shared model set, found {}", list.len());
    for path in list {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let scene = load_gltf(&path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        for w in expected_warnings(&name) {
            assert!(scene.warnings.iter().any(|l| l.contains(w)), "{name}: no warning about {w}: {:?}", scene.warnings);
        }
        let background = if scene.emissive_triangle_count() == 0 { Vec3::ONE } else { Vec3::ZERO };
        let settings = RenderSettings { width: 64, height: 64, spp: 2, background, ..Default::default() };
        let r = render_scene(&ctx, &scene, &settings).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        eprintln!(
            "{name}: {} triangles, {} warnings, mean {:.4}, {} rays",
            scene.triangles.len(),
            scene.warnings.len(),
            r.image.mean()[0],
            r.counters.total_rays()
        );
        assert_eq!(r.counters.nonfinite_samples, 0, "{name}: non-finite samples");
        assert_eq!(r.counters.traversal_capped, 0, "{name}: rays cut by the traversal caps");
        assert!(r.image.pixels.iter().all(|p| p.iter().all(|x| x.is_finite() && *x >= 0.0)), "{name}");
    }
    common::assert_no_validation_messages(&ctx);
}
