//! White-furnace-style analytic test: a closed sphere seen from inside, every face emitting radiance
//! Le = 1 and reflecting with Lambertian albedo a = 0.5. Every path sees Le at every vertex, so the
//! pixel value with path length limit D (segments including the camera ray) is exactly
//!     L_D = sum_{k=0}^{D-1} a^k   (-> Le / (1 - a) = 2 as D -> infinity).
//! The sphere is tessellated but a closed convex polyhedron: from any interior point every direction
//! hits it, so the NEE integral of cos * Le over the emitters is pi * Le for any tessellation.
//!
//! Tolerance: the image mean must lie within 5 standard errors of L_D (plus 1e-6 for float rounding),
//! the standard error estimated from the spread of the independent pixel estimates. Under a correct
//! estimator a 5-sigma excursion has probability ~6e-7 per check.

mod common;

use ashlight::integrator::{render_scene, RenderSettings};

#[test]
fn furnace_sphere_matches_geometric_series() {
    let ctx = common::validated_context();
    let scene = common::furnace_scene();
    for (max_depth, spp) in [(1u32, 1u32), (2, 16), (3, 16), (24, 32)] {
        let settings = RenderSettings { width: 32, height: 32, spp, max_depth, ..Default::default() };
        let r = render_scene(&ctx, &scene, &settings).unwrap();
        assert_eq!(r.counters.nonfinite_samples, 0);
        assert_eq!(r.counters.traversal_capped, 0);
        let expected: f64 = (0..max_depth).map(|k| 0.5f64.powi(k as i32)).sum();
        let (mean, se) = common::mean_and_standard_error(&r.image);
        for c in 0..3 {
            let tol = 5.0 * se[c] + 1e-6;
            eprintln!("max_depth {max_depth}: channel {c} mean {:.6} expected {expected:.6} se {:.2e}", mean[c], se[c]);
            assert!(
                (mean[c] - expected).abs() <= tol,
                "max_depth {max_depth} channel {c}: mean {} vs {expected} (tolerance {tol:.3e} = 5 se + 1e-6)",
                mean[c]
            );
        }
        if max_depth == 1 {
            // Only the camera ray: every pixel sees exactly Le = 1.
            assert!(r.image.pixels.iter().all(|p| p.iter().all(|&x| x == 1.0)), "max_depth 1 must see Le exactly");
        }
    }
    common::assert_no_validation_messages(&ctx);
}

/// The same furnace per BSDF, as scenes: white bases and F0 = 1 metals, whose directional albedo is 1
/// (the smooth mirror exactly; the coat over a white base by albedo scaling, within the 2e-3 its tables'
/// interpolation allows, tests/bsdf_chi2.rs), so L_D = D. The rough metal's single-scattering GGX loss
/// makes it darker: its value is printed and must stay below D (energy is never created) and above the
/// bound its worst directional albedo gives, sum_k 0.30^k (alpha 1 at normal incidence: 1 - ln 2).
/// Tolerance: 5 standard errors + D x 2e-3 x D (the coat's table error compounds per bounce).
#[test]
fn furnace_per_bsdf() {
    use ashlight::scene::Material;
    use glam::Vec3;
    let ctx = common::validated_context();
    let cases: [(&str, f32, f32, f32, bool); 5] = [
        ("coat over white, roughness 0", 0.0, 0.0, 1.0, true),
        ("coat over white, roughness 0.3", 0.0, 0.3, 1.0, true),
        ("coat over white, roughness 1", 0.0, 1.0, 1.0, true),
        ("mirror F0 1", 1.0, 0.0, 1.0, true),
        ("rough metal F0 1, roughness 0.6", 1.0, 0.6, 1.0, false),
    ];
    let max_depth = 4u32;
    for (name, metallic, roughness, specular, lossless) in cases {
        let mut scene = common::furnace_scene();
        scene.materials[0] =
            Material { metallic, roughness, specular, emission: Vec3::ONE, ..Material::lambertian(name, Vec3::ONE) };
        let settings = RenderSettings { width: 32, height: 32, spp: 16, max_depth, ..Default::default() };
        let r = render_scene(&ctx, &scene, &settings).unwrap();
        assert_eq!(r.counters.nonfinite_samples, 0, "{name}");
        let (mean, se) = common::mean_and_standard_error(&r.image);
        let d = max_depth as f64;
        eprintln!("furnace {name}: {:.5} +- {:.5} (lossless: {d})", mean[1], se[1]);
        for c in 0..3 {
            let tol = 5.0 * se[c] + d * 2e-3 * d + 1e-6;
            if lossless {
                assert!((mean[c] - d).abs() <= tol, "{name}: furnace {} vs {d} (tolerance {tol:.2e})", mean[c]);
            } else {
                let floor: f64 = (0..max_depth).map(|k| 0.30f64.powi(k as i32)).sum();
                assert!(mean[c] <= d + tol && mean[c] >= floor, "{name}: furnace {} outside [{floor}, {d}]", mean[c]);
            }
        }
    }
    common::assert_no_validation_messages(&ctx);
}
