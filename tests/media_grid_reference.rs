//! A heterogeneous smoke in the Cornell box (assets/media/smoke/cornell_smoke.gltf: the default box
//! with a unit cube, placed by a rotated, non-uniformly scaled node transform, as an index-matched
//! boundary of a medium with sigma_a (1, 2, 3), sigma_s 14, HG g = 0.4 and the OpenVDB density grid
//! smoke.vdb: procedural fBm smoke with empty holes, 40275 active voxels) against its Mitsuba 3
//! `volpath` reference (assets/media/smoke/make_smoke.py + render_smoke_ref.py: `null` boundary +
//! `heterogeneous` medium whose `gridvolume` holds the same density, placed by the shared grid
//! convention, which the script checks against openvdb's BoxSampler rule at 4000 points to 1.5e-6,
//! and whose coefficients it checks with a constant grid against Mitsuba's `homogeneous` medium;
//! 4096 spp, 64x64, max_depth 100, variance of the mean from 16 passes).
//!
//! Tolerances: the image mean per channel within 5 standard errors of the difference,
//! sqrt(se_ashlight^2 + se_mitsuba^2), each from its per-pixel variance of the mean (ashlight's
//! variance layer; the reference's _var.exr), as tests/media_reference.rs; and, because the image
//! mean alone barely sees where the smoke is (a mirrored or shifted grid moves it by little), the
//! same per block of 16x16 pixels (4x4 blocks x 3 channels = 48 z values, each |z| < 5: under
//! normal errors a false alarm has probability 48 x 5.7e-7 = 3e-5). max_depth 100 in both, where the
//! depth conventions (ashlight crosses index-matched boundaries without a vertex) no longer matter.

mod common;

use ashlight::integrator::{render_scene, RenderSettings, Strategy};
use ashlight::output::Image;
use ashlight::scene::{load_gltf, LoadOptions};

#[test]
fn smoke_grid_in_the_cornell_box_matches_mitsuba_volpath() {
    let dir = common::repo_root().join("assets/media");
    let reference = Image::read_exr(&dir.join("refs/cornell_smoke.exr")).unwrap();
    let reference_var = Image::read_exr(&dir.join("refs/cornell_smoke_var.exr")).unwrap();
    let (rounding, _) = common::half_float_rounding_bound(&reference);
    let scene = load_gltf(&dir.join("smoke/cornell_smoke.gltf"), &LoadOptions::default()).unwrap();
    assert_eq!(scene.materials.iter().filter(|m| m.medium.is_some()).count(), 1);
    let ctx = common::validated_context();
    for strategy in [Strategy::Mis, Strategy::Light] {
        let s = RenderSettings {
            width: 64,
            height: 64,
            spp: 64,
            max_depth: 100,
            strategy,
            aov: true,
            seed: 3,
            ..Default::default()
        };
        let t0 = std::time::Instant::now();
        let r = render_scene(&ctx, &scene, &s).unwrap();
        let secs = t0.elapsed().as_secs_f64();
        assert_eq!(r.counters.nonfinite_samples, 0);
        assert_eq!(r.counters.traversal_capped, 0);
        assert_eq!(r.counters.media_capped, 0);
        let aov = r.aov.unwrap();
        let w = r.image.width as usize;
        // (x0, y0, size) regions: the whole image, then 4x4 blocks of 16x16.
        let mut regions = vec![("image".to_string(), 0, 0, w)];
        for by in 0..4 {
            for bx in 0..4 {
                regions.push((format!("block ({bx}, {by})"), 16 * bx, 16 * by, 16));
            }
        }
        for (label, x0, y0, size) in regions {
            let idx: Vec<usize> = (y0..y0 + size).flat_map(|y| (x0..x0 + size).map(move |x| y * w + x)).collect();
            let n = idx.len() as f64;
            for c in 0..3 {
                let mean = |img: &Image| idx.iter().map(|&i| img.pixels[i][c] as f64).sum::<f64>() / n;
                let (m_a, m_m) = (mean(&r.image), mean(&reference));
                let se_a = idx.iter().map(|&i| aov.variance[i][c] as f64).sum::<f64>().sqrt() / n;
                let se_m = idx.iter().map(|&i| reference_var.pixels[i][c] as f64).sum::<f64>().sqrt() / n;
                let se = se_a.hypot(se_m);
                let z = (m_a - m_m) / se;
                if label == "image" {
                    eprintln!(
                        "cornell_smoke {strategy:?} channel {c}: ashlight {m_a:.5} (se {se_a:.1e}) Mitsuba {m_m:.5} (se {se_m:.1e}) z {z:+.2} [{secs:.1} s]"
                    );
                    // Half floats move the reference mean by at most this much: small against se.
                    assert!(rounding * m_m < 0.2 * se, "reference precision {rounding} is not << se {se}");
                }
                assert!(z.abs() < 5.0, "cornell_smoke {strategy:?} {label} channel {c}: {z:.2} standard errors from Mitsuba ({m_a:.5} vs {m_m:.5})");
            }
        }
    }
    common::assert_no_validation_messages(&ctx);
}
