//! Helpers of the participating-media tests (tests/media.rs, tests/media_grid.rs): meshes that bound
//! media, index-matched boundaries, and a render that fails on non-finite samples, loop caps and
//! validation messages.

use ashlight::integrator::{render_scene, RenderResult, RenderSettings};
use ashlight::scene::{Material, Medium, Phase, Scene, Triangle};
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
