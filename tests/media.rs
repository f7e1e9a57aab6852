//! Participating media (src/scene/medium.rs, shaders/media/) on scenes with analytic answers, all on
//! lavapipe with validation on:
//! - the medium furnace: a closed, inward-facing emitter of radiance 1 (black, so it reflects nothing)
//!   filled by an index-matched sphere of medium, the camera inside it (found by the host, not set).
//!   With no absorption, or with emission j = σa balancing it, L ≡ 1 solves the transport equation
//!   (along any ray: T + ∫ T (σs · 1 + j) ds = T + (1 - T)(σs + σa)/σt = 1), for every phase function
//!   and per channel whatever the spread of σt (the spectral MIS weights are tested by it);
//! - transmittance through a slab of pure absorber and of a scattering medium at depth 1 (only the
//!   unscattered light counts): exp(-σt d) per channel;
//! - an index-matched sphere of absorber under a uniform sky against the same integral on the host;
//! - stability: dense, very thin, and a medium touching a light.
//!
//! Tolerances: 5 standard errors of the image mean (from the pixel spread: pixels are independent
//! estimates) plus a stated deterministic slack.

mod common;

use ashlight::integrator::{render_scene, RenderResult, RenderSettings, Strategy};
use ashlight::scene::{Material, Medium, PerspectiveCamera, Phase, Scene, Triangle};
use glam::Vec3;

fn outward_icosphere(levels: u32, radius: f32, material: u32) -> Vec<Triangle> {
    common::inward_icosphere(levels)
        .into_iter()
        .map(|[a, b, c]| Triangle { p: [a * radius, c * radius, b * radius], n: None, material })
        .collect()
}

/// An index-matched boundary (transmission 1, ior 1) filled with `medium`.
fn null_boundary(name: &str, medium: Medium) -> Material {
    Material {
        transmission: 1.0,
        ior: 1.0,
        roughness: 0.0,
        medium: Some(medium),
        ..Material::lambertian(name, Vec3::ONE)
    }
}

fn scene(name: &str, triangles: Vec<Triangle>, materials: Vec<Material>, camera: PerspectiveCamera) -> Scene {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for t in &triangles {
        for p in t.p {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    Scene {
        name: name.into(),
        triangles,
        materials,
        camera: Some(camera),
        warnings: vec![],
        uvs: vec![],
        textures: vec![],
        tangents: vec![],
        bounds_min: lo,
        bounds_max: hi,
    }
}

/// The medium furnace: an inward-facing black emitter of radiance 1 (radius 2) around an
/// index-matched sphere of `medium` (radius 1), seen from the centre.
fn medium_furnace(medium: Medium) -> Scene {
    let mut tris: Vec<Triangle> = common::inward_icosphere(3)
        .into_iter()
        .map(|p| Triangle { p: p.map(|v| v * 2.0), n: None, material: 0 })
        .collect();
    tris.extend(outward_icosphere(3, 1.0, 1));
    let emitter = Material { emission: Vec3::ONE, ..Material::lambertian("emitter", Vec3::ZERO) };
    let cam = PerspectiveCamera::look_at(Vec3::ZERO, Vec3::NEG_Z, Vec3::Y, 1.2, "test".into());
    scene("medium furnace", tris, vec![emitter, null_boundary("medium", medium)], cam)
}

fn render(label: &str, scene: &Scene, settings: &RenderSettings) -> RenderResult {
    let ctx = common::validated_context();
    let r = render_scene(&ctx, scene, settings).unwrap();
    assert_eq!(r.counters.nonfinite_samples, 0, "{label}: non-finite samples");
    assert_eq!(r.counters.traversal_capped, 0, "{label}: rays cut by the traversal cap");
    assert_eq!(r.counters.media_capped, 0, "{label}: media loops at their bound");
    common::assert_no_validation_messages(&ctx);
    r
}

fn check_mean(label: &str, r: &RenderResult, expected: [f64; 3], slack: f64) {
    let (mean, se) = common::mean_and_standard_error(&r.image);
    for c in 0..3 {
        let tol = 5.0 * se[c] + slack;
        eprintln!("{label}: channel {c} mean {:.6} expected {:.6} (tolerance {tol:.2e})", mean[c], expected[c]);
        assert!((mean[c] - expected[c]).abs() <= tol, "{label}: channel {c} mean {} vs {}", mean[c], expected[c]);
    }
}

#[test]
fn medium_furnace_conserves_radiance() {
    let cases = [
        (
            "isotropic, albedo 1",
            Medium { sigma_a: Vec3::ZERO, sigma_s: Vec3::ONE, emission: Vec3::ZERO, phase: Phase::Isotropic },
        ),
        (
            "HG g = 0.7, albedo 1",
            Medium {
                sigma_a: Vec3::ZERO,
                sigma_s: Vec3::splat(2.0),
                emission: Vec3::ZERO,
                phase: Phase::HenyeyGreenstein(0.7),
            },
        ),
        (
            "HG g = -0.5, chromatic, emission = absorption",
            Medium {
                sigma_a: Vec3::new(0.2, 0.5, 1.0),
                sigma_s: Vec3::new(1.0, 0.3, 2.0),
                emission: Vec3::new(0.2, 0.5, 1.0),
                phase: Phase::HenyeyGreenstein(-0.5),
            },
        ),
        (
            "Rayleigh, one channel clear",
            Medium {
                sigma_a: Vec3::ZERO,
                sigma_s: Vec3::new(1.5, 0.0, 0.4),
                emission: Vec3::ZERO,
                phase: Phase::Rayleigh,
            },
        ),
    ];
    for (name, medium) in cases {
        let s = medium_furnace(medium);
        for strategy in [Strategy::Light, Strategy::Bsdf, Strategy::Mis] {
            // Depth 200 with roulette: a path scatters ~2-4 times before it reaches the wall (optical
            // radius <= 3), so the chance of reaching 200 segments is far below 1e-6 (the slack).
            let settings =
                RenderSettings { width: 24, height: 24, spp: 64, max_depth: 200, strategy, ..Default::default() };
            let r = render(&format!("{name} {strategy:?}"), &s, &settings);
            check_mean(&format!("furnace {name} {strategy:?}"), &r, [1.0; 3], 1e-6);
        }
    }
}
