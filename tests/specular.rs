//! Delta lobes (perfect mirrors, smooth glass) and the direct / Whitted integrators, on scenes with
//! analytic answers:
//! - a mirror sphere seen from its centre (every ray meets the surface at normal incidence, where the
//!   glTF conductor Fresnel is exactly F0), emitting Le = 1: L_D = sum_{k<D} F0^k;
//! - glass in a uniform background of radiance 1: lossless glass conserves radiance along every path
//!   (reflection weight 1, refraction weights (1/eta^2) in and eta^2 out), so every pixel is 1 up to
//!   paths longer than the depth limit; for a solid and a thin-walled slab;
//! - the Whitted integrator on the diffuse furnace stops after direct light (1 + a = 1.5), and on the
//!   mirror sphere recurses like the path tracer; the direct integrator is path tracing cut at two
//!   segments.
//!
//! Tolerances: 5 standard errors (from the pixel spread) plus the stated deterministic slack.

mod common;

use ashlight::integrator::{render_scene, Integrator, RenderSettings};
use ashlight::scene::{Material, PerspectiveCamera, Scene, Triangle};
use glam::Vec3;

fn mirror_sphere(f0: f32) -> Scene {
    let mut s = common::furnace_scene();
    s.materials[0] = Material { base_color: Vec3::splat(f0), metallic: 1.0, roughness: 0.0, ..s.materials[0].clone() };
    s
}

/// A closed glass slab (a 4 x 0.2 x 4 cuboid, faces outward) seen obliquely from above, in a uniform
/// background. (Not a sphere: a faceted sphere traps a few silhouette rays by total internal reflection
/// at facets tilted from the radial direction, whispering-gallery paths that exceed any depth limit;
/// measured 0.4% of the light at depth 64. Between parallel faces no ray is trapped.)
fn glass_slab(thin_walled: bool) -> Scene {
    let (lo, hi) = (Vec3::new(-2.0, -0.1, -2.0), Vec3::new(2.0, 0.1, 2.0));
    let c = |x: usize, y: usize, z: usize| Vec3::new([lo.x, hi.x][x], [lo.y, hi.y][y], [lo.z, hi.z][z]);
    // Each face: four corners counter-clockwise seen from outside.
    let faces = [
        [c(0, 1, 0), c(0, 1, 1), c(1, 1, 1), c(1, 1, 0)], // +y
        [c(0, 0, 0), c(1, 0, 0), c(1, 0, 1), c(0, 0, 1)], // -y
        [c(1, 0, 0), c(1, 1, 0), c(1, 1, 1), c(1, 0, 1)], // +x
        [c(0, 0, 0), c(0, 0, 1), c(0, 1, 1), c(0, 1, 0)], // -x
        [c(0, 0, 1), c(1, 0, 1), c(1, 1, 1), c(0, 1, 1)], // +z
        [c(0, 0, 0), c(0, 1, 0), c(1, 1, 0), c(1, 0, 0)], // -z
    ];
    let mut triangles = Vec::new();
    for f in faces {
        for t in [[f[0], f[1], f[2]], [f[0], f[2], f[3]]] {
            let tri = Triangle { p: t, n: None, material: 0 };
            let centre = (t[0] + t[1] + t[2]) / 3.0;
            assert!(tri.normal_scaled().dot(centre) > 0.0, "faces must point outward");
            triangles.push(tri);
        }
    }
    Scene {
        name: "glass slab".into(),
        triangles,
        materials: vec![Material {
            roughness: 0.0,
            transmission: 1.0,
            thin_walled,
            ..Material::lambertian("glass", Vec3::ONE)
        }],
        camera: Some(PerspectiveCamera::look_at(Vec3::new(0.0, 1.2, 1.2), Vec3::ZERO, Vec3::Y, 0.5, "test".into())),
        warnings: vec![],
        uvs: vec![],
        textures: vec![],
        tangents: vec![],
        lights: vec![],
        bounds_min: lo,
        bounds_max: hi,
        density_grids: vec![],
    }
}

fn check_mean(label: &str, settings: &RenderSettings, scene: &Scene, expected: f64, slack: f64) {
    let ctx = common::validated_context();
    let r = render_scene(&ctx, scene, settings).unwrap();
    assert_eq!(r.counters.nonfinite_samples, 0, "{label}");
    assert_eq!(r.counters.traversal_capped, 0, "{label}");
    let (mean, se) = common::mean_and_standard_error(&r.image);
    for c in 0..3 {
        let tol = 5.0 * se[c] + slack;
        eprintln!("{label}: channel {c} mean {:.6} expected {expected:.6} (tolerance {tol:.2e})", mean[c]);
        assert!((mean[c] - expected).abs() <= tol, "{label}: channel {c} mean {} vs {expected}", mean[c]);
    }
    common::assert_no_validation_messages(&ctx);
}

#[test]
fn mirror_sphere_matches_the_fresnel_series() {
    // Facets are flat, so rays meet them within ~1 degree of normal incidence: Schlick's (1 - cos)^5
    // term is below 1e-9 there; slack 1e-4 covers it and float rounding.
    for integrator in [Integrator::Path, Integrator::Whitted] {
        for d in [1u32, 2, 5, 12] {
            let s = RenderSettings { width: 16, height: 16, spp: 4, max_depth: d, integrator, ..Default::default() };
            let expected: f64 = (0..d).map(|k| 0.5f64.powi(k as i32)).sum();
            check_mean(&format!("mirror {integrator:?} depth {d}"), &s, &mirror_sphere(0.5), expected, 1e-4);
        }
    }
}

#[test]
fn glass_in_a_uniform_background_conserves_radiance() {
    for thin in [false, true] {
        let s = RenderSettings {
            width: 24,
            height: 24,
            spp: 32,
            max_depth: 64,
            background: Vec3::ONE,
            ..Default::default()
        };
        // Slack 1e-4: paths still inside after 64 segments (each internal reflection keeps at most
        // ~10% of a ray here, so that is below 1e-20).
        check_mean(&format!("glass slab (thin-walled {thin})"), &s, &glass_slab(thin), 1.0, 1e-4);
    }
}

#[test]
fn whitted_and_direct_stop_where_they_should_on_the_diffuse_furnace() {
    let furnace = common::furnace_scene();
    for (integrator, expected) in [(Integrator::Whitted, 1.5), (Integrator::Direct, 1.5)] {
        let s = RenderSettings { width: 24, height: 24, spp: 16, max_depth: 8, integrator, ..Default::default() };
        check_mean(&format!("diffuse furnace {integrator:?}"), &s, &furnace, expected, 1e-6);
    }
}

/// Beer-Lambert absorption inside solid glass (KHR_materials_volume): the glass slab of thickness 0.2
/// with absorption sigma = 2.5 (transmittance tau = e^-0.5 across it), seen straight down in a
/// uniform background 1 through a narrow field of view (normal incidence within 0.05 rad, where the
/// Fresnel reflectance is R = 0.04 to 1e-4). Summing all internal reflections, the pixel sees
/// R_total + T_total = R + (1-R)^2 R tau^2 / (1 - R^2 tau^2) + (1-R)^2 tau / (1 - R^2 tau^2).
/// Tolerance: 5 standard errors + 2e-3 (the slightly oblique rays' longer paths and larger R).
#[test]
fn absorbing_glass_follows_beer_lambert() {
    let mut scene = glass_slab(false);
    scene.materials[0].attenuation = Vec3::splat(2.5);
    scene.camera = Some(PerspectiveCamera::look_at(Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO, Vec3::Z, 0.1, "test".into()));
    let (r, tau) = (0.04f64, (-0.5f64).exp());
    let d = 1.0 - r * r * tau * tau;
    let expected = r + (1.0 - r).powi(2) * r * tau * tau / d + (1.0 - r).powi(2) * tau / d;
    let s =
        RenderSettings { width: 16, height: 16, spp: 64, max_depth: 64, background: Vec3::ONE, ..Default::default() };
    check_mean("absorbing slab", &s, &scene, expected, 2e-3);
}
