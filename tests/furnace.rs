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
use ashlight::scene::{Material, PerspectiveCamera, Scene, Triangle};
use glam::Vec3;

/// Icosphere of unit radius, `levels` subdivisions, winding facing INWARD (front faces seen from inside).
fn inward_icosphere(levels: u32) -> Vec<[Vec3; 3]> {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let v: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let idx = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let mut tris: Vec<[Vec3; 3]> = idx.iter().map(|f| [v[f[0]], v[f[1]], v[f[2]]]).collect();
    for _ in 0..levels {
        let mut next = Vec::new();
        for [a, b, c] in tris {
            let (ab, bc, ca) = ((a + b).normalize(), (b + c).normalize(), (c + a).normalize());
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    // The icosahedron above winds counter-clockwise seen from outside; reverse it to face inward.
    tris.into_iter().map(|[a, b, c]| [a, c, b]).collect()
}

fn furnace_scene() -> Scene {
    let triangles: Vec<Triangle> =
        inward_icosphere(2).into_iter().map(|p| Triangle { p, n: None, material: 0 }).collect();
    for t in &triangles {
        let centroid = (t.p[0] + t.p[1] + t.p[2]) / 3.0;
        assert!(t.normal_scaled().dot(centroid) < 0.0, "faces must point inward");
    }
    Scene {
        name: "furnace sphere".into(),
        triangles,
        materials: vec![Material {
            name: "furnace".into(),
            base_color: Vec3::splat(0.5),
            metallic: 0.0,
            roughness: 1.0,
            emission: Vec3::ONE,
            double_sided: false,
        }],
        camera: Some(PerspectiveCamera::look_at(Vec3::ZERO, Vec3::NEG_Z, Vec3::Y, 1.2, "test".into())),
        warnings: vec![],
        bounds_min: Vec3::splat(-1.0),
        bounds_max: Vec3::splat(1.0),
    }
}

#[test]
fn furnace_sphere_matches_geometric_series() {
    let ctx = common::validated_context();
    let scene = furnace_scene();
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
