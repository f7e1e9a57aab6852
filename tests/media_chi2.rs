//! Chi-square goodness of fit of the media sampling routines, run on the GLSL itself through
//! shaders/tests/sampling.comp (modes 7 and 8):
//! - each phase function (isotropic, Rayleigh, Henyey–Greenstein at g = 0.7, -0.3, 0.95, 0.0005): 2^20
//!   directions binned into 100 cells in cos(theta) (equal probability under the analytic CDF written
//!   here in Rust, independently of the GLSL) x 4 in phi; the pdf each sample reports against the
//!   analytic formula (1e-3 relative); the mean cosine against g (5 standard errors);
//! - free-flight distances with spectral MIS over the channels: 2^20 samples in 100 cells of equal
//!   probability under the mixture CDF mean_k (1 - exp(-σ_k t)) plus the passage cell, for grey,
//!   chromatic, one clear channel and a dense case; and the weights' mean per channel = 1 (collision
//!   and passage probabilities of each channel sum to 1), within 5 standard errors.
//!
//! α = 0.01 over all chi-square cases with Šidák's correction.

mod common;

use ashlight::gpu_scene::GpuScene;
use ashlight::scene::{Material, PerspectiveCamera, Scene, Triangle};
use ashlight::test_kernels::{draw_samples_with, SamplingRoutine};
use glam::Vec3;

const SAMPLES: u32 = 1 << 20;
const PHASE_CASES: [(u32, f32); 6] = [(0, 0.0), (2, 0.0), (1, 0.7), (1, -0.3), (1, 0.95), (1, 0.0005)];
const FLIGHT_CASES: [([f32; 3], f32); 5] = [
    ([1.0, 1.0, 1.0], 2.0),
    ([0.3, 1.0, 4.0], 1.5),
    ([2.0, 0.0, 0.5], 1.0),
    ([1000.0, 800.0, 1200.0], 1.0),
    ([1e-6, 2e-6, 1e-5], 1.0),
];

fn alpha() -> f64 {
    1.0 - (1.0 - 0.01f64).powf(1.0 / (PHASE_CASES.len() + FLIGHT_CASES.len()) as f64)
}

/// The sampling kernel's bindings need a scene with an emitter; one triangle does.
fn gpu_scene(ctx: &std::sync::Arc<ashlight::vk::Context>) -> GpuScene {
    let s = Scene {
        name: "emitter".into(),
        triangles: vec![Triangle { p: [Vec3::ZERO, Vec3::X, Vec3::Y], n: None, material: 0 }],
        materials: vec![Material { emission: Vec3::ONE, ..Material::lambertian("e", Vec3::ONE) }],
        camera: Some(PerspectiveCamera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Y, 1.0, "t".into())),
        warnings: vec![],
        uvs: vec![],
        textures: vec![],
        tangents: vec![],
        lights: vec![],
        bounds_min: Vec3::ZERO,
        bounds_max: Vec3::ONE,
        density_grids: vec![],
    };
    GpuScene::upload(ctx, &s, Vec3::ZERO).unwrap()
}

/// CDF of cos(theta) in [-1, 1] and the density over the sphere, analytic.
fn phase_cdf(t: u32, g: f64, mu: f64) -> f64 {
    match t {
        0 => 0.5 * (mu + 1.0),
        2 => (mu * mu * mu + 3.0 * mu + 4.0) / 8.0,
        _ => (1.0 - g * g) / (2.0 * g) * ((1.0 + g * g - 2.0 * g * mu).powf(-0.5) - 1.0 / (1.0 + g)),
    }
}
fn phase_pdf(t: u32, g: f64, mu: f64) -> f64 {
    use std::f64::consts::PI;
    match t {
        0 => 0.25 / PI,
        2 => 3.0 / (16.0 * PI) * (1.0 + mu * mu),
        _ => (1.0 - g * g) / (4.0 * PI * (1.0 + g * g - 2.0 * g * mu).powf(1.5)),
    }
}

#[test]
fn phase_functions_sample_their_densities() {
    let ctx = common::validated_context();
    let gpu = gpu_scene(&ctx);
    for (k, &(t, g)) in PHASE_CASES.iter().enumerate() {
        let g64 = g as f64;
        let s = draw_samples_with(&ctx, &gpu, SamplingRoutine::Phase, SAMPLES, 11 + k as u32, [t as f32, g, 0.0, 0.0])
            .unwrap();
        // Cells: 100 in cos(theta) with edges at the analytic quantiles (bisection), x 4 in phi.
        let (rows, cols) = (100usize, 4usize);
        let quantile = |p: f64| {
            let (mut lo, mut hi) = (-1.0f64, 1.0f64);
            for _ in 0..60 {
                let m = 0.5 * (lo + hi);
                if phase_cdf(t, g64, m) < p {
                    lo = m
                } else {
                    hi = m
                }
            }
            0.5 * (lo + hi)
        };
        let edges: Vec<f64> = (0..=rows)
            .map(|i| {
                if i == 0 {
                    -1.0
                } else if i == rows {
                    1.0
                } else {
                    quantile(i as f64 / rows as f64)
                }
            })
            .collect();
        let mut observed = vec![0f64; rows * cols];
        let mut expected = vec![0f64; rows * cols];
        for r in 0..rows {
            let p = phase_cdf(t, g64, edges[r + 1]) - phase_cdf(t, g64, edges[r]);
            for c in 0..cols {
                expected[r * cols + c] = p / cols as f64 * SAMPLES as f64;
            }
        }
        let (mut sum_mu, mut sum_mu2) = (0f64, 0f64);
        for w in &s {
            let mu = (w[2] as f64).clamp(-1.0, 1.0);
            assert!(w[3].is_finite(), "phase {t} g {g}: the reported pdf disagrees with phase_eval");
            let exact = phase_pdf(t, g64, mu);
            assert!((w[3] as f64 - exact).abs() <= 1e-3 * exact + 1e-6, "phase {t} g {g}: pdf {} vs {exact}", w[3]);
            let len = (w[0] as f64).hypot(w[1] as f64).hypot(w[2] as f64);
            assert!((len - 1.0).abs() < 1e-4, "not a unit direction");
            let r = edges.partition_point(|&e| e <= mu).clamp(1, rows) - 1;
            let phi = (w[1] as f64).atan2(w[0] as f64).rem_euclid(std::f64::consts::TAU);
            let c = ((phi / std::f64::consts::TAU * cols as f64) as usize).min(cols - 1);
            observed[r * cols + c] += 1.0;
            sum_mu += mu;
            sum_mu2 += mu * mu;
        }
        let (stat, dof, p) = common::chi_square(&observed, &expected);
        let n = SAMPLES as f64;
        let mean = sum_mu / n;
        let se = ((sum_mu2 / n - mean * mean) / n).sqrt();
        // HG's mean cosine is g; isotropic and Rayleigh are symmetric (0).
        let g_expected = if t == 1 { g64 } else { 0.0 };
        eprintln!(
            "phase {t} g {g}: chi2 {stat:.1} dof {dof} p {p:.3}; mean cos {mean:.5} (g {g_expected}, se {se:.1e})"
        );
        assert!(p > alpha(), "phase {t} g {g}: chi-square p = {p}");
        // The near-isotropic HG (|g| <= 1e-3) is sampled as isotropic: its mean cosine is 0, within
        // 5 se (about 3e-3) of g = 5e-4.
        assert!((mean - g_expected).abs() <= 5.0 * se, "phase {t} g {g}: mean cosine {mean} vs {g_expected}");
    }
    common::assert_no_validation_messages(&ctx);
}

#[test]
fn free_flight_samples_the_mixture_of_channels() {
    let ctx = common::validated_context();
    let gpu = gpu_scene(&ctx);
    for (k, &(sigma, t_max)) in FLIGHT_CASES.iter().enumerate() {
        let s = draw_samples_with(
            &ctx,
            &gpu,
            SamplingRoutine::FreeFlight,
            SAMPLES,
            100 + k as u32,
            [sigma[0], sigma[1], sigma[2], t_max],
        )
        .unwrap();
        let sig = sigma.map(|x| x as f64);
        let cdf = |t: f64| sig.iter().map(|&s| 1.0 - (-s * t).exp()).sum::<f64>() / 3.0;
        let p_collide = cdf(t_max as f64);
        // 100 cells of equal probability over [0, t_max) (bisection on the CDF), then the passage.
        let cells = 100usize;
        let mut edges = vec![0.0f64];
        for i in 1..cells {
            let target = p_collide * i as f64 / cells as f64;
            let (mut lo, mut hi) = (0.0f64, t_max as f64);
            for _ in 0..80 {
                let m = 0.5 * (lo + hi);
                if cdf(m) < target {
                    lo = m
                } else {
                    hi = m
                }
            }
            edges.push(0.5 * (lo + hi));
        }
        edges.push(t_max as f64);
        let n = SAMPLES as f64;
        let mut expected: Vec<f64> = (0..cells).map(|i| (cdf(edges[i + 1]) - cdf(edges[i])) * n).collect();
        expected.push((1.0 - p_collide) * n);
        let mut observed = vec![0f64; cells + 1];
        let (mut sum_w, mut sum_w2) = ([0f64; 3], [0f64; 3]);
        for w in &s {
            if w[0] < 0.0 {
                observed[cells] += 1.0;
            } else {
                assert!(w[0] >= 0.0 && (w[0] as f64) < t_max as f64, "collision at {} beyond t_max", w[0]);
                let i = edges.partition_point(|&e| e <= w[0] as f64).clamp(1, cells) - 1;
                observed[i] += 1.0;
            }
            for c in 0..3 {
                assert!(w[1 + c].is_finite() && w[1 + c] >= 0.0, "weight {:?}", w);
                sum_w[c] += w[1 + c] as f64;
                sum_w2[c] += (w[1 + c] as f64).powi(2);
            }
        }
        let (stat, dof, p) = common::chi_square(&observed, &expected);
        eprintln!("free flight sigma {sigma:?} t_max {t_max}: chi2 {stat:.1} dof {dof} p {p:.3}");
        assert!(p > alpha(), "free flight sigma {sigma:?}: chi-square p = {p}");
        // With sigma_s = sigma_t, the weight is sigma_t T / pdf at a collision and T / P at a passage:
        // E[weight_k] = P_k(collision) + P_k(passage) = 1 for every channel.
        for c in 0..3 {
            let mean = sum_w[c] / n;
            let se = ((sum_w2[c] / n - mean * mean).max(0.0) / n).sqrt();
            eprintln!("  channel {c}: mean weight {mean:.5} (se {se:.1e})");
            assert!((mean - 1.0).abs() <= 5.0 * se + 1e-6, "free flight {sigma:?}: channel {c} weight mean {mean}");
        }
    }
    common::assert_no_validation_messages(&ctx);
}
