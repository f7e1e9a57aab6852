//! The whole material BSDF (shaders/bsdf/common.glsl: glTF metallic-roughness with the dielectric coat,
//! rough and smooth glass, lobe choice by albedo, one-sample MIS over the non-delta lobes, delta lobes),
//! tested from the GLSL through shaders/tests/sampling.comp, Mitsuba-style:
//!
//! - chi-square goodness of fit of bsdf_sample against bsdf_pdf over the whole sphere: 20 x 40 cells in
//!   (cos theta, phi), one cell for delta samples (expected: N * P(delta lobe)) and one for rejected
//!   proposals (expected: the density's missing mass); expected counts from bsdf_pdf integrated over
//!   each cell on a 12 x 12 midpoint grid (evaluated by the GLSL on the GPU); cells expecting < 5
//!   pooled; alpha = 0.01 with a Sidak correction over the cases of this file;
//! - the density integrates to at most 1 - P(delta) (quadrature tolerance 2e-3), bsdf_eval >= 0 and
//!   finite everywhere, every sample's pdf and weight agree with bsdf_pdf and bsdf_eval / pdf;
//! - reciprocity of the reflection part: f(wo, wi) = f(wi, wo) on every grid point of the upper
//!   hemisphere (relative 1e-3; f32 evaluation);
//! - the sample weights' mean over non-delta samples equals the integral of bsdf_eval (5 standard
//!   errors + 2e-3 quadrature), so the weights, the density and the BSDF tell the same story;
//! - white furnace per BSDF (baseColor 1): the directional albedo, with transmitted weights multiplied
//!   back by eta^2 (radiance transport scales them by 1 / eta^2), is at most 1 + 5 standard errors. The
//!   table printed by `white_furnace_per_bsdf` documents the energy the single-scattering GGX loses.

mod common;

use ashlight::gpu_scene::GpuScene;
use ashlight::scene::{Material, PerspectiveCamera, Scene, Triangle};
use ashlight::test_kernels::{draw_samples_with, SamplingRoutine};
use glam::Vec3;
use std::f64::consts::TAU;

const SAMPLES: u32 = 1 << 20;
const ROWS: usize = 20;
const COLS: usize = 40;
const SUB: usize = 12;

/// A test material: glTF parameters with a white base unless said.
#[derive(Clone, Copy)]
struct Spec {
    name: &'static str,
    base: [f32; 3],
    metallic: f32,
    roughness: f32,
    transmission: f32,
    specular: f32,
    thin: bool,
}

const fn spec(name: &'static str, metallic: f32, roughness: f32, transmission: f32, specular: f32) -> Spec {
    Spec { name, base: [1.0, 1.0, 1.0], metallic, roughness, transmission, specular, thin: false }
}

/// The chi-square cases: (material, cos theta_o, entering). Roughness >= 0.35 (alpha >= 0.12): the fixed
/// 12 x 12 midpoint grid per cell integrates such lobes to ~1e-3; narrower ones would need adaptive
/// integration (see tests/sampling_chi2.rs).
fn chi2_cases() -> Vec<(Spec, f32, bool)> {
    let coat = Spec { base: [0.8, 0.5, 0.2], ..spec("coat r0.4", 0.0, 0.4, 0.0, 1.0) };
    let coat_smooth = Spec { base: [0.8, 0.5, 0.2], ..spec("smooth coat", 0.0, 0.0, 0.0, 1.0) };
    let metal = Spec { base: [0.9, 0.6, 0.3], ..spec("metal r0.5", 1.0, 0.5, 0.0, 1.0) };
    let mixed = Spec { base: [0.7, 0.7, 0.4], ..spec("half metal r0.6", 0.5, 0.6, 0.0, 1.0) };
    let glass = spec("rough glass r0.5", 0.0, 0.5, 1.0, 1.0);
    let glass_thin = Spec { thin: true, ..spec("thin rough glass r0.5", 0.0, 0.5, 1.0, 1.0) };
    let half_glass = Spec { base: [0.9, 0.8, 0.7], ..spec("half glass r0.4 + coat", 0.0, 0.4, 0.5, 1.0) };
    vec![
        (coat, 0.8, true),
        (coat, 0.2, true),
        (coat_smooth, 0.6, true),
        (metal, 0.7, true),
        (mixed, 0.4, true),
        (glass, 0.8, true),
        (glass, 0.3, true),
        (glass, 0.9, false),
        (glass, 0.5, false), // partly beyond the critical angle
        (glass_thin, 0.6, true),
        (half_glass, 0.7, true),
    ]
}

fn material(s: &Spec) -> Material {
    Material {
        metallic: s.metallic,
        roughness: s.roughness,
        transmission: s.transmission,
        specular: s.specular,
        thin_walled: s.thin,
        ..Material::lambertian(s.name, Vec3::from(s.base))
    }
}

/// One emissive triangle (the test kernel binds the emitter table) and the test materials after it.
fn scene(specs: &[Spec]) -> Scene {
    let mut materials = vec![Material { emission: Vec3::ONE, ..Material::lambertian("emitter", Vec3::splat(0.5)) }];
    materials.extend(specs.iter().map(material));
    Scene {
        name: "bsdf test".into(),
        triangles: vec![Triangle { p: [Vec3::ZERO, Vec3::X, Vec3::Y], n: None, material: 0 }],
        materials,
        camera: Some(PerspectiveCamera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Y, 0.8, "test".into())),
        warnings: vec![],
        uvs: vec![],
        textures: vec![],
        tangents: vec![],
        lights: vec![],
        bounds_min: Vec3::ZERO,
        bounds_max: Vec3::ONE,
        density_grids: vec![],
    }
}

fn cell_of(w: [f32; 3]) -> usize {
    let mu = w[2].clamp(-1.0, 1.0);
    let r = (((mu + 1.0) * 0.5 * ROWS as f32) as usize).min(ROWS - 1);
    let phi = w[1].atan2(w[0]).rem_euclid(std::f32::consts::TAU);
    let c = ((phi / std::f32::consts::TAU * COLS as f32) as usize).min(COLS - 1);
    r * COLS + c
}

#[test]
fn material_bsdf_sampling_chi_square() {
    let cases = chi2_cases();
    let specs: Vec<Spec> = cases.iter().map(|c| c.0).collect();
    let ctx = common::validated_context();
    let gpu = GpuScene::upload(&ctx, &scene(&specs), Vec3::ZERO).unwrap();
    let alpha = 1.0 - (1.0 - 0.01f64).powf(1.0 / cases.len() as f64);
    let n = SAMPLES as f64;
    let (grid_rows, grid_cols) = (ROWS * SUB, COLS * SUB);
    let d_omega = (2.0 / grid_rows as f64) * (TAU / grid_cols as f64);
    let mut failures = Vec::new();
    for (k, (s, cos_o, entering)) in cases.iter().enumerate() {
        let index = (k + 1) as f32;
        let flag = if *entering { 1.0 } else { 0.0 };
        let params = [*cos_o, 0.0, flag, index];
        let samples = draw_samples_with(&ctx, &gpu, SamplingRoutine::BsdfSample, SAMPLES, 11, params).unwrap();
        let weights = draw_samples_with(&ctx, &gpu, SamplingRoutine::BsdfWeight, SAMPLES, 11, params).unwrap();
        let count = (grid_rows * grid_cols) as u32;
        let grid =
            draw_samples_with(&ctx, &gpu, SamplingRoutine::BsdfGrid, count, 0, [*cos_o, grid_rows as f32, flag, index])
                .unwrap();
        let label = format!("{} at cos {cos_o}{}", s.name, if *entering { "" } else { " (leaving)" });

        // Observed: sphere cells, then delta, then rejected.
        let mut observed = vec![0.0; ROWS * COLS + 2];
        let (mut w_sum, mut w2_sum) = (0.0f64, 0.0f64); // non-delta weights, green channel
        for (smp, w) in samples.iter().zip(&weights) {
            assert!(!smp[3].is_nan(), "{label}: a sample's pdf or weight disagrees with bsdf_pdf / bsdf_eval");
            if smp[3] == 0.0 {
                observed[ROWS * COLS + 1] += 1.0;
            } else if smp[3] < 0.0 {
                assert_eq!(w[3], 1.0, "{label}: the weight kernel disagrees about a delta sample");
                observed[ROWS * COLS] += 1.0;
            } else {
                observed[cell_of([smp[0], smp[1], smp[2]])] += 1.0;
                w_sum += w[1] as f64;
                w2_sum += (w[1] as f64).powi(2);
            }
        }
        // Expected from bsdf_pdf on the grid.
        let mut expected = vec![0.0; ROWS * COLS + 2];
        let (mut mass, mut eval_integral, mut worst_reciprocity) = (0.0f64, 0.0f64, 0.0f64);
        let wo = [(1.0 - (*cos_o as f64).powi(2)).max(0.0).sqrt(), 0.0, *cos_o as f64];
        for (i, g) in grid.iter().enumerate() {
            assert!(!g[0].is_nan(), "{label}: bsdf_eval negative or non-finite, or a bad pdf, at grid point {i}");
            let (r, c) = (i / grid_cols, i % grid_cols);
            let m = g[0] as f64 * d_omega;
            expected[(r / SUB) * COLS + c / SUB] += n * m;
            mass += m;
            eval_integral += g[1] as f64 * d_omega;
            let mu = -1.0 + 2.0 * (r as f64 + 0.5) / grid_rows as f64;
            if mu > 0.0 {
                // f(wo, wi) = eval(wo, wi) / cos_i, f(wi, wo) = eval(wi, wo) / cos_o.
                let (f, f_rev) = (g[1] as f64 / mu, g[2] as f64 / wo[2]);
                let scale = f.abs().max(f_rev.abs()).max(1e-3);
                worst_reciprocity = worst_reciprocity.max((f - f_rev).abs() / scale);
            }
        }
        let p_delta = grid[0][3] as f64;
        expected[ROWS * COLS] = n * p_delta;
        expected[ROWS * COLS + 1] = n * (1.0 - mass - p_delta).max(0.0);
        let (stat, dof, pv) = common::chi_square(&observed, &expected);
        let mean = w_sum / n;
        let se = ((w2_sum / n - mean * mean) / n).sqrt();
        eprintln!(
            "{label}: chi2 {stat:.1} ({dof} dof), p = {pv:.4}; pdf mass {mass:.5} + P(delta) {p_delta:.4}; rejected {:.5}; non-delta albedo {mean:.4} +- {se:.4} vs integral of eval {eval_integral:.4}; reciprocity {worst_reciprocity:.1e}",
            observed[ROWS * COLS + 1] / n
        );
        if pv <= alpha {
            failures.push(format!("{label}: chi-square p = {pv}"));
        }
        assert!(mass + p_delta <= 1.0 + 2e-3, "{label}: the density integrates to {mass} + delta {p_delta} > 1");
        assert!(
            (mean - eval_integral).abs() < 5.0 * se + 2e-3,
            "{label}: sample weights average {mean} but bsdf_eval integrates to {eval_integral}"
        );
        assert!(worst_reciprocity < 1e-3, "{label}: f(wo, wi) != f(wi, wo) by {worst_reciprocity} (relative)");
    }
    assert!(failures.is_empty(), "chi-square failures (alpha {alpha:.2e}): {failures:#?}");
    common::assert_no_validation_messages(&ctx);
}

/// The white furnace per BSDF (baseColor 1): directional albedo E[weight] at several roughness values
/// and incident angles, transmitted weights multiplied by eta^2 to undo radiance scaling. Energy must not
/// be created (<= 1 + 5 se + 2e-3); what single-scattering GGX loses (metal, glass) is printed as the
/// table of the closing note. Smooth glass and the smooth mirror must be lossless (1 within 5 se), and
/// the coat over a white base reflects 1 at every roughness (its diffuse base receives what the coat
/// does not reflect: albedo scaling, src/bsdf_tables/).
#[test]
fn white_furnace_per_bsdf() {
    let roughness = [0.0f32, 0.2, 0.5, 1.0];
    let mut specs = Vec::new();
    for &r in &roughness {
        specs.push(spec("coat (F0 0.04) over white diffuse", 0.0, r, 0.0, 1.0));
        specs.push(spec("metal F0 1", 1.0, r, 0.0, 1.0));
        specs.push(spec("glass ior 1.5", 0.0, r, 1.0, 1.0));
        specs.push(Spec { thin: true, ..spec("thin glass ior 1.5", 0.0, r, 1.0, 1.0) });
    }
    let ctx = common::validated_context();
    let gpu = GpuScene::upload(&ctx, &scene(&specs), Vec3::ZERO).unwrap();
    let eta: f64 = 1.5;
    eprintln!("{:<36} {:>5} {:>6} {:>9} {:>9}", "BSDF", "rough", "cos_o", "entering", "albedo");
    for (k, s) in specs.iter().enumerate() {
        let glass = s.transmission > 0.0;
        for &cos_o in &[1.0f32, 0.5, 0.1] {
            for entering in if glass && !s.thin { vec![true, false] } else { vec![true] } {
                let flag = if entering { 1.0 } else { 0.0 };
                let params = [cos_o, 0.0, flag, (k + 1) as f32];
                let dirs = draw_samples_with(&ctx, &gpu, SamplingRoutine::BsdfSample, 1 << 18, 5, params).unwrap();
                let w = draw_samples_with(&ctx, &gpu, SamplingRoutine::BsdfWeight, 1 << 18, 5, params).unwrap();
                // Radiance through a refraction carries 1 / eta_rel^2; energy carries 1.
                let eta_rel = if entering { eta } else { 1.0 / eta };
                let vals: Vec<f64> = dirs
                    .iter()
                    .zip(&w)
                    .map(|(d, w)| {
                        let refracted = glass && !s.thin && d[2] < 0.0;
                        w[1] as f64 * if refracted { eta_rel * eta_rel } else { 1.0 }
                    })
                    .collect();
                let n = vals.len() as f64;
                let mean = vals.iter().sum::<f64>() / n;
                let se = (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
                eprintln!("{:<36} {:>5} {:>6} {:>9} {:>9.4} +- {:.4}", s.name, s.roughness, cos_o, entering, mean, se);
                assert!(vals.iter().all(|v| v.is_finite() && *v >= 0.0), "{}: a non-finite weight", s.name);
                assert!(
                    mean <= 1.0 + 5.0 * se + 2e-3,
                    "{} r {}: albedo {mean} > 1 creates energy",
                    s.name,
                    s.roughness
                );
                // The coat passes to the white base what it does not reflect (albedo scaling; the
                // tables' interpolation allows 2e-3).
                if s.metallic == 0.0 && s.transmission == 0.0 {
                    assert!((mean - 1.0).abs() <= 5.0 * se + 2e-3, "{}: coat over white loses energy: {mean}", s.name);
                }
                if s.roughness == 0.0 && s.metallic + s.transmission > 0.0 {
                    assert!((mean - 1.0).abs() <= 5.0 * se + 1e-5, "{}: smooth lobe loses energy: {mean}", s.name);
                }
            }
        }
    }
    common::assert_no_validation_messages(&ctx);
}
