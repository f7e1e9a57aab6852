//! Heterogeneous media (density grids: src/scene/density_grid.rs, shaders/media/heterogeneous.glsl) on
//! scenes with analytic answers, on lavapipe with validation on:
//! - a grid of constant density reproduces the homogeneous medium: the free-flight (delta tracking)
//!   transmittance of a slab seen against the sky and the shadow-ray transmittance (ratio, track,
//!   march) through it are exp(-σt d) per channel; a lit scene renders the same image mean with the
//!   grid as with the homogeneous medium;
//! - a density ramp along the ray (trilinear interpolation of a linear function is exact): the
//!   optical depth in closed form, the transmittance exact with ratio and track; ray marching's bias
//!   measured per step and shown to shrink with it;
//! - ratio tracking unbiased with the majorant grid, one global majorant and a majorant loosened 4x;
//! - an emission–absorption slab: j (1 − e^(−σa d)) / σa;
//! - the medium furnace with a grid (albedo 1; emission = σa): L ≡ 1;
//! - stability: a dense grid (σt · size ≥ 1000), a grid with empty space and one hot voxel;
//! - a real .vdb file end to end through a glTF, and bad density inputs as errors naming file and
//!   material.
//!
//! Tolerances: 5 standard errors of the image mean (pixels are independent estimates) plus a stated
//! deterministic slack; two renders are compared within 5 combined standard errors.

mod common;

use ashlight::integrator::{render_scene, RenderResult, RenderSettings, Strategy, Transmittance};
use ashlight::scene::density_grid::{DensityGrid, MajorantMode};
use ashlight::scene::{
    LightKind, Material, MaterialGrid, Medium, PerspectiveCamera, Phase, PunctualLight, Scene, Triangle,
};
use glam::{Mat4, UVec3, Vec3};

fn outward_icosphere(levels: u32, radius: f32, material: u32) -> Vec<Triangle> {
    common::inward_icosphere(levels)
        .into_iter()
        .map(|[a, b, c]| Triangle { p: [a * radius, c * radius, b * radius], n: None, material })
        .collect()
}

/// A closed box [lo, hi] of `material`, faces outward.
fn boxed(lo: Vec3, hi: Vec3, material: u32) -> Vec<Triangle> {
    let c = |x: usize, y: usize, z: usize| Vec3::new([lo.x, hi.x][x], [lo.y, hi.y][y], [lo.z, hi.z][z]);
    let faces = [
        [c(0, 1, 0), c(0, 1, 1), c(1, 1, 1), c(1, 1, 0)],
        [c(0, 0, 0), c(1, 0, 0), c(1, 0, 1), c(0, 0, 1)],
        [c(1, 0, 0), c(1, 1, 0), c(1, 1, 1), c(1, 0, 1)],
        [c(0, 0, 0), c(0, 0, 1), c(0, 1, 1), c(0, 1, 0)],
        [c(0, 0, 1), c(1, 0, 1), c(1, 1, 1), c(0, 1, 1)],
        [c(0, 0, 0), c(0, 1, 0), c(1, 1, 0), c(1, 0, 0)],
    ];
    let mut out = Vec::new();
    for f in faces {
        for p in [[f[0], f[1], f[2]], [f[0], f[2], f[3]]] {
            out.push(Triangle { p, n: None, material });
        }
    }
    out
}

fn null_boundary(name: &str, medium: Medium) -> Material {
    Material {
        transmission: 1.0,
        ior: 1.0,
        roughness: 0.0,
        medium: Some(medium),
        ..Material::lambertian(name, Vec3::ONE)
    }
}

fn medium(sigma_a: Vec3, sigma_s: Vec3) -> Medium {
    Medium { sigma_a, sigma_s, emission: Vec3::ZERO, phase: Phase::Isotropic }
}

/// A grid of `size` voxels whose voxel values sit on the lattice spanning [lo, hi] (voxel 0 at lo,
/// voxel size - 1 at hi): the density is the trilinear interpolation of `f` at the lattice points
/// inside, and falls to 0 over one more voxel outside.
fn grid_over(lo: Vec3, hi: Vec3, size: UVec3, f: impl Fn(Vec3) -> f32) -> DensityGrid {
    let step = (hi - lo) / (size.as_vec3() - 1.0);
    let mut v = Vec::new();
    for z in 0..size.z {
        for y in 0..size.y {
            for x in 0..size.x {
                v.push(f(lo + step * UVec3::new(x, y, z).as_vec3()));
            }
        }
    }
    let index_from_world = Mat4::from_scale(1.0 / step) * Mat4::from_translation(-lo);
    DensityGrid::from_voxels("test grid", size, &v, index_from_world).unwrap()
}

fn with_grid(mut s: Scene, material: u32, grid: DensityGrid) -> Scene {
    s.density_grids.push(MaterialGrid { material, grid });
    s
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

const SIGMA_T: Vec3 = Vec3::new(0.5, 2.0, 5.0);

/// The slab y in [-0.5, 0.5] (x, z in [-2, 2]) of an index-matched medium, material 0.
fn slab_triangles() -> Vec<Triangle> {
    boxed(Vec3::new(-2.0, -0.5, -2.0), Vec3::new(2.0, 0.5, 2.0), 0)
}

/// Constant density 1 over the whole slab (the lattice reaches beyond it, so no ramp inside).
fn constant_grid() -> DensityGrid {
    grid_over(Vec3::new(-2.2, -0.7, -2.2), Vec3::new(2.2, 0.7, 2.2), UVec3::new(5, 4, 5), |_| 1.0)
}

/// The slab seen straight down through a very narrow camera (yfov 0.002) against a sky of 1.
fn sky_slab(m: Medium, grid: DensityGrid) -> Scene {
    let cam = PerspectiveCamera::look_at(Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO, Vec3::Z, 0.002, "test".into());
    with_grid(Scene::from_triangles("sky slab", slab_triangles(), vec![null_boundary("slab", m)], Some(cam)), 0, grid)
}

/// The slab between a point light at y = 5 (intensity 36π: irradiance π on the floor below it) and a
/// white diffuse floor at y = -1; the camera at y = -0.7 looks straight down at the floor through a
/// narrow field (yfov 0.01), so only the shadow rays cross the medium: at max depth 2 the image is
/// T · cos³ falloff (1 - 1e-5 over the field: within the slack) with ρ E / π = 1 unshadowed. (A
/// directional light is not used: its shadow rays through media are not attenuated on main either,
/// see the report.)
fn shadowed_floor(m: Medium, grid: DensityGrid) -> Scene {
    let mut tris = slab_triangles();
    let (a, b, c, d) = (
        Vec3::new(-3.0, -1.0, -3.0),
        Vec3::new(3.0, -1.0, -3.0),
        Vec3::new(3.0, -1.0, 3.0),
        Vec3::new(-3.0, -1.0, 3.0),
    );
    tris.push(Triangle { p: [a, c, b], n: None, material: 1 });
    tris.push(Triangle { p: [a, d, c], n: None, material: 1 });
    assert!(tris.last().unwrap().normal_scaled().y > 0.0);
    let cam =
        PerspectiveCamera::look_at(Vec3::new(0.0, -0.7, 0.0), Vec3::new(0.0, -1.0, 0.0), Vec3::Z, 0.01, "test".into());
    let mut s = Scene::from_triangles(
        "shadowed floor",
        tris,
        vec![null_boundary("slab", m), Material::lambertian("floor", Vec3::ONE)],
        Some(cam),
    );
    s.lights.push(PunctualLight {
        kind: LightKind::Point,
        position: Vec3::new(0.0, 5.0, 0.0),
        direction: Vec3::NEG_Y,
        intensity: Vec3::splat(36.0 * std::f32::consts::PI),
        range: None,
        source: "test sun".into(),
    });
    with_grid(s, 0, grid)
}

fn exact(tau: [f64; 3]) -> [f64; 3] {
    tau.map(|t| (-t).exp())
}

#[test]
fn constant_grid_slab_is_beer_lambert_per_channel() {
    let expected = exact([0.5, 2.0, 5.0]);
    let scattering = medium(0.2 * SIGMA_T, 0.8 * SIGMA_T);
    // Free flight by delta tracking at depth 1 (only light that crossed without a real collision):
    // random, 5 standard errors + 1e-5 (float rounding, the 5e-7 obliquity).
    let s =
        RenderSettings { width: 16, height: 16, spp: 256, max_depth: 1, background: Vec3::ONE, ..Default::default() };
    let r = render("sky slab, depth 1", &sky_slab(scattering, constant_grid()), &s);
    check_mean("grid slab, free-flight transmittance", &r, expected, 1e-5);
    // --max-scatter 0: attenuation only (delta tracking ending at absorption and scattering).
    let r = render(
        "sky slab, max-scatter 0",
        &sky_slab(scattering, constant_grid()),
        &RenderSettings { max_depth: 8, max_scatter: 0, ..s.clone() },
    );
    check_mean("grid slab, --max-scatter 0", &r, expected, 1e-5);
    // Shadow rays: ratio tracking, delta tracking (0/1), and marching (constant density: the marched
    // optical depth is exact whatever the offset, so deterministic but for float rounding: 1e-4).
    let base = RenderSettings { width: 16, height: 16, spp: 64, max_depth: 2, ..Default::default() };
    for (tr, slack) in [(Transmittance::Ratio, 1e-5), (Transmittance::Track, 1e-5), (Transmittance::March(0.07), 1e-4)]
    {
        let label = format!("shadowed floor, {}", tr.name());
        let r = render(
            &label,
            &shadowed_floor(medium(SIGMA_T, Vec3::ZERO), constant_grid()),
            &RenderSettings { transmittance: tr, ..base.clone() },
        );
        check_mean(&label, &r, expected, slack);
    }
}
