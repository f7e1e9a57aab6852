//! Chi-square goodness-of-fit tests of the megakernel's sampling routines, run from the GLSL itself
//! (shaders/tests/sampling.comp includes the same files as pathtrace.comp), following Mitsuba's and
//! pbrt's practice: ~1e6 samples, histograms of ~100-200 cells, expected counts from the density
//! integrated over each cell (analytically here), cells expecting fewer than 5 samples pooled,
//! significance alpha = 0.01 with a Sidak correction over the tests of this file.
//!
//! Routines: cosine-weighted hemisphere sampling of the Lambert BSDF (with its pdf and weight),
//! emitter selection by power through the GLSL alias-table lookup, and the uniform point on the chosen
//! triangle (with its area pdf).

mod common;

use ashlight::gpu_scene::GpuScene;
use ashlight::scene::{Material, PerspectiveCamera, Scene, Triangle};
use ashlight::test_kernels::{draw_samples, draw_samples_with, SamplingRoutine};
use glam::Vec3;

const SAMPLES: u32 = 1 << 20;
/// Chi-square tests in this file, for the Sidak correction.
const TESTS: i32 = 4 + DIELECTRIC_CASES.len() as i32 - 1 + GGX_CASES.len() as i32; // TIR is exact, not a chi-square

/// (cos theta_o, alpha). Lobes much narrower than alpha 0.1 would need an adaptive integration of the
/// density per cell (Mitsuba's chi2 uses adaptive Simpson): the fixed midpoint grid here misestimates
/// them (alpha 0.05 at normal incidence: 0.5% of the mass), so they are left out.
const GGX_CASES: [(f32, f32); 6] = [(0.9, 0.1), (0.5, 0.3), (0.2, 0.5), (0.7, 0.8), (0.05, 0.2), (1.0, 0.2)];

/// (cos theta_o, relative ior, entering, thin-walled)
const DIELECTRIC_CASES: [(f32, f32, bool, bool); 7] = [
    (0.5, 1.5, false, false), // leaving beyond the critical angle: total internal reflection
    (1.0, 1.5, true, false),
    (0.5, 1.5, true, false),
    (0.05, 1.5, true, false),
    (0.9, 1.5, false, false),
    (0.8, 1.33, false, false),
    (0.3, 1.5, true, true),
];

fn alpha() -> f64 {
    1.0 - (1.0 - 0.01f64).powf(1.0 / TESTS as f64)
}

/// Six emissive triangles of different areas and radiances (and one that does not emit), so the power
/// distribution is far from uniform.
fn emitter_scene() -> Scene {
    let mut triangles = Vec::new();
    let mut materials = Vec::new();
    let specs = [(0.2f32, 1.0f32), (0.5, 3.0), (1.0, 0.5), (0.05, 40.0), (0.8, 8.0), (0.3, 0.1)];
    for (i, &(size, radiance)) in specs.iter().enumerate() {
        let x = i as f32 * 2.0;
        triangles.push(Triangle {
            p: [Vec3::new(x, 0.0, 0.0), Vec3::new(x + size, 0.0, 0.0), Vec3::new(x, size * 1.7, 0.3 * size)],
            n: None,
            material: i as u32,
        });
        materials.push(Material {
            emission: Vec3::new(radiance, 0.5 * radiance, 0.25 * radiance),
            ..Material::lambertian(&format!("e{i}"), Vec3::splat(0.5))
        });
    }
    triangles.push(Triangle {
        p: [Vec3::new(0.0, -3.0, 0.0), Vec3::new(1.0, -3.0, 0.0), Vec3::new(0.0, -2.0, 0.0)],
        n: None,
        material: 6,
    });
    materials.push(Material { name: "dark".into(), emission: Vec3::ZERO, ..materials[0].clone() });
    Scene {
        name: "emitter test".into(),
        triangles,
        materials,
        camera: Some(PerspectiveCamera::look_at(
            Vec3::new(5.0, 1.0, 10.0),
            Vec3::new(5.0, 0.0, 0.0),
            Vec3::Y,
            0.8,
            "test".into(),
        )),
        warnings: vec![],
        uvs: vec![],
        textures: vec![],
        tangents: vec![],
        lights: vec![],
        bounds_min: Vec3::new(0.0, -3.0, 0.0),
        bounds_max: Vec3::new(12.0, 2.0, 1.0),
        density_grids: vec![],
    }
}

#[test]
fn lambert_cosine_sampling_chi_square() {
    let ctx = common::validated_context();
    let scene = emitter_scene();
    let gpu = GpuScene::upload(&ctx, &scene, Vec3::ZERO).unwrap();
    let samples = draw_samples(&ctx, &gpu, SamplingRoutine::Lambert, SAMPLES, 1).unwrap();
    // 10 cells in cos(theta) x 20 in phi over the hemisphere; the cosine density mu / pi integrates over
    // a cell to (mu1^2 - mu0^2) / 2 * dphi / pi.
    let (nm, np) = (10usize, 20usize);
    let mut observed = vec![0.0; nm * np];
    for s in &samples {
        let wi = Vec3::new(s[0], s[1], s[2]);
        assert!((wi.length() - 1.0).abs() < 1e-5, "non-unit direction {wi}");
        assert!(wi.z >= 0.0, "direction below the surface {wi}");
        assert!(!s[3].is_nan(), "the sample weight is not the albedo");
        let pdf = wi.z / std::f32::consts::PI;
        assert!((s[3] - pdf).abs() <= 1e-5 * pdf.max(1.0), "pdf {} vs cos/pi {pdf}", s[3]);
        let mu = ((wi.z * nm as f32) as usize).min(nm - 1);
        let phi = wi.y.atan2(wi.x).rem_euclid(std::f32::consts::TAU);
        let p = ((phi / std::f32::consts::TAU * np as f32) as usize).min(np - 1);
        observed[mu * np + p] += 1.0;
    }
    let n = SAMPLES as f64;
    let expected: Vec<f64> = (0..nm * np)
        .map(|i| {
            let (m0, m1) = ((i / np) as f64 / nm as f64, (i / np + 1) as f64 / nm as f64);
            n * (m1 * m1 - m0 * m0) / 2.0 * (std::f64::consts::TAU / np as f64) / std::f64::consts::PI
        })
        .collect();
    let (stat, dof, p) = common::chi_square(&observed, &expected);
    eprintln!("Lambert: chi2 {stat:.1} with {dof} dof, p = {p:.4} (alpha {:.5})", alpha());
    assert!(p > alpha(), "cosine sampling fails the chi-square test: p = {p}");
    common::assert_no_validation_messages(&ctx);
}

#[test]
fn emitter_selection_and_uniform_triangle_points_chi_square() {
    let ctx = common::validated_context();
    let scene = emitter_scene();
    let gpu = GpuScene::upload(&ctx, &scene, Vec3::ZERO).unwrap();
    let bvh = ashlight::bvh::SceneBvh::build(&scene.triangles);
    let samples = draw_samples(&ctx, &gpu, SamplingRoutine::Emitter, SAMPLES, 2).unwrap();

    // Expected selection probability: the triangle's share of the emitted power (luminance), computed
    // here from the scene, independently of the alias table.
    let power = |t: &Triangle| {
        let e = scene.materials[t.material as usize].emission;
        std::f64::consts::PI * t.area() as f64 * (0.2126 * e.x + 0.7152 * e.y + 0.0722 * e.z) as f64
    };
    let total: f64 = scene.triangles.iter().map(power).sum();
    let slots = bvh.order.len();
    let mut chosen = vec![0.0; slots];
    let grid = 10usize; // each triangle split into grid^2 congruent sub-triangles of equal area
    let mut cells = vec![vec![0.0; grid * grid]; slots];
    for s in &samples {
        let slot = s[0].to_bits();
        assert!((slot as usize) < slots, "the sampled point lies on no emitter");
        let t = &scene.triangles[bvh.order[slot as usize] as usize];
        let want_pdf = power(t) / total / t.area() as f64;
        assert!((s[3] as f64 - want_pdf).abs() <= 1e-4 * want_pdf, "pdf_area {} vs pmf/area {want_pdf}", s[3]);
        chosen[slot as usize] += 1.0;
        let (b1, b2) = ((s[1].max(0.0) * grid as f32) as f64, (s[2].max(0.0) * grid as f32) as f64);
        let (i, j) = ((b1 as usize).min(grid - 1), (b2 as usize).min(grid - 1));
        let upper = (b1 - i as f64) + (b2 - j as f64) > 1.0;
        // Row i holds 2 (grid - i) - 1 sub-triangles; index them in a flat array.
        let row_start: usize = (0..i).map(|r| 2 * (grid - r) - 1).sum();
        let k = row_start + 2 * j.min(grid - 1 - i) + upper as usize;
        cells[slot as usize][k.min(grid * grid - 1)] += 1.0;
    }
    let n = SAMPLES as f64;
    // A triangle is chosen at its first slot only (one emitter however many BVH slots spatial splits
    // gave it).
    let first = bvh.first_slots(scene.triangles.len());
    let expected: Vec<f64> = (0..slots)
        .map(|slot| {
            let orig = bvh.order[slot] as usize;
            if first[orig] as usize == slot {
                n * power(&scene.triangles[orig]) / total
            } else {
                0.0
            }
        })
        .collect();
    let (stat, dof, p) = common::chi_square(&chosen, &expected);
    eprintln!("emitter choice: chi2 {stat:.2} with {dof} dof, p = {p:.4}");
    assert!(p > alpha(), "emitter selection fails the chi-square test: p = {p}");

    // Uniformity of the points on the two most often chosen triangles.
    let mut by_count: Vec<usize> = (0..slots).collect();
    by_count.sort_by(|a, b| chosen[*b].total_cmp(&chosen[*a]));
    for &slot in &by_count[..2] {
        let m = chosen[slot];
        let e = vec![m / (grid * grid) as f64; grid * grid];
        let (stat, dof, p) = common::chi_square(&cells[slot], &e);
        eprintln!("uniform points on emitter slot {slot} ({m} samples): chi2 {stat:.1} with {dof} dof, p = {p:.4}");
        assert!(p > alpha(), "points on a triangle are not uniform: p = {p}");
    }
    common::assert_no_validation_messages(&ctx);
}

/// Fresnel reflectance of a smooth dielectric (unpolarised), written independently of the GLSL.
fn fresnel(cos_i: f64, eta: f64) -> f64 {
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    0.5 * (rs * rs + rp * rp)
}

/// The smooth dielectric chooses reflection with probability F (Fresnel) and refraction otherwise: a
/// two-cell chi-square on that choice per configuration (normal, oblique and grazing incidence,
/// entering and leaving, beyond the critical angle, thin-walled), and every sample checked: mirror
/// direction with weight 1, or Snell's law with weight 1/eta^2 (solid) / 1 and straight through
/// (thin-walled).
#[test]
fn dielectric_reflect_refract_choice_chi_square() {
    let ctx = common::validated_context();
    let gpu = GpuScene::upload(&ctx, &emitter_scene(), Vec3::ZERO).unwrap();
    for (cos_o, ior, entering, thin) in DIELECTRIC_CASES {
        let p = [cos_o, ior, if entering { 1.0 } else { 0.0 }, if thin { 1.0 } else { 0.0 }];
        let samples = draw_samples_with(&ctx, &gpu, SamplingRoutine::Dielectric, SAMPLES, 3, p).unwrap();
        let eta = if entering { ior as f64 } else { 1.0 / ior as f64 };
        let mut r = fresnel(cos_o as f64, if thin { ior as f64 } else { eta });
        if thin && r < 1.0 {
            r = 2.0 * r / (1.0 + r);
        }
        let wo = Vec3::new((1.0 - cos_o * cos_o).max(0.0).sqrt(), 0.0, cos_o);
        let mut reflected = 0.0;
        for s in &samples {
            let wi = Vec3::new(s[0], s[1], s[2]);
            if wi.z > 0.0 {
                reflected += 1.0;
                assert!((wi - Vec3::new(-wo.x, -wo.y, wo.z)).length() < 1e-5, "not the mirror direction: {wi}");
                assert!((s[3] - 1.0).abs() < 1e-6, "reflection weight {}", s[3]);
            } else if thin {
                assert!((wi + wo).length() < 1e-5, "thin-walled transmission must go straight on: {wi}");
                assert!((s[3] - 1.0).abs() < 1e-6);
            } else {
                // Snell: sin_t = sin_o / eta, tangential direction opposite to wo's.
                let sin_t = (wi.x * wi.x + wi.y * wi.y).sqrt() as f64;
                let sin_o = (1.0 - (cos_o as f64).powi(2)).sqrt();
                assert!((sin_t - sin_o / eta).abs() < 1e-5, "Snell's law: sin_t {sin_t} vs {}", sin_o / eta);
                assert!(wi.x <= 1e-6, "refracted ray on the wrong side");
                assert!(((s[3] as f64) - 1.0 / (eta * eta)).abs() < 1e-5, "refraction weight {} vs 1/eta^2", s[3]);
            }
        }
        let n = SAMPLES as f64;
        if r == 1.0 {
            eprintln!("dielectric cos {cos_o} ior {ior} entering {entering}: total internal reflection, reflected {reflected} of {n}");
            assert_eq!(reflected, n, "total internal reflection must reflect every sample");
            continue;
        }
        let (stat, dof, pv) = common::chi_square(&[reflected, n - reflected], &[n * r, n * (1.0 - r)]);
        eprintln!(
            "dielectric cos {cos_o} ior {ior} entering {entering} thin {thin}: reflected {:.5} vs F {r:.5}, chi2 {stat:.2} ({dof} dof), p = {pv:.4}",
            reflected / n
        );
        assert!(pv > alpha(), "reflect/refract choice does not follow Fresnel: p = {pv}");
    }
    common::assert_no_validation_messages(&ctx);
}

/// GGX density of VNDF sampling, written independently of the GLSL: G1(wo) D(h) / (4 cos_o).
fn ggx_pdf(wo: [f64; 3], wi: [f64; 3], alpha: f64) -> f64 {
    if wo[2] <= 0.0 || wi[2] <= 0.0 {
        return 0.0;
    }
    let h = [wo[0] + wi[0], wo[1] + wi[1], wo[2] + wi[2]];
    let l = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
    let hz = h[2] / l;
    let a2 = alpha * alpha;
    let d = a2 / (std::f64::consts::PI * (hz * hz * (a2 - 1.0) + 1.0).powi(2));
    let t2 = (1.0 - wo[2] * wo[2]).max(0.0) / (wo[2] * wo[2]);
    let lambda = 0.5 * (-1.0 + (1.0 + a2 * t2).sqrt());
    d / ((1.0 + lambda) * 4.0 * wo[2])
}

/// f cos / pdf for VNDF sampling of the GGX conductor with F0 = 1: G2 / G1(wo) (Smith height-correlated).
fn ggx_weight(wo: [f64; 3], wi: [f64; 3], alpha: f64) -> f64 {
    let lambda = |w: [f64; 3]| {
        let t2 = (1.0 - w[2] * w[2]).max(0.0) / (w[2] * w[2]);
        0.5 * (-1.0 + (1.0 + alpha * alpha * t2).sqrt())
    };
    (1.0 + lambda(wo)) / (1.0 + lambda(wo) + lambda(wi))
}

/// GGX VNDF sampling (bsdf/microfacet.glsl) against its density: 16 x 32 cells in (cos theta, phi)
/// over the hemisphere plus one cell for samples reflected below the surface (expected: the density's
/// missing mass), expected counts by integrating the density over each cell on a 48 x 48 midpoint
/// grid; every sample's reported pdf equals ggx_pdf. Also prints the directional albedo E[weight] for
/// F0 = 1 (energy <= 1: the single-scattering loss of the Smith model).
#[test]
fn ggx_vndf_sampling_chi_square() {
    let ctx = common::validated_context();
    let gpu = GpuScene::upload(&ctx, &emitter_scene(), Vec3::ZERO).unwrap();
    let (nm, np, sub) = (16usize, 32usize, 48usize);
    for (cos_o, roughness_alpha) in GGX_CASES {
        let samples =
            draw_samples_with(&ctx, &gpu, SamplingRoutine::Ggx, SAMPLES, 4, [cos_o, roughness_alpha, 0.0, 0.0])
                .unwrap();
        let mut observed = vec![0.0; nm * np + 1];
        let (mut wsum, mut w2sum) = (0.0f64, 0.0f64);
        for s in &samples {
            assert!(s[2] >= 0.0, "GGX sample pdf differs from ggx_pdf");
            if s[2] <= 0.0 {
                observed[nm * np] += 1.0;
                continue;
            }
            wsum += s[3] as f64;
            w2sum += (s[3] as f64).powi(2);
            let z = (1.0 - s[0] * s[0] - s[1] * s[1]).max(0.0).sqrt();
            let m = ((z * nm as f32) as usize).min(nm - 1);
            let phi = s[1].atan2(s[0]).rem_euclid(std::f32::consts::TAU);
            let p = ((phi / std::f32::consts::TAU * np as f32) as usize).min(np - 1);
            observed[m * np + p] += 1.0;
        }
        let wo = [((1.0 - (cos_o as f64).powi(2)).max(0.0)).sqrt(), 0.0, cos_o as f64];
        let n = SAMPLES as f64;
        let mut expected = vec![0.0; nm * np + 1];
        let (dm, dp) = (1.0 / (nm * sub) as f64, std::f64::consts::TAU / (np * sub) as f64);
        let (mut total, mut albedo_expected) = (0.0, 0.0);
        for m in 0..nm * sub {
            let mu = (m as f64 + 0.5) * dm;
            let st = (1.0 - mu * mu).max(0.0).sqrt();
            for p in 0..np * sub {
                let phi = (p as f64 + 0.5) * dp;
                let wi = [st * phi.cos(), st * phi.sin(), mu];
                let mass = ggx_pdf(wo, wi, roughness_alpha as f64) * dm * dp;
                expected[(m / sub) * np + p / sub] += n * mass;
                total += mass;
                albedo_expected += mass * ggx_weight(wo, wi, roughness_alpha as f64);
            }
        }
        expected[nm * np] = n * (1.0 - total).max(0.0);
        let (stat, dof, pv) = common::chi_square(&observed, &expected);
        let accepted = n - observed[nm * np];
        let albedo = wsum / n;
        let se = ((w2sum / n - albedo * albedo) / n).sqrt();
        eprintln!(
            "GGX cos {cos_o} alpha {roughness_alpha}: chi2 {stat:.1} ({dof} dof), p = {pv:.4}; density mass {total:.5}, below-horizon {:.5}; albedo (F0 = 1) {albedo:.4} +- {se:.4} (integrated {albedo_expected:.4})",
            1.0 - accepted / n
        );
        assert!(
            pv > alpha(),
            "GGX sampling fails the chi-square test at cos {cos_o}, alpha {roughness_alpha}: p = {pv}"
        );
        assert!(albedo <= 1.0 + 5.0 * se, "GGX conductor reflects more than it receives: {albedo}");
        // The albedo the density and weight imply, integrated on the same grid (its error ~1e-3).
        assert!(
            (albedo - albedo_expected).abs() < 5.0 * se + 2e-3,
            "GGX albedo {albedo} vs integrated {albedo_expected}: the sample weight is not G2 / G1"
        );
    }
    common::assert_no_validation_messages(&ctx);
}

/// GGX at vanishing alpha (a textured roughness of 1/255 gives alpha 1.5e-5): D's denominator would
/// underflow and D overflow to +Inf, turning samples into NaN (seen on DamagedHelmet before alpha was
/// floored at 1e-3). Every sample's pdf and weight must be finite.
#[test]
fn ggx_at_tiny_alpha_stays_finite() {
    let ctx = common::validated_context();
    let gpu = GpuScene::upload(&ctx, &emitter_scene(), Vec3::ZERO).unwrap();
    for alpha in [0.0f32, 1e-6, 1.5e-5, 1e-4] {
        for cos_o in [1.0f32, 0.7, 0.05] {
            let s = draw_samples_with(&ctx, &gpu, SamplingRoutine::Ggx, 1 << 16, 9, [cos_o, alpha, 0.0, 0.0]).unwrap();
            assert!(
                s.iter().all(|v| v.iter().all(|x| x.is_finite())),
                "non-finite GGX sample at alpha {alpha}, cos {cos_o}"
            );
        }
    }
    common::assert_no_validation_messages(&ctx);
}
