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
