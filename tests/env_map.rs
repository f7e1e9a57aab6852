//! Environment maps (`--env`): the GLSL sampling routine and lookup against the host's distribution,
//! analytic scenes under map files, and bad input.
//!
//! - Chi-square of env_sample from the GLSL (shaders/tests/env_sampling.comp includes the megakernel's
//!   lights/environment.glsl) on a generated smooth map, a map with one bright texel on black, and the
//!   shared studio HDR when ASHLIGHT_SCENES is set. The samples' directions are mapped back to (u, v)
//!   by the host's twin of the orientation convention and binned on a grid that does not align with
//!   the texels; the expected count of a bin is the exact integral of the piecewise-constant density
//!   pmf(cell) W H over it (the pmf the host built and uploaded). Cells expecting < 5 are pooled;
//!   alpha = 0.01 with a Sidak correction over the three maps. Per sample, the pdf it reports must
//!   equal env_pdf at its direction and the host's pmf W H / (2 pi^2 sin theta) (relative 1e-3),
//!   except within 1e-3 cell widths of a cell edge, where float rounding of the direction (and of the
//!   rotation) may move it into the neighbour cell (measured: up to 0.04 % of the samples, all of
//!   them there); and its radiance the host's bilinear lookup (1e-3 relative + 1e-6 of the brightest
//!   texel; at most 1e-4 of the samples may differ, rounding again).
//! - A white furnace under a constant map file, a diffuse plane under one hot texel (analytic
//!   irradiance), and the three strategies agreeing on it.

mod common;

use std::path::Path;
use std::sync::Arc;

use ashlight::env_map::{direction_to_uv, EnvLight, EnvMap};
use ashlight::gpu_scene::{GpuScene, Lighting};
use ashlight::integrator::{render_scene, RenderSettings, Sampler, Strategy};
use ashlight::scene::{Material, PerspectiveCamera, Scene, Triangle};
use ashlight::test_kernels::env_probe;
use glam::Vec3;

const CHI2_TESTS: i32 = 3;

fn alpha() -> f64 {
    1.0 - (1.0 - 0.01f64).powf(1.0 / CHI2_TESTS as f64)
}

fn generated_map(w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 3]) -> EnvMap {
    let texels = (0..h).flat_map(|r| (0..w).map(move |i| (i, r))).map(|(i, r)| f(i, r)).collect();
    EnvMap { path: "generated".into(), width: w, height: h, texels }
}

fn scene_with(triangles: Vec<Triangle>, materials: Vec<Material>, camera: PerspectiveCamera) -> Scene {
    Scene::from_triangles("env test", triangles, materials, Some(camera))
}

/// A tiny scene for the sampling kernel (it reads only the environment).
fn dummy_scene() -> Scene {
    scene_with(
        vec![Triangle { p: [Vec3::ZERO, Vec3::X, Vec3::Y], n: None, material: 0 }],
        vec![Material::lambertian("grey", Vec3::splat(0.5))],
        PerspectiveCamera::look_at(Vec3::Z * 3.0, Vec3::ZERO, Vec3::Y, 0.8, "test".into()),
    )
}

fn env_light(map: EnvMap, scale: f32, rotate_deg: f32) -> EnvLight {
    EnvLight { map: Arc::new(map), scale, rotate_deg }
}

/// Exact mass of the piecewise-constant (u, v) density over the bin [u0, u1) x [v0, v1).
fn bin_mass(pmf: &[f64], w: usize, h: usize, u: (f64, f64), v: (f64, f64)) -> f64 {
    let (i0, i1) = ((u.0 * w as f64).floor() as usize, ((u.1 * w as f64).ceil() as usize).min(w));
    let (r0, r1) = ((v.0 * h as f64).floor() as usize, ((v.1 * h as f64).ceil() as usize).min(h));
    let mut m = 0.0;
    for r in r0..r1 {
        let ov = (v.1.min((r + 1) as f64 / h as f64) - v.0.max(r as f64 / h as f64)).max(0.0) * h as f64;
        for i in i0..i1 {
            let ou = (u.1.min((i + 1) as f64 / w as f64) - u.0.max(i as f64 / w as f64)).max(0.0) * w as f64;
            m += pmf[r * w + i] * ou * ov;
        }
    }
    m
}

/// Draw samples from the GLSL and run every check of the module comment on them.
fn check_sampling(ctx: &Arc<ashlight::vk::Context>, what: &str, light: EnvLight, bins: (usize, usize)) {
    let scene = dummy_scene();
    let map = light.map.clone();
    let rotate = light.rotate_deg;
    let scale = light.scale;
    let gpu = GpuScene::upload(ctx, &scene, Lighting { background: Vec3::ZERO, env: Some(light) }).unwrap();
    let tables = map.tables();
    let pmf: Vec<f64> = tables.texels.iter().map(|t| t[3] as f64).collect();
    let (w, h) = (map.width as usize, map.height as usize);
    let n: u32 = 1 << 20;
    let brightest = map.texels.iter().map(|t| t[0].max(t[1]).max(t[2])).fold(0.0, f32::max) * scale;
    let samples = env_probe(ctx, &gpu, n, 7, None).unwrap();
    let (bu, bv) = bins;
    let mut observed = vec![0f64; bu * bv];
    let (mut pdf_mismatch, mut pdf_off_edge, mut le_mismatch) = (0usize, 0usize, 0usize);
    for s in &samples {
        assert!(s.pdf > 0.0 && s.pdf.is_finite(), "{what}: sample pdf {}", s.pdf);
        assert!((s.wi.length() - 1.0).abs() < 1e-4, "{what}: direction {:?} not unit", s.wi);
        let (u, v) = direction_to_uv(s.wi, rotate);
        let (i, r) = (((u * w as f64) as usize).min(w - 1), ((v * h as f64) as usize).min(h - 1));
        let sin_t = ((s.wi.x as f64).powi(2) + (s.wi.z as f64).powi(2)).sqrt() / s.wi.as_dvec3().length();
        let host_pdf = pmf[r * w + i] * (w * h) as f64 / (2.0 * std::f64::consts::PI.powi(2) * sin_t);
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-12);
        if rel(s.pdf as f64, host_pdf) > 1e-3 || rel(s.pdf_eval as f64, s.pdf as f64) > 1e-3 {
            // Within float rounding of a cell edge the direction may read the neighbour cell's pmf.
            let edge = |x: f64, n: usize| ((x * n as f64) - (x * n as f64).round()).abs();
            let near_edge = edge(u, w) < 1e-3 || edge(v, h) < 1e-3;
            if !near_edge {
                eprintln!("{what}: pdf {} eval {} host {host_pdf} at {:?} (u {u}, v {v})", s.pdf, s.pdf_eval, s.wi);
            }
            pdf_mismatch += 1;
            pdf_off_edge += !near_edge as usize;
        }
        let le = map.lookup_uv(u, v) * scale;
        if (s.le - le).abs().max_element() > 1e-3 * le.max_element() + 1e-6 * brightest {
            le_mismatch += 1;
        }
        let (bi, br) = (((u * bu as f64) as usize).min(bu - 1), ((v * bv as f64) as usize).min(bv - 1));
        observed[br * bu + bi] += 1.0;
    }
    let limit = (n as usize).div_ceil(10_000);
    assert_eq!(pdf_off_edge, 0, "{what}: samples away from cell edges whose pdf differs from env_pdf / the host's");
    assert!(le_mismatch <= limit, "{what}: {le_mismatch} samples whose radiance differs from the host's lookup");
    let mut expected = Vec::with_capacity(bu * bv);
    for br in 0..bv {
        for bi in 0..bu {
            let uu = (bi as f64 / bu as f64, (bi + 1) as f64 / bu as f64);
            let vv = (br as f64 / bv as f64, (br + 1) as f64 / bv as f64);
            expected.push(n as f64 * bin_mass(&pmf, w, h, uu, vv));
        }
    }
    let (stat, dof, p) = common::chi_square(&observed, &expected);
    eprintln!(
        "{what}: {w}x{h} map, {bu}x{bv} bins: chi2 {stat:.1} dof {dof} p {p:.3} (alpha {:.4}); pdf mismatches {pdf_mismatch}, radiance mismatches {le_mismatch}",
        alpha()
    );
    assert!(p > alpha(), "{what}: chi-square rejects env sampling: stat {stat:.1}, dof {dof}, p {p:.2e}");
}

#[test]
fn env_sampling_chi2() {
    let ctx = common::validated_context();
    // A smooth asymmetric map with a brighter lobe and a coloured gradient, rotated (the rotation is in
    // the sampled directions, undone by the host's twin).
    let smooth = generated_map(24, 12, |i, r| {
        let u = (i as f32 + 0.5) / 24.0;
        let v = (r as f32 + 0.5) / 12.0;
        let lobe = 8.0 * (-((u - 0.3).powi(2) + (v - 0.35).powi(2)) / 0.01).exp();
        [0.2 + lobe + u, 0.1 + lobe, 0.3 + v]
    });
    // Bins of 37 x 17 cut across the 24 x 12 texel cells.
    check_sampling(&ctx, "generated smooth map, rotated 30 degrees", env_light(smooth, 1.5, 30.0), (37, 17));
    // One bright texel on black: all mass within its bilinear footprint (3 x 3 cells), none elsewhere
    // (a sample in a bin expecting nothing fails the test).
    let hot = generated_map(32, 16, |i, r| if (i, r) == (9, 4) { [100.0, 50.0, 10.0] } else { [0.0; 3] });
    check_sampling(&ctx, "single bright texel", env_light(hot, 1.0, 0.0), (96, 48));
    match common::scene_corpus("the studio HDR chi-square") {
        Some(dir) => {
            let map = EnvMap::load(&dir.join("EnvironmentMaps/studio_small_05_1k.hdr")).unwrap();
            check_sampling(&ctx, "studio_small_05_1k.hdr", env_light(map, 1.0, 0.0), (150, 75));
        }
        None => eprintln!("the studio HDR chi-square is skipped (ASHLIGHT_SCENES unset)"),
    }
    common::assert_no_validation_messages(&ctx);
}

/// The GLSL lookup (env_radiance, env_pdf) at random directions against the host twin (the
/// orientation convention and bilinear filter of src/env_map.rs), with a rotation.
#[test]
fn env_lookup_matches_the_host_twin() {
    use rand::{Rng, SeedableRng};
    let ctx = common::validated_context();
    let map = generated_map(13, 7, |i, r| [i as f32 + 0.25 * r as f32, (i * r % 5) as f32, 1.0 + r as f32]);
    let rotate = -47.0;
    let light = env_light(map.clone(), 2.0, rotate);
    let gpu = GpuScene::upload(&ctx, &dummy_scene(), Lighting { background: Vec3::ZERO, env: Some(light) }).unwrap();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    let dirs: Vec<Vec3> = (0..4096)
        .map(|_| {
            let z: f32 = rng.random_range(-1.0..1.0);
            let phi: f32 = rng.random_range(0.0..std::f32::consts::TAU);
            let s = (1.0 - z * z).sqrt();
            Vec3::new(s * phi.cos(), z, s * phi.sin())
        })
        .collect();
    let probes = env_probe(&ctx, &gpu, 0, 0, Some(&dirs)).unwrap();
    let pmf: Vec<f64> = map.tables().texels.iter().map(|t| t[3] as f64).collect();
    let (mut du_max, mut dv_max) = (0f64, 0f64);
    for p in &probes {
        let (u, v) = direction_to_uv(p.wi, rotate);
        let du = (p.uv[0] as f64 - u).abs();
        du_max = du_max.max(du.min(1.0 - du));
        dv_max = dv_max.max((p.uv[1] as f64 - v).abs());
        let le = map.lookup_uv(u, v) * 2.0;
        assert!(
            (p.le - le).abs().max_element() <= 1e-3 * le.max_element() + 1e-5,
            "at {:?}: {:?} vs {le:?}",
            p.wi,
            p.le
        );
        let (i, r) = (((u * 13.0) as usize).min(12), ((v * 7.0) as usize).min(6));
        let sin_t = (1.0 - (p.wi.y as f64).powi(2)).sqrt();
        let host = pmf[r * 13 + i] * 91.0 / (2.0 * std::f64::consts::PI.powi(2) * sin_t);
        assert!(((p.pdf as f64) - host).abs() <= 1e-3 * host, "pdf at {:?}: {} vs {host}", p.wi, p.pdf);
    }
    eprintln!("GLSL (u, v) against the host's f64: largest differences {du_max:.2e}, {dv_max:.2e}");
    // Float rounding of the rotation and of atan: a few ulps of 1 (acos was 5e-5 off on llvmpipe).
    assert!(du_max < 4e-6 && dv_max < 4e-6, "the GLSL reads the map at other (u, v) than the convention");
    common::assert_no_validation_messages(&ctx);
}

/// Write a W x H Radiance HDR of one colour per texel.
fn write_hdr(path: &Path, w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 3]) {
    use image::ImageEncoder;
    let mut data = Vec::with_capacity((w * h * 3) as usize);
    for r in 0..h {
        for i in 0..w {
            data.extend(f(i, r));
        }
    }
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    image::codecs::hdr::HdrEncoder::new(file)
        .write_image(bytemuck::cast_slice(&data), w, h, image::ExtendedColorType::Rgb32F)
        .unwrap();
}

/// Write a W x H float EXR of one colour per texel.
fn write_exr(path: &Path, w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 3] + Sync) {
    exr::prelude::write_rgb_file(path, w as usize, h as usize, |x, y| {
        let c = f(x as u32, y as u32);
        (c[0], c[1], c[2])
    })
    .unwrap();
}

fn outward_icosphere() -> Vec<Triangle> {
    common::inward_icosphere(2).into_iter().map(|[a, b, c]| Triangle { p: [a, c, b], n: None, material: 0 }).collect()
}

/// Mean over a block of pixels and its standard error (from the spread of the pixel estimates).
fn block_stats(img: &ashlight::output::Image, x0: u32, y0: u32, size: u32, c: usize) -> (f64, f64) {
    let v: Vec<f64> = (y0..y0 + size)
        .flat_map(|y| (x0..x0 + size).map(move |x| (x, y)))
        .map(|(x, y)| img.pixels[(y * img.width + x) as usize][c] as f64)
        .collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// White furnace under a map FILE of constant radiance 1 (.hdr, written here; RGBE stores 1.0 exactly):
/// a convex, white (albedo 1) Lambertian polyhedron reflects exactly the radiance it receives, so every
/// pixel (the object and the map behind it) is 1 at any path length >= 2 under every strategy. With
/// BSDF sampling alone every path escapes with weight 1: exactly 1 (float rounding, 1e-5). With light
/// sampling, each 8 x 8 block of pixels and the image mean must lie within 5 standard errors (from the
/// pixel spread) + 1e-4 of 1: a 5-sigma excursion has probability ~6e-7 per check under a correct
/// estimator.
#[test]
fn white_furnace_under_a_constant_map_file() {
    let ctx = common::validated_context();
    let dir = common::temp_dir("env-furnace");
    let path = dir.join("constant.hdr");
    write_hdr(&path, 16, 8, |_, _| [1.0; 3]);
    let map = EnvMap::load(&path).unwrap();
    assert!(map.texels.iter().all(|t| *t == [1.0; 3]), "RGBE must store 1.0 exactly");
    let scene = scene_with(
        outward_icosphere(),
        vec![Material::lambertian("white", Vec3::ONE)],
        PerspectiveCamera::look_at(Vec3::new(0.0, 0.5, 3.0), Vec3::ZERO, Vec3::Y, 0.8, "test".into()),
    );
    for (strategy, max_depth, spp) in [
        (Strategy::Bsdf, 2, 4),
        (Strategy::Bsdf, 8, 4),
        (Strategy::Light, 2, 32),
        (Strategy::Mis, 2, 32),
        (Strategy::Mis, 8, 32),
        (Strategy::Light, 5, 32),
    ] {
        let settings = RenderSettings {
            width: 32,
            height: 32,
            spp,
            max_depth,
            strategy,
            rr: ashlight::integrator::RussianRoulette::Off,
            env: Some(env_light(map.clone(), 1.0, 0.0)),
            ..Default::default()
        };
        let r = render_scene(&ctx, &scene, &settings).unwrap();
        assert_eq!(r.counters.nonfinite_samples, 0);
        let hits = r.image.pixels.iter().filter(|p| p[0] != 1.0).count();
        eprintln!("{strategy:?} max_depth {max_depth}: {hits} pixels differ from 1 exactly");
        if strategy == Strategy::Bsdf {
            for p in &r.image.pixels {
                assert!(p.iter().all(|&x| (x - 1.0).abs() < 1e-5), "BSDF-only furnace pixel {p:?}");
            }
            continue;
        }
        let (mean, se) = common::mean_and_standard_error(&r.image);
        for c in 0..3 {
            assert!(
                (mean[c] - 1.0).abs() <= 5.0 * se[c] + 1e-4,
                "{strategy:?} depth {max_depth}: image mean {} (se {:.2e})",
                mean[c],
                se[c]
            );
            for by in 0..4 {
                for bx in 0..4 {
                    let (m, s) = block_stats(&r.image, bx * 8, by * 8, 8, c);
                    assert!(
                        (m - 1.0).abs() <= 5.0 * s + 1e-4,
                        "{strategy:?} depth {max_depth} block ({bx}, {by}): {m} (se {s:.2e})"
                    );
                }
            }
        }
    }
    common::assert_no_validation_messages(&ctx);
}

/// A Lambertian plane (albedo 0.5, normal +Y, filling the film) under a map (EXR, written here) that is
/// black but for one hot texel. Its irradiance is E = integral of L(w) cos(theta) dw over the hot
/// texel's bilinear footprint (3 x 3 cells), computed here by a 600 x 600 midpoint rule in (u, v) with
/// dw = 2 pi^2 sin(theta) du dv (converged to < 1e-5 relative), and every pixel is 0.5 / pi x E.
/// Light, BSDF and MIS sampling must each give it within 5 standard errors (pixel spread) + 1e-5
/// relative (float rounding), and MIS's variance may not exceed 1.5 x the better strategy's (the bound
/// of tests/strategies.rs; measured ratios are printed).
#[test]
fn plane_under_one_hot_texel_matches_its_irradiance() {
    let ctx = common::validated_context();
    let dir = common::temp_dir("env-hot-texel");
    let path = dir.join("hot.exr");
    let (w, h, hot_i, hot_r) = (32u32, 16u32, 20u32, 5u32);
    write_exr(&path, w, h, |i, r| if (i, r) == (hot_i, hot_r) { [40.0, 20.0, 10.0] } else { [0.0; 3] });
    let map = EnvMap::load(&path).unwrap();
    let (u0, u1) = ((hot_i as f64 - 0.5) / w as f64, (hot_i as f64 + 1.5) / w as f64);
    let (v0, v1) = ((hot_r as f64 - 0.5) / h as f64, (hot_r as f64 + 1.5) / h as f64);
    let k = 600;
    let mut e = [0f64; 3];
    for a in 0..k {
        for b in 0..k {
            let u = u0 + (u1 - u0) * (a as f64 + 0.5) / k as f64;
            let v = v0 + (v1 - v0) * (b as f64 + 0.5) / k as f64;
            let theta = std::f64::consts::PI * v;
            let l = map.lookup_uv(u, v);
            let dw = 2.0 * std::f64::consts::PI.powi(2) * theta.sin() * (u1 - u0) * (v1 - v0) / (k * k) as f64;
            for c in 0..3 {
                e[c] += l[c] as f64 * theta.cos().max(0.0) * dw;
            }
        }
    }
    let expected = e.map(|x| 0.5 / std::f64::consts::PI * x);
    let s = 50.0;
    let scene = scene_with(
        vec![
            Triangle { p: [Vec3::new(-s, 0.0, -s), Vec3::new(-s, 0.0, s), Vec3::new(s, 0.0, s)], n: None, material: 0 },
            Triangle { p: [Vec3::new(-s, 0.0, -s), Vec3::new(s, 0.0, s), Vec3::new(s, 0.0, -s)], n: None, material: 0 },
        ],
        vec![Material::lambertian("plane", Vec3::splat(0.5))],
        PerspectiveCamera::look_at(Vec3::new(0.0, 1.0, 0.0), Vec3::ZERO, Vec3::Z, 0.6, "test".into()),
    );
    let mut variances = Vec::new();
    for (strategy, spp) in [(Strategy::Light, 64), (Strategy::Bsdf, 256), (Strategy::Mis, 64)] {
        let settings = RenderSettings {
            width: 32,
            height: 32,
            spp,
            max_depth: 4,
            strategy,
            env: Some(env_light(map.clone(), 1.0, 0.0)),
            ..Default::default()
        };
        let r = render_scene(&ctx, &scene, &settings).unwrap();
        let (mean, se) = common::mean_and_standard_error(&r.image);
        eprintln!("{strategy:?}: mean {mean:?} se {se:?} expected {expected:?}");
        for c in 0..3 {
            let tol = 5.0 * se[c] + 1e-5 * expected[c];
            assert!(
                (mean[c] - expected[c]).abs() <= tol,
                "{strategy:?} channel {c}: {} vs {} (tol {tol:.2e})",
                mean[c],
                expected[c]
            );
        }
        // Per-sample variance (se^2 x pixels x spp), green channel.
        variances.push(se[1].powi(2) * 1024.0 * spp as f64);
    }
    let best = variances[0].min(variances[1]);
    eprintln!(
        "per-sample variance light {:.3e} bsdf {:.3e} mis {:.3e}: mis / best {:.3}",
        variances[0],
        variances[1],
        variances[2],
        variances[2] / best
    );
    assert!(
        variances[2] <= 1.5 * best,
        "MIS variance {:.3e} above 1.5 x the better strategy's {best:.3e}",
        variances[2]
    );
    common::assert_no_validation_messages(&ctx);
}

/// `--hide-env`: camera rays that escape see black, the lighting stays (the image of the lit object is
/// the same sample for sample: the random streams do not depend on it).
#[test]
fn hide_env_blacks_out_the_background_only() {
    let ctx = common::validated_context();
    let map = generated_map(16, 8, |i, r| [1.0 + i as f32 * 0.1, 0.5 + r as f32 * 0.2, 0.7]);
    let scene = scene_with(
        outward_icosphere(),
        vec![Material::lambertian("grey", Vec3::splat(0.6))],
        PerspectiveCamera::look_at(Vec3::new(0.0, 0.0, 3.5), Vec3::ZERO, Vec3::Y, 0.8, "test".into()),
    );
    let base =
        RenderSettings { width: 24, height: 24, spp: 4, env: Some(env_light(map, 1.0, 0.0)), ..Default::default() };
    let shown = render_scene(&ctx, &scene, &base).unwrap();
    let hidden = render_scene(&ctx, &scene, &RenderSettings { hide_env: true, ..base.clone() }).unwrap();
    let depth_probe = RenderSettings { aov: true, ..base };
    let aov = render_scene(&ctx, &scene, &depth_probe).unwrap().aov.unwrap();
    let (mut bg, mut obj, mut same) = (0, 0, 0usize);
    for (k, (a, b)) in shown.image.pixels.iter().zip(&hidden.image.pixels).enumerate() {
        if aov.depth[k] == 0.0 {
            bg += 1;
            assert_eq!(*b, [0.0; 3], "pixel {k}: the hidden environment is visible");
            assert!(a.iter().all(|&x| x > 0.0), "pixel {k}: the shown environment is black");
        } else {
            obj += 1;
            // Silhouette pixels lose their background samples; the others are identical.
            assert!(b.iter().zip(a).all(|(x, y)| x <= y), "pixel {k}: hidden {b:?} above shown {a:?}");
            same += (a == b) as usize;
        }
    }
    assert!(bg > 50 && obj > 50, "{bg} background and {obj} object pixels");
    assert!(same as f64 >= 0.8 * obj as f64, "only {same} of {obj} object pixels unchanged by --hide-env");
    common::assert_no_validation_messages(&ctx);
}

/// Missing, corrupt, empty and black maps, an unknown extension, and contradictory options: a clear
/// error naming the file or the option, a non-zero exit, no panic.
#[test]
fn bad_environment_maps_are_refused_with_a_clear_error() {
    let dir = common::temp_dir("env-bad");
    let out = dir.join("out.exr");
    let out = out.to_str().unwrap();
    let corrupt = dir.join("corrupt.hdr");
    std::fs::write(&corrupt, b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 4 +X 4\n\x02\x02").unwrap();
    let not_hdr = dir.join("garbage.hdr");
    std::fs::write(&not_hdr, b"this is not an image").unwrap();
    let corrupt_exr = dir.join("corrupt.exr");
    std::fs::write(&corrupt_exr, b"v/1\x01\x02\x00\x00\x00junk").unwrap();
    let empty = dir.join("empty.hdr");
    std::fs::write(&empty, b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 0 +X 0\n").unwrap();
    let black = dir.join("black.hdr");
    write_hdr(&black, 4, 2, |_, _| [0.0; 3]);
    let png = dir.join("map.png");
    std::fs::write(&png, b"\x89PNG").unwrap();
    let missing = dir.join("missing.hdr");
    let good = dir.join("good.hdr");
    write_hdr(&good, 4, 2, |_, _| [1.0; 3]);
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let cases: Vec<(Vec<String>, Vec<String>)> = vec![
        (vec!["--env".into(), s(&missing)], vec![s(&missing)]),
        (vec!["--env".into(), s(&corrupt)], vec![s(&corrupt)]),
        (vec!["--env".into(), s(&not_hdr)], vec![s(&not_hdr)]),
        (vec!["--env".into(), s(&corrupt_exr)], vec![s(&corrupt_exr)]),
        (vec!["--env".into(), s(&empty)], vec![s(&empty)]),
        (vec!["--env".into(), s(&black)], vec![s(&black), "black".into()]),
        (vec!["--env".into(), s(&png)], vec![s(&png), ".hdr".into()]),
        (vec!["--env".into(), s(&dir)], vec![s(&dir)]),
        (vec!["--env".into(), s(&good), "--background".into(), "1".into()], vec!["--background".into()]),
        (vec!["--env".into(), s(&good), "--env-scale".into(), "-1".into()], vec!["--env-scale".into()]),
        (vec!["--env".into(), s(&good), "--env-scale".into(), "nan".into()], vec!["--env-scale".into()]),
        (vec!["--env".into(), s(&good), "--env-rotate".into(), "inf".into()], vec!["--env-rotate".into()]),
        (vec!["--hide-env".into()], vec!["--env".into()]),
    ];
    for (extra, needles) in cases {
        let mut args = vec!["render", "--res", "8x8", "--spp", "1", "-o", out];
        args.extend(extra.iter().map(String::as_str));
        let o = common::run_ashlight(&args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "ashlight {args:?} succeeded:\n{stderr}");
        assert!(stderr.contains("error"), "ashlight {args:?}: no error message:\n{stderr}");
        for n in &needles {
            assert!(stderr.contains(n.as_str()), "ashlight {args:?}: stderr does not name {n:?}:\n{stderr}");
        }
    }
    // The good map renders.
    let o = common::run_ashlight(&["render", "--res", "8x8", "--spp", "1", "-o", out, "--env", &s(&good)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Orientation and lookup against Mitsuba 3: assets/envmap/env_spheres.gltf (a Lambertian and a mirror
/// sphere, the map seen directly around them and in the mirror) lit by the asymmetric
/// assets/envmap/env_asym_64x32.exr, against the peer's 8192-spp reference (assets/envmap/
/// make_reference.sh: the peer's default convention). Per pixel and channel z = (a - r) /
/// sqrt(var_a + var_r + (4.9e-4 r)^2) (the variance layer, the reference's variance of the mean, and
/// the half-float rounding of the stored reference as a bound); at least 98 % of the pixel-channels
/// within |z| <= 3 (the peer's README: Mitsuba against its own reference gives 98.5-99.1 % at 256 spp;
/// measured here 99.5 %), and each channel's image mean within 5 standard errors of the difference
/// (measured -2.2, -0.5, -0.1: the coarse sphere's shading normals, where the two renderers' conventions
/// differ, darken ashlight's spheres by < 0.2 %). The same with `--env-rotate 90` on both sides (the
/// rotation's sign; reference at 2048 spp, ashlight 128 spp). The map turned by 90 degrees against
/// the unturned reference must fail both, so the check sees orientation.
#[test]
fn env_lit_spheres_match_mitsuba() {
    use ashlight::output::Image;
    let ctx = common::validated_context();
    let dir = common::repo_root().join("assets/envmap");
    let refs = |name: &str| {
        let r = Image::read_exr(&dir.join(format!("ref_env_64{name}.exr"))).unwrap();
        let v = Image::read_exr(&dir.join(format!("ref_env_64{name}_var.exr"))).unwrap();
        (r, v)
    };
    let (ref0, var0) = refs("");
    let (ref90, var90) = refs("_rot90");
    let scene = ashlight::scene::load_gltf(&dir.join("env_spheres.gltf"), &Default::default()).unwrap();
    let map = Arc::new(EnvMap::load(&dir.join("env_asym_64x32.exr")).unwrap());
    let judge = |rotate: f32, spp: u32, reference: &Image, ref_var: &Image| -> (f64, [f64; 3]) {
        let settings = RenderSettings {
            width: 64,
            height: 64,
            spp,
            strategy: Strategy::Mis,
            aov: true,
            sampler: Sampler::Independent, // the variance layer assumes independent samples
            env: Some(EnvLight { map: map.clone(), scale: 1.0, rotate_deg: rotate }),
            ..Default::default()
        };
        let r = render_scene(&ctx, &scene, &settings).unwrap();
        let var = r.aov.unwrap().variance;
        let (mut within, mut total) = (0usize, 0usize);
        let (mut sum_a, mut sum_r, mut sum_v) = ([0f64; 3], [0f64; 3], [0f64; 3]);
        for (k, (px, pv)) in r.image.pixels.iter().zip(&var).enumerate() {
            for c in 0..3 {
                let a = px[c] as f64;
                let rf = reference.pixels[k][c] as f64;
                let v = pv[c] as f64 + ref_var.pixels[k][c] as f64;
                let z = (a - rf) / (v + (4.9e-4 * rf).powi(2)).sqrt().max(1e-30);
                within += (z.abs() <= 3.0) as usize;
                total += 1;
                sum_a[c] += a;
                sum_r[c] += rf;
                sum_v[c] += v;
            }
        }
        let mean_z = [0, 1, 2].map(|c| (sum_a[c] - sum_r[c]) / sum_v[c].sqrt());
        (within as f64 / total as f64, mean_z)
    };
    for (rotate, spp, reference, ref_var) in [(0.0, 256, &ref0, &var0), (90.0, 128, &ref90, &var90)] {
        let (fraction, mean_z) = judge(rotate, spp, reference, ref_var);
        eprintln!(
            "ashlight vs Mitsuba, rotated {rotate} degrees: {:.2} % of pixel-channels within |z| <= 3, mean z {mean_z:.2?}",
            100.0 * fraction
        );
        assert!(fraction >= 0.98, "rotated {rotate}: only {:.2} % of pixel-channels agree", 100.0 * fraction);
        assert!(mean_z.iter().all(|z| z.abs() <= 5.0), "rotated {rotate}: image means differ: z {mean_z:?}");
    }
    let (fraction, mean_z) = judge(90.0, 32, &ref0, &var0);
    eprintln!("turned by 90 degrees: {:.2} % within, mean z {mean_z:.1?}", 100.0 * fraction);
    assert!(fraction < 0.9 && mean_z.iter().any(|z| z.abs() > 5.0), "a turned map still passes");
    common::assert_no_validation_messages(&ctx);
}

/// The environment and emissive triangles together: the light-selection probability between them
/// (lights.rs env_selection_probability) and the combined pdf in both MIS weights. The hot-texel plane
/// of the test above, plus an emissive quad above it facing down: light-only, BSDF-only and MIS
/// sampling must agree in mean, pairwise within 5 standard errors of the difference (pixel spread).
#[test]
fn environment_and_emitters_together_agree_across_strategies() {
    let ctx = common::validated_context();
    let map = generated_map(32, 16, |i, r| if (i, r) == (20, 5) { [40.0, 20.0, 10.0] } else { [0.05, 0.05, 0.08] });
    let s = 3.0; // small, so the scene radius (the environment's power estimate) does not starve the lamp
    let (e, y) = (0.4f32, 1.5f32);
    let scene = scene_with(
        vec![
            Triangle { p: [Vec3::new(-s, 0.0, -s), Vec3::new(-s, 0.0, s), Vec3::new(s, 0.0, s)], n: None, material: 0 },
            Triangle { p: [Vec3::new(-s, 0.0, -s), Vec3::new(s, 0.0, s), Vec3::new(s, 0.0, -s)], n: None, material: 0 },
            // Facing down (-Y): counter-clockwise seen from below.
            Triangle { p: [Vec3::new(-e, y, -e), Vec3::new(e, y, e), Vec3::new(-e, y, e)], n: None, material: 1 },
            Triangle { p: [Vec3::new(-e, y, -e), Vec3::new(e, y, -e), Vec3::new(e, y, e)], n: None, material: 1 },
        ],
        vec![
            Material::lambertian("plane", Vec3::splat(0.5)),
            Material { emission: Vec3::new(3.0, 3.0, 2.0), ..Material::lambertian("lamp", Vec3::splat(0.5)) },
        ],
        PerspectiveCamera::look_at(Vec3::new(0.0, 1.0, 2.0), Vec3::new(0.0, 0.0, 0.5), Vec3::Y, 0.6, "test".into()),
    );
    assert!(scene.triangles[2].normal_scaled().y < 0.0, "the lamp must face down");
    let mut results = Vec::new();
    for (strategy, spp) in [(Strategy::Light, 64), (Strategy::Bsdf, 256), (Strategy::Mis, 64)] {
        let settings = RenderSettings {
            width: 32,
            height: 32,
            spp,
            max_depth: 3,
            strategy,
            env: Some(env_light(map.clone(), 1.0, 0.0)),
            ..Default::default()
        };
        let r = render_scene(&ctx, &scene, &settings).unwrap();
        assert_eq!(r.counters.nonfinite_samples, 0);
        let (mean, se) = common::mean_and_standard_error(&r.image);
        eprintln!("{strategy:?}: mean {mean:.5?} se {se:?}");
        results.push((strategy, mean, se));
    }
    for a in 0..3 {
        for b in a + 1..3 {
            for c in 0..3 {
                let (sa, ma, ea) = results[a];
                let (sb, mb, eb) = results[b];
                let tol = 5.0 * (ea[c].powi(2) + eb[c].powi(2)).sqrt();
                assert!(
                    (ma[c] - mb[c]).abs() <= tol,
                    "{sa:?} vs {sb:?} channel {c}: {} vs {} (tol {tol:.2e})",
                    ma[c],
                    mb[c]
                );
            }
        }
    }
    common::assert_no_validation_messages(&ctx);
}
