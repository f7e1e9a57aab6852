//! The stability suite: scenes in assets/stability/ built where sampling methods fail (a tiny very
//! bright light, a huge dim light, a light just behind an occluder, a camera grazing a huge plane, the
//! Cornell box at scales 1e-3 and 1e4, sliver and degenerate triangles, coincident faces, a closed room
//! lit through a small opening). See assets/stability/README.md and manifest.json.
//!
//! For each scene: no non-finite sample, no ray cut by the traversal caps (every loop is bounded, so
//! the render finishes), and the image mean within 5 standard errors of the expected value, per
//! channel. The expected image is the scene's Mitsuba 3 reference, another scene's reference where the
//! answer must be the same (scale invariance, slivers, coincident faces), or the analytic image. The
//! standard error combines ours, sqrt(sum of the variance layer) / pixels, with the reference's, from
//! its _var.exr the same way. Pixels the manifest marks as hot (a sub-pixel light seen directly,
//! which no renderer converges at these spp) are left out of both means.

mod common;

use std::collections::BTreeMap;
use std::path::PathBuf;

use ashlight::integrator::{render_scene, RenderSettings};
use ashlight::output::Image;
use ashlight::scene::{load_gltf, LoadOptions};
use glam::Vec3;
use serde::Deserialize;

#[derive(Deserialize)]
struct Manifest {
    scenes: BTreeMap<String, Entry>,
}

#[derive(Deserialize, Clone)]
struct Entry {
    file: String,
    ashlight_args: Vec<String>,
    reference: String,
    reference_var: String,
    compare_to: String,
    #[serde(default)]
    hot_pixels: Vec<HotPixel>,
    analytic: Option<Analytic>,
}

#[derive(Deserialize, Clone)]
struct HotPixel {
    x: u32,
    y: u32,
}

#[derive(Deserialize, Clone)]
struct Analytic {
    sky: f32,
    plane: f32,
    horizon_row: u32,
    horizon_row_value: f32,
}

fn dir() -> PathBuf {
    common::repo_root().join("assets/stability")
}

fn manifest() -> Manifest {
    serde_json::from_slice(&std::fs::read(dir().join("manifest.json")).unwrap()).unwrap()
}

fn settings_from_args(args: &[String], spp: u32) -> RenderSettings {
    let mut s = RenderSettings { spp, aov: true, seed: 1, ..Default::default() };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let v = it.next().unwrap_or_else(|| panic!("{a} needs a value"));
        match a.as_str() {
            "--res" => {
                let (w, h) = v.split_once('x').unwrap();
                (s.width, s.height) = (w.parse().unwrap(), h.parse().unwrap());
            }
            "--max-depth" => s.max_depth = v.parse().unwrap(),
            "--rr-depth" => s.rr_depth = v.parse().unwrap(),
            "--background" => {
                let c: Vec<f32> = v.split(',').map(|x| x.parse().unwrap()).collect();
                s.background = Vec3::new(c[0], c[1], c[2]);
            }
            other => panic!("manifest argument {other} is not understood by the test"),
        }
    }
    s
}

/// Mean and standard error of the mean over the pixels not in `skip`, per channel.
fn masked_mean(img: &Image, var: Option<&[[f32; 3]]>, skip: &[usize]) -> ([f64; 3], [f64; 3]) {
    let mut mean = [0.0f64; 3];
    let mut v = [0.0f64; 3];
    let mut n = 0.0;
    for i in 0..img.pixels.len() {
        if skip.contains(&i) {
            continue;
        }
        n += 1.0;
        for c in 0..3 {
            mean[c] += img.pixels[i][c] as f64;
            if let Some(var) = var {
                v[c] += var[i][c] as f64;
            }
        }
    }
    (mean.map(|m| m / n), v.map(|x| x.sqrt() / n))
}

fn check(scene_key: &str, spp: u32) {
    let m = manifest();
    let e = m.scenes.get(scene_key).unwrap_or_else(|| panic!("{scene_key} not in the manifest")).clone();
    let scene = load_gltf(&dir().join(&e.file), &LoadOptions::default()).unwrap();
    let settings = settings_from_args(&e.ashlight_args, spp);
    let ctx = common::validated_context();
    let r = render_scene(&ctx, &scene, &settings).unwrap();
    assert_eq!(r.counters.nonfinite_samples, 0, "{scene_key}: non-finite samples");
    assert_eq!(r.counters.traversal_capped, 0, "{scene_key}: rays cut by the traversal caps");
    let aov = r.aov.unwrap();
    let skip: Vec<usize> = e.hot_pixels.iter().map(|h| (h.y * settings.width + h.x) as usize).collect();
    let (mean, se) = masked_mean(&r.image, Some(&aov.variance), &skip);

    let (expected, se_ref, source) = if e.compare_to == "analytic" {
        let a = e.analytic.as_ref().expect("analytic values");
        let mut img = r.image.clone();
        for y in 0..settings.height {
            let v = match y.cmp(&a.horizon_row) {
                std::cmp::Ordering::Less => a.sky,
                std::cmp::Ordering::Equal => a.horizon_row_value,
                std::cmp::Ordering::Greater => a.plane,
            };
            for x in 0..settings.width {
                img.pixels[(y * settings.width + x) as usize] = [v; 3];
            }
        }
        let (m, _) = masked_mean(&img, None, &skip);
        (m, [0.0; 3], "the analytic image".to_string())
    } else {
        let other = if e.compare_to == "self" { e.clone() } else { m.scenes[&e.compare_to].clone() };
        let reference = Image::read_exr(&dir().join(&other.reference)).unwrap();
        let ref_var = Image::read_exr(&dir().join(&other.reference_var)).unwrap();
        assert_eq!((reference.width, reference.height), (settings.width, settings.height));
        let (m, s) = masked_mean(&reference, Some(&ref_var.pixels), &skip);
        (m, s, format!("the Mitsuba reference of {}", other.file))
    };
    for c in 0..3 {
        let sigma = (se[c] * se[c] + se_ref[c] * se_ref[c]).sqrt();
        let z = (mean[c] - expected[c]) / sigma;
        eprintln!(
            "{scene_key} channel {c}: mean {:.6} vs {:.6} ({source}), se {:.2e} (ours) {:.2e} (reference), z {z:+.2}",
            mean[c], expected[c], se[c], se_ref[c]
        );
        assert!(z.abs() < 5.0, "{scene_key} channel {c}: {z:.2} standard errors from {source}");
    }
    common::assert_no_validation_messages(&ctx);
}

#[test]
fn tiny_very_bright_light() {
    check("tiny_light", 256);
}

#[test]
fn huge_dim_light() {
    check("huge_dim_light", 256);
}

#[test]
fn light_just_behind_an_occluder() {
    check("occluded_light", 1024);
}

#[test]
fn camera_grazing_a_huge_plane() {
    check("grazing_plane", 64);
}

#[test]
fn scale_1e_minus_3_equals_unit_box() {
    check("cornell_scale_1e-3", 256);
}

#[test]
fn scale_1e4_equals_unit_box() {
    check("cornell_scale_1e4", 256);
}

#[test]
fn sliver_and_degenerate_triangles_change_nothing() {
    check("cornell_slivers", 256);
}

#[test]
fn coincident_faces_change_nothing() {
    check("cornell_coincident", 256);
}

#[test]
fn closed_room_lit_through_a_small_opening() {
    check("small_opening", 1024);
}

#[test]
fn unit_box_matches_its_reference() {
    check("cornell_unit", 256);
}

/// A paired, much sharper check of the scenes that must equal the unit box: rendered with the same
/// seed, they trace the same random numbers through geometry that differs only by scale or
/// duplicated faces, so their image means differ by far less than the noise of either. Bound: 1e-4
/// relative per channel (measured: 6e-6 for the scales, 0 for the coincident faces). The sliver scene
/// is not paired: its extra triangles reorder the BVH and with it the emitter table, so the same
/// random number picks another light triangle and the noise decorrelates; the 5-sigma test above
/// covers it. Before ray offsets
/// were scaled with the scene, the 1e-3 box was 2.8e-3 too bright: the 5-sigma test above let that
/// pass (z = 1.6), this one does not.
#[test]
fn paired_renders_equal_the_unit_box() {
    let m = manifest();
    let ctx = common::validated_context();
    let render = |key: &str| {
        let e = &m.scenes[key];
        let scene = load_gltf(&dir().join(&e.file), &LoadOptions::default()).unwrap();
        let r = render_scene(&ctx, &scene, &settings_from_args(&e.ashlight_args, 64)).unwrap();
        assert_eq!(r.counters.nonfinite_samples, 0, "{key}");
        r.image.mean()
    };
    let unit = render("cornell_unit");
    for key in ["cornell_scale_1e-3", "cornell_scale_1e4", "cornell_coincident"] {
        let mean = render(key);
        for c in 0..3 {
            let rel = (mean[c] - unit[c]).abs() / unit[c];
            eprintln!("{key} channel {c}: {:.6} vs unit {:.6}: relative difference {rel:.1e}", mean[c], unit[c]);
            assert!(rel < 1e-4, "{key} channel {c} differs from the unit box by {rel:.2e} (same seed)");
        }
    }
    common::assert_no_validation_messages(&ctx);
}
