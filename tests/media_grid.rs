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
//! - real .vdb files end to end through a glTF (full and half floats, a non-zero background that
//!   fills the bounding mesh), and bad density inputs as errors naming file and material.
//!
//! Tolerances: 5 standard errors of the image mean (pixels are independent estimates) plus a stated
//! deterministic slack; two renders are compared within 5 combined standard errors.

mod common;

use common::media::{boxed, check_mean, medium, null_boundary, outward_icosphere, render};

use ashlight::integrator::{RenderSettings, Strategy, Transmittance};
use ashlight::scene::density_grid::{DensityGrid, MajorantMode};
use ashlight::scene::{
    LightKind, Material, MaterialGrid, Medium, PerspectiveCamera, Phase, PunctualLight, Scene, Triangle,
};
use glam::{Mat4, UVec3, Vec3};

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
/// T · cos³ falloff (1 - 1e-5 over the field: within the slack) with ρ E / π = 1 unshadowed. (A point
/// light: when this test was written, shadow rays towards directional lights in media scenes were
/// broken, see SHADOW_FAR in shaders/integrator/next_event.glsl.)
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
/// Density 4 (y + 0.7) / 1.4 (linear in y; the lattice spans y in [-0.7, 0.7], so trilinear
/// interpolation reproduces it inside the slab): the optical depth across the slab (y from 0.5 to
/// -0.5) of a medium σ is σ ∫ 4 (y + 0.7) / 1.4 dy = 2σ.
fn ramp_grid() -> DensityGrid {
    grid_over(Vec3::new(-2.2, -0.7, -2.2), Vec3::new(2.2, 0.7, 2.2), UVec3::new(5, 15, 5), |p| 4.0 * (p.y + 0.7) / 1.4)
}

#[test]
fn ramp_grid_transmittance_is_exact_at_every_majorant() {
    // σ = σt / 2 with the ramp: optical depth σt, exp(-σt) per channel.
    let expected = exact([0.5, 2.0, 5.0]);
    let base = RenderSettings { width: 16, height: 16, spp: 64, max_depth: 2, ..Default::default() };
    let scene = shadowed_floor(medium(0.5 * SIGMA_T, Vec3::ZERO), ramp_grid());
    for (tr, majorant, loosen) in [
        (Transmittance::Ratio, MajorantMode::Grid, 1.0),
        (Transmittance::Ratio, MajorantMode::Global, 1.0),
        (Transmittance::Ratio, MajorantMode::Grid, 4.0),
        (Transmittance::Track, MajorantMode::Grid, 1.0),
        (Transmittance::Track, MajorantMode::Global, 4.0),
    ] {
        let label = format!("ramp, {} with majorant {majorant:?} x{loosen}", tr.name());
        let s = RenderSettings { transmittance: tr, majorant, majorant_loosen: loosen, ..base.clone() };
        check_mean(&label, &render(&label, &scene, &s), expected, 1e-5);
    }
    // The free flight (delta tracking) through the ramp against the sky, depth 1.
    let cam = PerspectiveCamera::look_at(Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO, Vec3::Z, 0.002, "test".into());
    let sky = with_grid(
        Scene::from_triangles(
            "sky ramp",
            slab_triangles(),
            vec![null_boundary("slab", medium(0.1 * SIGMA_T, 0.4 * SIGMA_T))],
            Some(cam),
        ),
        0,
        ramp_grid(),
    );
    for (majorant, loosen) in [(MajorantMode::Grid, 1.0), (MajorantMode::Global, 4.0)] {
        let label = format!("ramp free flight, majorant {majorant:?} x{loosen}");
        let s = RenderSettings {
            width: 16,
            height: 16,
            spp: 256,
            max_depth: 1,
            background: Vec3::ONE,
            majorant,
            majorant_loosen: loosen,
            ..Default::default()
        };
        check_mean(&label, &render(&label, &sky, &s), expected, 1e-5);
    }
}

/// Ray marching's bias on the ramp: E[exp(-τ̂)] > exp(-τ) (Jensen), with τ̂ unbiased and of
/// variance ∝ h³ per unit length (σ' h per cell, uniform point), so the bias shrinks with the step.
/// Measured per step as the image mean minus the exact value, against its standard error; the
/// coarsest step's bias must be resolved (> 5 se: the estimator is biased, and this test could
/// tell), and each halving must shrink it (within 3 combined se), and the finest be within
/// 5 se + 2e-4 of the exact value.
#[test]
fn ray_marching_bias_shrinks_with_the_step() {
    let expected = exact([0.5, 2.0, 5.0]);
    let scene = shadowed_floor(medium(0.5 * SIGMA_T, Vec3::ZERO), ramp_grid());
    let base = RenderSettings { width: 32, height: 32, spp: 64, max_depth: 2, ..Default::default() };
    let mut prev: Option<(f64, f64)> = None;
    let mut first = None;
    for h in [0.5f32, 0.25, 0.125, 0.0625, 0.015625] {
        let label = format!("march:{h}");
        let r = render(&label, &scene, &RenderSettings { transmittance: Transmittance::March(h), ..base.clone() });
        let (mean, se) = common::mean_and_standard_error(&r.image);
        // The blue channel (σt 5 per unit optical depth: the largest bias).
        let (bias, s) = (mean[2] - expected[2], se[2]);
        eprintln!(
            "march step {h}: bias {:+.3e} {:+.3e} {:+.3e} (relative {:+.2}% {:+.2}% {:+.2}%), se blue {s:.1e}",
            mean[0] - expected[0],
            mean[1] - expected[1],
            bias,
            100.0 * (mean[0] / expected[0] - 1.0),
            100.0 * (mean[1] / expected[1] - 1.0),
            100.0 * (mean[2] / expected[2] - 1.0)
        );
        if first.is_none() {
            assert!(bias > 5.0 * s, "march:{h}: the coarsest step's bias {bias} is not resolved (se {s})");
            first = Some(bias);
        }
        if let Some((pb, ps)) = prev {
            assert!(bias < pb + 3.0 * (s * s + ps * ps).sqrt(), "march:{h}: bias {bias} did not shrink from {pb}");
        }
        prev = Some((bias, s));
    }
    let (bias, s) = prev.unwrap();
    assert!(bias.abs() <= 5.0 * s + 2e-4, "finest step: bias {bias} (se {s})");
}

#[test]
fn emission_absorption_slab() {
    // σs = 0, emission j0 = (1, 1, 1) times the density, against a black background, seen from above.
    let m = Medium { sigma_a: SIGMA_T, sigma_s: Vec3::ZERO, emission: Vec3::ONE, phase: Phase::Isotropic };
    let cam = PerspectiveCamera::look_at(Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO, Vec3::Z, 0.002, "test".into());
    let slab = |grid: DensityGrid| {
        with_grid(
            Scene::from_triangles("emitting slab", slab_triangles(), vec![null_boundary("slab", m)], Some(cam.clone())),
            0,
            grid,
        )
    };
    // Constant density: j (1 - e^(-σa)) / σa.
    let constant = [0.5f64, 2.0, 5.0].map(|s| (1.0 - (-s).exp()) / s);
    // The ramp d(y) = 4 (y + 0.7) / 1.4 from y = 0.5 down: L = ∫ d(s) exp(-σa ∫_0^s d) ds, summed on the
    // host with 10^5 midpoints (error ~1e-10).
    let d = |s: f64| 4.0 * (0.5 - s + 0.7) / 1.4;
    let mut ramp = [0f64; 3];
    for (c, sigma) in [0.5f64, 2.0, 5.0].into_iter().enumerate() {
        let n = 100_000;
        let ds = 1.0 / n as f64;
        let mut tau = 0.0;
        for i in 0..n {
            let s = (i as f64 + 0.5) * ds;
            // optical depth to the midpoint: the exact integral of the linear density
            let tau_mid = tau + sigma * d(s - 0.25 * ds) * 0.5 * ds;
            ramp[c] += d(s) * (-tau_mid).exp() * ds;
            tau += sigma * d(s) * ds;
        }
    }
    let s = RenderSettings { width: 16, height: 16, spp: 256, max_depth: 1, ..Default::default() };
    for (label, grid, expected) in [("constant", constant_grid(), constant), ("ramp", ramp_grid(), ramp)] {
        // Delta tracking collects the emission at tentative collisions: random, 5 se + 1e-5.
        let l = format!("emission-absorption {label}, tracking");
        check_mean(&l, &render(&l, &slab(grid.clone()), &s), expected, 1e-5);
        // Marching at a fine step: for the constant grid exact (1e-4 rounding); on the ramp biased by
        // O(h^2) (piecewise-constant emission and extinction per cell): 5 se + 2e-3 at h = 1/64.
        let l = format!("emission-absorption {label}, march:1/64");
        let slack = if label == "constant" { 1e-4 } else { 2e-3 };
        let r =
            render(&l, &slab(grid), &RenderSettings { transmittance: Transmittance::March(1.0 / 64.0), ..s.clone() });
        check_mean(&l, &r, expected, slack);
    }
}

/// The medium furnace (tests/media.rs) with a grid: an inward black emitter of radiance 1 (radius 2)
/// around an index-matched sphere (radius 1) of medium times `grid`, seen from the centre. With
/// albedo 1, or emission = σa (both times the density), L ≡ 1 pointwise.
fn grid_furnace(m: Medium, grid: DensityGrid) -> Scene {
    grid_furnace_seen_from(m, grid, Vec3::ZERO)
}

/// [`grid_furnace`] with the camera at `eye`, looking along -z.
fn grid_furnace_seen_from(m: Medium, grid: DensityGrid, eye: Vec3) -> Scene {
    let mut tris: Vec<Triangle> = common::inward_icosphere(3)
        .into_iter()
        .map(|p| Triangle { p: p.map(|v| v * 2.0), n: None, material: 0 })
        .collect();
    tris.extend(outward_icosphere(3, 1.0, 1));
    let emitter = Material { emission: Vec3::ONE, ..Material::lambertian("emitter", Vec3::ZERO) };
    let cam = PerspectiveCamera::look_at(eye, eye + Vec3::NEG_Z, Vec3::Y, 1.2, "test".into());
    with_grid(
        Scene::from_triangles("grid furnace", tris, vec![emitter, null_boundary("medium", m)], Some(cam)),
        1,
        grid,
    )
}

/// Pseudo-random densities in [0, 3) on a 7^3 lattice over [-1.1, 1.1]^3.
fn lumpy_grid() -> DensityGrid {
    grid_over(Vec3::splat(-1.1), Vec3::splat(1.1), UVec3::splat(7), |p| {
        let h = ((p.x * 12.9898 + p.y * 78.233 + p.z * 37.719).sin() * 43758.547).fract().abs();
        3.0 * h
    })
}

#[test]
fn grid_furnace_conserves_radiance() {
    let cases = [
        (
            "isotropic, albedo 1",
            Medium { sigma_a: Vec3::ZERO, sigma_s: Vec3::ONE, emission: Vec3::ZERO, phase: Phase::Isotropic },
        ),
        (
            "HG -0.5, chromatic, emission = absorption",
            Medium {
                sigma_a: Vec3::new(0.2, 0.5, 1.0),
                sigma_s: Vec3::new(1.0, 0.3, 2.0),
                emission: Vec3::new(0.2, 0.5, 1.0),
                phase: Phase::HenyeyGreenstein(-0.5),
            },
        ),
    ];
    for (name, m) in cases {
        for (strategy, tr, majorant) in [
            (Strategy::Light, Transmittance::Ratio, MajorantMode::Grid),
            (Strategy::Mis, Transmittance::Ratio, MajorantMode::Grid),
            (Strategy::Mis, Transmittance::Track, MajorantMode::Global),
        ] {
            // Depth 200 with roulette (as tests/media.rs): reaching 200 segments is far below 1e-6.
            let s = RenderSettings {
                width: 24,
                height: 24,
                spp: 64,
                max_depth: 200,
                strategy,
                transmittance: tr,
                majorant,
                ..Default::default()
            };
            let label = format!("grid furnace {name} {strategy:?} {} {majorant:?}", tr.name());
            check_mean(&label, &render(&label, &grid_furnace(m, lumpy_grid()), &s), [1.0; 3], 1e-6);
        }
    }
}

#[test]
fn stability_dense_grid_and_hot_voxel() {
    // Dense: density 1000 over the sphere with σa = σs = 0.5 (σt · diameter = 2000), emission = σa:
    // L ≡ 1. Paths end by absorption after a few collisions; shadow rays die by ratio tracking's
    // roulette.
    let dense = Medium {
        sigma_a: Vec3::splat(0.5),
        sigma_s: Vec3::splat(0.5),
        emission: Vec3::splat(0.5),
        phase: Phase::Isotropic,
    };
    let g = grid_over(Vec3::splat(-1.1), Vec3::splat(1.1), UVec3::splat(4), |_| 1000.0);
    let s = RenderSettings {
        width: 16,
        height: 16,
        spp: 32,
        max_depth: 200,
        strategy: Strategy::Mis,
        ..Default::default()
    };
    check_mean("dense grid", &render("dense grid", &grid_furnace(dense, g), &s), [1.0; 3], 1e-6);
    // Empty space and one hot voxel (density 1000 at the centre of a 33^3 lattice), albedo 1: L ≡ 1.
    let hot =
        grid_over(
            Vec3::splat(-1.1),
            Vec3::splat(1.1),
            UVec3::splat(33),
            |p| if p.length() < 1e-3 { 1000.0 } else { 0.0 },
        );
    let m =
        Medium { sigma_a: Vec3::ZERO, sigma_s: Vec3::ONE, emission: Vec3::ZERO, phase: Phase::HenyeyGreenstein(0.7) };
    // The camera looks at the voxel from 0.4 away, not from inside it: from inside (optical radius ~30, albedo 1) the
    // estimate is heavy-tailed (throughput roulette survives with 0.95 while beta = 1, so the paths
    // that random-walk out carry 0.95^-k), and the pixel spread's standard error understates its
    // error: measured means 0.48-1.00 over 12 renders of 32-256 spp, either sampler, se 0.05-0.23.
    let seen = grid_furnace_seen_from(m, hot, Vec3::new(0.0, 0.0, 0.4));
    check_mean("hot voxel", &render("hot voxel", &seen, &s), [1.0; 3], 1e-6);
}

/// A glTF of one cube mesh [-0.7, 0.7]^3 on a node translated by -0.5 (so the grid's index box
/// moves with it), filled by material 'smoke' whose extras name `density`.
fn cube_gltf(dir: &std::path::Path, density: serde_json::Value, second_node: bool) -> std::path::PathBuf {
    let (lo, hi) = (-0.2f32, 1.2f32);
    let mut pos: Vec<f32> = Vec::new();
    for t in boxed(Vec3::splat(lo), Vec3::splat(hi), 0) {
        for p in t.p {
            pos.extend_from_slice(&p.to_array());
        }
    }
    let bin: &[u8] = bytemuck::cast_slice(&pos);
    use base64::Engine;
    let uri = format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(bin));
    let mut nodes = vec![serde_json::json!({"mesh": 0, "translation": [-0.5, -0.5, -0.5]})];
    if second_node {
        nodes.push(serde_json::json!({"mesh": 0, "translation": [3.0, 0.0, 0.0]}));
    }
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "scene": 0,
        "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "material": 0}]}],
        "materials": [{
            "name": "smoke",
            "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0},
            "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1}, "KHR_materials_ior": {"ior": 1}},
            "extras": {"medium": {"sigma_a": [0.1, 0.4, 1.0], "sigma_s": [0.4, 1.6, 4.0], "density": density}}
        }],
        "extensionsUsed": ["KHR_materials_transmission", "KHR_materials_ior"],
        "buffers": [{"byteLength": bin.len(), "uri": uri}],
        "bufferViews": [{"buffer": 0, "byteLength": bin.len()}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": pos.len() / 3, "type": "VEC3",
                       "min": [lo, lo, lo], "max": [hi, hi, hi]}]
    });
    let path = dir.join("cube.gltf");
    std::fs::write(&path, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
    path
}

#[test]
fn real_vdb_file_end_to_end_and_bad_inputs() {
    let dir = common::temp_dir("media-grid-gltf");
    let grids = common::repo_root().join("assets/media/grids");
    for f in ["constant.vdb", "vector.vdb", "half.vdb", "background.vdb", "root_tile.vdb"] {
        std::fs::copy(grids.join(f), dir.join(f)).unwrap();
    }
    // assets/media/grids/constant.vdb: 16^3 voxels of 1 at voxel size 1/16, so along y through the
    // cube's centre column the density is 1 over [0, 15/16] with the half-voxel ramps of the border
    // on both ends: optical depth 1 (σt = 0.5, 2, 5). Seen from above against the sky at depth 1:
    // exp(-σt) per channel (5 se + 1e-5). half.vdb is the same grid stored as half floats (1 is
    // exact in half precision).
    // background.vdb: background 0.25 and a block of 1 over [0, 3/8]^3 (voxel size 1/8). Its
    // background fills the whole cube, so a column at (1, 1) in the cube's frame, clear of the block,
    // crosses density 0.25 over the cube's height 1.4: optical depth 0.35 σt.
    let s =
        RenderSettings { width: 16, height: 16, spp: 256, max_depth: 1, background: Vec3::ONE, ..Default::default() };
    for (f, column, tau) in [
        ("constant.vdb", -0.03, [0.5, 2.0, 5.0]),
        ("half.vdb", -0.03, [0.5, 2.0, 5.0]),
        ("background.vdb", 0.5, [0.175, 0.7, 1.75]),
    ] {
        let path = cube_gltf(&dir, serde_json::json!({ "uri": f }), false);
        let mut scene = ashlight::scene::load_gltf(&path, &Default::default()).unwrap();
        assert_eq!(scene.density_grids.len(), 1);
        scene.camera = Some(PerspectiveCamera::look_at(
            Vec3::new(column, 3.0, column),
            Vec3::new(column, 0.0, column),
            Vec3::Z,
            0.002,
            "test".into(),
        ));
        check_mean(&format!("{f} in a glTF"), &render(f, &scene, &s), exact(tau), 1e-5);
    }

    let err = |density: serde_json::Value, second: bool| {
        let p = cube_gltf(&dir, density, second);
        ashlight::scene::load_gltf(&p, &Default::default()).unwrap_err().to_string()
    };
    for (density, second, needle) in [
        (serde_json::json!({"uri": "missing.vdb"}), false, "missing.vdb"),
        (serde_json::json!({"uri": "constant.vdb", "grid": "smoke"}), false, "no grid named 'smoke'"),
        (serde_json::json!({"uri": "vector.vdb"}), false, "not a float grid"),
        (serde_json::json!({"uri": "root_tile.vdb"}), false, "too large"),
        (serde_json::json!({"uri": "constant.vdb"}), true, "used by 2 nodes"),
        (serde_json::json!({"file": "constant.vdb"}), false, "unknown key 'file'"),
    ] {
        let e = err(density.clone(), second);
        assert!(e.contains("cube.gltf") && e.contains("material 'smoke'") && e.contains(needle), "{density}: {e}");
    }
}

/// Oblique shadow rays through a lumpy grid (the majorant DDA stepping along all three axes): the
/// floor point under the camera lit by a point light off to the side, against the host's integral
/// of the density along that shadow ray (10^5 midpoints of the trilinear density:
/// DensityGrid::density), ratio and track, majorant grid and global; 5 se + 1e-4 relative (the
/// camera's 0.005 rad field moves the floor point by 1.5e-3).
#[test]
fn oblique_shadow_rays_match_the_host_integral() {
    let grid = grid_over(Vec3::new(-1.9, -0.45, -1.9), Vec3::new(1.9, 0.45, 1.9), UVec3::new(23, 9, 19), |p| {
        let h = ((p.x * 12.9898 + p.y * 78.233 + p.z * 37.719).sin() * 43758.547).fract().abs();
        2.0 * h
    });
    let sigma = Vec3::new(0.2, 0.6, 1.5);
    let mut scene = shadowed_floor(medium(sigma, Vec3::ZERO), grid.clone());
    let light = Vec3::new(1.3, 2.0, 0.7);
    scene.lights[0].position = light;
    scene.lights[0].intensity = Vec3::splat(10.0);
    let x = Vec3::new(0.0, -1.0, 0.0);
    let n = 100_000;
    let mut tau = 0f64;
    for i in 0..n {
        let p = x + (light - x) * ((i as f32 + 0.5) / n as f32);
        let inside = p.y.abs() <= 0.5 && p.x.abs() <= 2.0 && p.z.abs() <= 2.0; // the slab's medium
        tau += inside as u32 as f64 * grid.density(p) as f64 * ((light - x).length() as f64 / n as f64);
    }
    let d2 = (light - x).length_squared() as f64;
    let cos = ((light - x).normalize().y) as f64;
    let unshadowed = 10.0 * cos / d2 / std::f64::consts::PI;
    let expected = [0, 1, 2].map(|c| unshadowed * (-(sigma[c] as f64) * tau).exp());
    eprintln!("optical depth of the unit medium along the shadow ray: {tau:.5}");
    let base = RenderSettings { width: 16, height: 16, spp: 64, max_depth: 2, ..Default::default() };
    for (tr, majorant) in [
        (Transmittance::Ratio, MajorantMode::Grid),
        (Transmittance::Ratio, MajorantMode::Global),
        (Transmittance::Track, MajorantMode::Grid),
    ] {
        let label = format!("oblique shadow rays, {} {majorant:?}", tr.name());
        let s = RenderSettings { transmittance: tr, majorant, ..base.clone() };
        check_mean(&label, &render(&label, &scene, &s), expected, 1e-4 * expected[0]);
    }
}

/// A constant grid of density 1 renders the same image as the homogeneous medium: the scattering
/// slab between the point light and the floor, seen from above through the slab (multiple
/// scattering, NEE from medium vertices through the grid, MIS), image means within 5 combined
/// standard errors sqrt(se_grid² + se_homogeneous²) (the two renders are independent estimates).
#[test]
fn constant_grid_renders_the_homogeneous_image() {
    let m = Medium {
        sigma_a: Vec3::new(0.1, 0.3, 0.6),
        sigma_s: Vec3::new(1.0, 0.8, 0.5),
        emission: Vec3::ZERO,
        phase: Phase::HenyeyGreenstein(0.5),
    };
    let mut grid_scene = shadowed_floor(m, constant_grid());
    grid_scene.camera = Some(PerspectiveCamera::look_at(
        Vec3::new(0.0, 2.0, 1.0),
        Vec3::new(0.0, -1.0, 0.0),
        Vec3::Y,
        0.6,
        "test".into(),
    ));
    let mut homogeneous = grid_scene.clone();
    homogeneous.density_grids.clear();
    let s = RenderSettings {
        width: 24,
        height: 24,
        spp: 128,
        max_depth: 16,
        strategy: Strategy::Mis,
        ..Default::default()
    };
    let a = render("homogeneous slab", &homogeneous, &s);
    let b = render("constant-grid slab", &grid_scene, &RenderSettings { seed: 1, ..s.clone() });
    let (ma, sa) = common::mean_and_standard_error(&a.image);
    let (mb, sb) = common::mean_and_standard_error(&b.image);
    for c in 0..3 {
        let tol = 5.0 * (sa[c] * sa[c] + sb[c] * sb[c]).sqrt();
        eprintln!("channel {c}: homogeneous {:.5} grid {:.5} (tolerance {tol:.1e})", ma[c], mb[c]);
        assert!((ma[c] - mb[c]).abs() <= tol, "channel {c}: homogeneous {} vs grid {}", ma[c], mb[c]);
    }
}

#[test]
fn a_grid_larger_than_one_storage_binding_renders() {
    // The ramp of ramp_grid_transmittance_is_exact_at_every_majorant on a lattice of 330^3 voxels:
    // 35.9 M floats, 144 MiB of density alone, past the 128 MiB a storage-buffer binding holds on
    // lavapipe. Grids live in a uniform texel buffer (2^27 texels), so it renders, with the same exact
    // answer: the density is linear in y, which trilinear interpolation reproduces at any resolution.
    let grid = grid_over(Vec3::new(-2.2, -0.7, -2.2), Vec3::new(2.2, 0.7, 2.2), UVec3::splat(330), |p| {
        4.0 * (p.y + 0.7) / 1.4
    });
    assert!(grid.data.len() * 4 > 128 << 20, "the grid must exceed one storage binding");
    let scene = shadowed_floor(medium(0.5 * SIGMA_T, Vec3::ZERO), grid);
    let s = RenderSettings { width: 16, height: 16, spp: 64, max_depth: 2, ..Default::default() };
    check_mean("ramp on a 330^3 grid", &render("ramp on a 330^3 grid", &scene, &s), exact([0.5, 2.0, 5.0]), 1e-5);
}
