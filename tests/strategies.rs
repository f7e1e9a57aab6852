//! Light sampling, BSDF sampling and their combination by MIS on the Veach scene (assets/veach: four
//! GGX plates of increasing smoothness, four spherical lights of increasing size and equal power).
//! - All three strategies estimate the same image: their image means agree pairwise within 5
//!   combined standard errors (from each render's variance layer).
//! - On each plate, MIS's variance (the mean of the variance layer over the plate's pixels) is no worse
//!   than the better single strategy's, within a factor of 1.5 (the variance layer of a heavy-tailed
//!   estimator is itself noisy; the worse strategy is typically 10-1000x off on some plate).

mod common;

use ashlight::bvh::SceneBvh;
use ashlight::integrator::RenderSettings;
use ashlight::scene::{load_gltf, LoadOptions};
use glam::Vec3A;

#[test]
fn strategies_agree_and_mis_is_never_much_worse_than_the_better_one() {
    let scene = load_gltf(&common::repo_root().join("assets/veach/veach.gltf"), &LoadOptions::default()).unwrap();
    let (w, h) = (80u32, 60u32);
    let ctx = common::validated_context();
    let base = RenderSettings { width: w, height: h, spp: 128, seed: 5, ..Default::default() };
    let renders = common::render_each_strategy(&ctx, &scene, &base);

    // Which plate each pixel centre sees (CPU twin traversal of the camera ray).
    let bvh = SceneBvh::build(&scene.triangles);
    let (cam, _) = scene.camera_frame(w, h);
    let plate_of = |x: u32, y: u32| -> Option<usize> {
        let (u, v) = ((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
        let d = ((2.0 * u - 1.0) * cam.right + (1.0 - 2.0 * v) * cam.up + cam.forward).normalize();
        let (_, slot) = bvh.closest_hit_cpu(Vec3A::from(cam.origin), Vec3A::from(d), 0.0, f32::INFINITY)?;
        let m = &scene.materials[scene.triangles[bvh.order[slot as usize] as usize].material as usize];
        m.name.strip_prefix("plate-").and_then(|r| r[..1].parse().ok())
    };
    let mut plates: Vec<Vec<usize>> = vec![Vec::new(); 4];
    for y in 0..h {
        for x in 0..w {
            if let Some(p) = plate_of(x, y) {
                plates[p].push((y * w + x) as usize);
            }
        }
    }
    assert!(
        plates.iter().all(|p| p.len() > 50),
        "every plate covers pixels: {:?}",
        plates.iter().map(|p| p.len()).collect::<Vec<_>>()
    );

    common::assert_image_means_agree(&renders);
    for (p, pixels) in plates.iter().enumerate() {
        let v: Vec<f64> = renders
            .iter()
            .map(|(_, r)| {
                let var = &r.aov.as_ref().unwrap().variance;
                pixels.iter().map(|&i| var[i][0] as f64).sum::<f64>() / pixels.len() as f64
            })
            .collect();
        let better = v[0].min(v[1]);
        eprintln!(
            "plate {p} ({} px): variance light {:.3e}, bsdf {:.3e}, mis {:.3e} (mis / better {:.2})",
            pixels.len(),
            v[0],
            v[1],
            v[2],
            v[2] / better
        );
        assert!(v[2] <= 1.5 * better, "plate {p}: MIS variance {} exceeds 1.5x the better strategy's {better}", v[2]);
    }
    common::assert_no_validation_messages(&ctx);
}
