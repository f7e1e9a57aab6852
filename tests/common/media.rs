//! Helpers of the participating-media tests (tests/media.rs, tests/media_grid.rs and the Mitsuba
//! comparisons): meshes that bound media, index-matched boundaries, a render that fails on
//! non-finite samples, loop caps and validation messages, and the comparison with a `volpath`
//! reference.

use std::path::Path;

use ashlight::integrator::{render_scene, RenderResult, RenderSettings, Sampler, Strategy};
use ashlight::output::Image;
use ashlight::scene::{load_gltf, LoadOptions, Material, Medium, Phase, Scene, Triangle};
use glam::Vec3;

pub fn outward_icosphere(levels: u32, radius: f32, material: u32) -> Vec<Triangle> {
    super::inward_icosphere(levels)
        .into_iter()
        .map(|[a, b, c]| Triangle { p: [a * radius, c * radius, b * radius], n: None, material })
        .collect()
}

/// A closed box [lo, hi] of `material`, faces outward.
pub fn boxed(lo: Vec3, hi: Vec3, material: u32) -> Vec<Triangle> {
    let c = |x: usize, y: usize, z: usize| Vec3::new([lo.x, hi.x][x], [lo.y, hi.y][y], [lo.z, hi.z][z]);
    let faces = [
        [c(0, 1, 0), c(0, 1, 1), c(1, 1, 1), c(1, 1, 0)],
        [c(0, 0, 0), c(1, 0, 0), c(1, 0, 1), c(0, 0, 1)],
        [c(1, 0, 0), c(1, 1, 0), c(1, 1, 1), c(1, 0, 1)],
        [c(0, 0, 0), c(0, 0, 1), c(0, 1, 1), c(0, 1, 0)],
        [c(0, 0, 1), c(1, 0, 1), c(1, 1, 1), c(0, 1, 1)],
        [c(0, 0, 0), c(0, 1, 0), c(1, 1, 0), c(1, 0, 0)],
    ];
    let centre = 0.5 * (lo + hi);
    let mut out = Vec::new();
    for f in faces {
        for p in [[f[0], f[1], f[2]], [f[0], f[2], f[3]]] {
            let t = Triangle { p, n: None, material };
            assert!(t.normal_scaled().dot((p[0] + p[1] + p[2]) / 3.0 - centre) > 0.0, "faces must point outward");
            out.push(t);
        }
    }
    out
}

/// An index-matched boundary (transmission 1, ior 1) filled with `medium`.
pub fn null_boundary(name: &str, medium: Medium) -> Material {
    Material {
        transmission: 1.0,
        ior: 1.0,
        roughness: 0.0,
        medium: Some(medium),
        ..Material::lambertian(name, Vec3::ONE)
    }
}

pub fn medium(sigma_a: Vec3, sigma_s: Vec3) -> Medium {
    Medium { sigma_a, sigma_s, emission: Vec3::ZERO, phase: Phase::Isotropic }
}

pub fn render(label: &str, scene: &Scene, settings: &RenderSettings) -> RenderResult {
    let ctx = super::validated_context();
    let r = render_scene(&ctx, scene, settings).unwrap();
    assert_eq!(r.counters.nonfinite_samples, 0, "{label}: non-finite samples");
    assert_eq!(r.counters.traversal_capped, 0, "{label}: rays cut by the traversal cap");
    assert_eq!(r.counters.media_capped, 0, "{label}: media loops at their bound");
    super::assert_no_validation_messages(&ctx);
    r
}

pub fn check_mean(label: &str, r: &RenderResult, expected: [f64; 3], slack: f64) {
    let (mean, se) = super::mean_and_standard_error(&r.image);
    for c in 0..3 {
        let tol = 5.0 * se[c] + slack;
        eprintln!("{label}: channel {c} mean {:.6} expected {:.6} (tolerance {tol:.2e})", mean[c], expected[c]);
        assert!((mean[c] - expected[c]).abs() <= tol, "{label}: channel {c} mean {} vs {}", mean[c], expected[c]);
    }
}

/// Render the glTF `scene` (one material with a medium) at 64x64, 64 spp, max depth 100, seed 3, with
/// each strategy, and compare it with the Mitsuba `volpath` reference `REF.exr` (`reference` without
/// its extension) and its variance of the mean `REF_var.exr`: per channel, the image mean within 5
/// standard errors of the difference, sqrt(se_ashlight^2 + se_mitsuba^2), each from its per-pixel
/// variance of the mean (ashlight's variance layer). With `blocks`, each of the 4x4 blocks of 16x16
/// pixels too. max_depth 100 in both, where the depth conventions (ashlight crosses index-matched
/// boundaries without a vertex) no longer matter.
pub fn compare_with_mitsuba(label: &str, scene: &Path, reference: &Path, strategies: &[Strategy], blocks: bool) {
    let reference_var = Image::read_exr(
        &reference.with_file_name(format!("{}_var.exr", reference.file_name().unwrap().to_string_lossy())),
    )
    .unwrap();
    let reference = Image::read_exr(&reference.with_extension("exr")).unwrap();
    let (rounding, _) = super::half_float_rounding_bound(&reference);
    let scene = load_gltf(scene, &LoadOptions::default()).unwrap();
    assert_eq!(scene.materials.iter().filter(|m| m.medium.is_some()).count(), 1);
    let ctx = super::validated_context();
    for &strategy in strategies {
        let s = RenderSettings {
            width: 64,
            height: 64,
            spp: 64,
            max_depth: 100,
            strategy,
            aov: true,
            sampler: Sampler::Independent, // the variance layer assumes independent samples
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
        // (x0, y0, size) regions: the whole image, then (with `blocks`) 4x4 blocks of 16x16.
        let mut regions = vec![("image".to_string(), 0, 0, w)];
        if blocks {
            for by in 0..4 {
                for bx in 0..4 {
                    regions.push((format!("block ({bx}, {by})"), 16 * bx, 16 * by, 16));
                }
            }
        }
        for (region, x0, y0, size) in regions {
            let idx: Vec<usize> = (y0..y0 + size).flat_map(|y| (x0..x0 + size).map(move |x| y * w + x)).collect();
            let n = idx.len() as f64;
            for c in 0..3 {
                let mean = |img: &Image| idx.iter().map(|&i| img.pixels[i][c] as f64).sum::<f64>() / n;
                let (m_a, m_m) = (mean(&r.image), mean(&reference));
                let se_a = idx.iter().map(|&i| aov.variance[i][c] as f64).sum::<f64>().sqrt() / n;
                let se_m = idx.iter().map(|&i| reference_var.pixels[i][c] as f64).sum::<f64>().sqrt() / n;
                let se = se_a.hypot(se_m);
                let z = (m_a - m_m) / se;
                if region == "image" {
                    eprintln!(
                        "{label} {strategy:?} channel {c}: ashlight {m_a:.5} (se {se_a:.1e}) Mitsuba {m_m:.5} (se {se_m:.1e}) z {z:+.2} [{secs:.1} s]"
                    );
                    // Half floats move the reference mean by at most this much: small against se.
                    assert!(rounding * m_m < 0.2 * se, "reference precision {rounding} is not << se {se}");
                }
                assert!(
                    z.abs() < 5.0,
                    "{label} {strategy:?} {region} channel {c}: {z:.2} standard errors from Mitsuba ({m_a:.5} vs {m_m:.5})"
                );
            }
        }
    }
    super::assert_no_validation_messages(&ctx);
}
