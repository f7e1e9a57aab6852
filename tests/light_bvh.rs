//! The light BVH (`--light-sampler bvh`): its GLSL selection against the host's pmf, its bit-trail pmf
//! (what MIS uses) against the selection pmf, and renders of the many-light scene
//! (assets/manylights/, 10,000 emitters) with both light samplers.
//!
//! Chi-square practice as tests/sampling_chi2.rs: 2^20 selections per shading point, one histogram
//! cell per emitter, cells expecting fewer than 5 pooled, alpha = 0.01 with a Sidak correction over
//! the shading points of this file.

mod common;

use ashlight::gpu_scene::GpuScene;
use ashlight::integrator::{render_scene, LightSampler, RenderSettings, Sampler, Strategy};
use ashlight::light_bvh::LightBvh;
use ashlight::output::Image;
use ashlight::scene::{load_gltf, LoadOptions, Material, PerspectiveCamera, Scene, Triangle};
use ashlight::test_kernels::{light_bvh_samples, LightBvhRoutine};
use glam::Vec3;

const SAMPLES: u32 = 1 << 20;

/// (point, normal) of the chi-square tests; a zero normal is a point in a medium (no cosine factor).
fn shading_points() -> [(Vec3, Vec3); 4] {
    [
        (Vec3::new(0.0, -1.0, 0.0), Vec3::Y),
        (Vec3::new(4.0, 0.5, -3.0), Vec3::new(0.6, 0.0, 0.8)),
        (Vec3::new(-2.0, 3.0, 1.0), Vec3::ZERO),
        (Vec3::new(20.0, 1.0, 20.0), -Vec3::X),
    ]
}

fn alpha() -> f64 {
    1.0 - (1.0 - 0.01f64).powf(1.0 / shading_points().len() as f64)
}

/// 400 small emissive triangles of 6 radiances and random sizes, positions and orientations, plus one
/// triangle that does not emit.
fn many_emitters() -> Scene {
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    let radiances = [0.5f32, 1.0, 3.0, 10.0, 30.0, 100.0];
    let mut materials: Vec<Material> = radiances
        .iter()
        .enumerate()
        .map(|(i, &r)| Material {
            emission: Vec3::new(r, 0.7 * r, 0.4 * r),
            ..Material::lambertian(&format!("e{i}"), Vec3::splat(0.5))
        })
        .collect();
    materials.push(Material::lambertian("dark", Vec3::splat(0.5)));
    let mut triangles = Vec::new();
    for _ in 0..400 {
        let c = Vec3::new(rnd() * 10.0 - 5.0, rnd() * 6.0 - 3.0, rnd() * 10.0 - 5.0);
        let a = (Vec3::new(rnd(), rnd(), rnd()) - 0.5) * (0.05 + 0.4 * rnd());
        let b = (Vec3::new(rnd(), rnd(), rnd()) - 0.5) * (0.05 + 0.4 * rnd());
        triangles.push(Triangle { p: [c, c + a, c + b], n: None, material: (rnd() * 6.0) as u32 % 6 });
    }
    triangles.push(Triangle { p: [Vec3::ZERO, Vec3::X, Vec3::Z], n: None, material: 6 });
    Scene {
        name: "many emitters".into(),
        triangles,
        materials,
        camera: Some(PerspectiveCamera::look_at(Vec3::new(0.0, 0.0, 20.0), Vec3::ZERO, Vec3::Y, 0.8, "test".into())),
        warnings: vec![],
        uvs: vec![],
        textures: vec![],
        tangents: vec![],
        lights: vec![],
        bounds_min: Vec3::splat(-6.0),
        bounds_max: Vec3::splat(6.0),
        density_grids: vec![],
    }
}

#[test]
fn glsl_selection_matches_host_pmf_and_bit_trails_chi_square() {
    let ctx = common::validated_context();
    let scene = many_emitters();
    let gpu = GpuScene::upload(&ctx, &scene, Vec3::ZERO).unwrap();
    let tree = LightBvh::build_with_infinite(&gpu.light_bounds);
    let bvh_order = ashlight::bvh::SceneBvh::build(&scene.triangles).order;
    let emitters = gpu.light_bounds.len();
    assert_eq!(emitters, 400);
    eprintln!("light BVH: {} nodes, depth {}", tree.nodes.len(), tree.depth);
    for (k, &(p, n)) in shading_points().iter().enumerate() {
        let host: Vec<f64> = (0..emitters as u32).map(|e| tree.pmf(e, p, n) as f64).collect();
        // The descent stops without a light where both children of a node have importance 0 (all
        // their emitters face away from p: pbrt-v4 does the same), so the pmf sums to 1 minus that
        // chance. That is unbiased only if every emitter of pmf 0 cannot light p: p lies behind (or in)
        // the plane of each of them (one-sided emitters).
        for (e, &q) in host.iter().enumerate() {
            let t = &scene.triangles[bvh_order[gpu.emitter_triangles[e] as usize] as usize];
            let behind = (p - t.p[0]).dot(t.normal_scaled()) <= 0.0;
            assert!(q > 0.0 || behind, "point {k}: emitter {e} faces p but has pmf 0");
        }
        let host_sum: f64 = host.iter().sum();
        // Each pmf is a product of <= depth (< 32) rounded ratios: the sum is exact to far below 1e-4.
        assert!(host_sum <= 1.0 + 1e-4, "point {k}: host pmf sums to {host_sum}");

        // The GLSL pmf of each emitter by its bit trail: the host's value up to float rounding (the
        // device's division and square root may differ by a few ulps per operation: 1e-4 relative over
        // <= 32 levels of ~30 operations), and the same sum.
        let by_trail = light_bvh_samples(&ctx, &tree, LightBvhRoutine::PmfOfEmitter, emitters as u32, 0, p, n).unwrap();
        let gpu_sum: f64 = by_trail.iter().map(|s| s[0] as f64).sum();
        assert!((gpu_sum - host_sum).abs() < 1e-4, "point {k}: GLSL bit-trail pmf sums to {gpu_sum}, host {host_sum}");
        for (e, s) in by_trail.iter().enumerate() {
            let d = (s[0] as f64 - host[e]).abs();
            assert!(d <= 1e-4 * host[e] + 1e-12, "point {k} emitter {e}: GLSL pmf {} vs host {}", s[0], host[e]);
        }

        // Histogram of the chosen emitters, each split by the rescaled number into U_BINS cells (that
        // number places the point on the emitter: it must be uniform and independent of the choice),
        // with one more cell for "none chosen".
        const U_BINS: usize = 4;
        let samples = light_bvh_samples(&ctx, &tree, LightBvhRoutine::Select, SAMPLES, 17 + k as u32, p, n).unwrap();
        let mut observed = vec![0.0; emitters * U_BINS + 1];
        for s in &samples {
            let slot = s[0].to_bits();
            if slot == u32::MAX {
                observed[emitters * U_BINS] += 1.0;
                continue;
            }
            assert!((slot as usize) < emitters, "point {k}: slot {slot} out of range");
            // The selection's pmf and the bit trail's come from the same arithmetic: equal to the bit.
            assert_eq!(s[1], s[2], "point {k} emitter {slot}: selection pmf vs bit-trail pmf");
            assert!((s[1] as f64 - host[slot as usize]).abs() <= 1e-4 * host[slot as usize]);
            assert!(host[slot as usize] > 0.0, "point {k}: emitter {slot} chosen where the host pmf is 0");
            let u = s[3];
            assert!((0.0..1.0).contains(&u), "point {k}: rescaled number {u} outside [0, 1)");
            observed[slot as usize * U_BINS + (u * U_BINS as f32) as usize] += 1.0;
        }
        let mut expected: Vec<f64> = host.iter().flat_map(|q| [q * SAMPLES as f64 / U_BINS as f64; U_BINS]).collect();
        expected.push((1.0 - host_sum).max(0.0) * SAMPLES as f64);
        assert_eq!(observed.len(), expected.len());
        let (stat, dof, pv) = common::chi_square(&observed, &expected);
        let zero = host.iter().filter(|&&q| q == 0.0).count();
        eprintln!(
            "point {k}: chi2 {stat:.1} with {dof} dof, p = {pv:.4} (alpha {:.4}); pmf sum {host_sum:.6}, {zero} emitters at pmf 0",
            alpha()
        );
        assert!(pv > alpha(), "point {k}: the GLSL light BVH selection fails the chi-square test: p = {pv}");
    }
    common::assert_no_validation_messages(&ctx);
}

fn manylights() -> Scene {
    let path = common::repo_root().join("assets/manylights/manylights.glb");
    load_gltf(&path, &LoadOptions::default()).unwrap()
}

/// Per channel: image mean and its standard error, sqrt(sum of the per-pixel variance of the mean) /
/// pixels (the variance layer); and the mean over pixels of the green channel's variance of the mean
/// with the standard error of that mean over pixels; the image.
fn stats(r: &ashlight::integrator::RenderResult) -> ([f64; 3], [f64; 3], f64, f64, Image) {
    let aov = r.aov.as_ref().unwrap();
    let n = r.image.pixels.len() as f64;
    let mean = r.image.mean();
    let se = [0, 1, 2].map(|c| aov.variance.iter().map(|p| p[c] as f64).sum::<f64>().sqrt() / n);
    let v: Vec<f64> = aov.variance.iter().map(|p| p[1] as f64).collect();
    let vm = v.iter().sum::<f64>() / n;
    let vse = (v.iter().map(|x| (x - vm).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
    (mean, se, vm, vse, r.image.clone())
}

/// Per pixel, relMSE's term averaged over the channels.
fn rel_sq_terms(img: &Image, reference: &Image) -> Vec<f64> {
    img.pixels
        .iter()
        .zip(&reference.pixels)
        .map(|(a, r)| {
            (0..3).map(|c| ((a[c] - r[c]) as f64).powi(2) / ((r[c] as f64).powi(2) + 0.01)).sum::<f64>() / 3.0
        })
        .collect()
}

/// Mean and its standard error (spread / sqrt(n)).
fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    (m, (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt())
}

/// Both light samplers (and the light BVH with MIS, whose BSDF-hit weights use the bit-trail pmf) are
/// unbiased estimators of one image: their means agree within 5 standard errors of the difference
/// (the `compare` criterion; the README notes NEE's heavy tails widen the means' z by ~1.7x, which 5
/// sigma absorbs). At equal samples the light BVH's per-pixel variance is lower than the power
/// sampler's: against a reference, its error is the lower one in more pixels than chance allows.
#[test]
fn many_light_scene_power_and_bvh_agree_and_bvh_has_lower_error() {
    let ctx = common::validated_context();
    let scene = manylights();
    let reference = Image::read_exr(&common::repo_root().join("assets/manylights/ref_manylights_64.exr")).unwrap();
    assert!(scene.emissive_triangle_count() >= 10_000);
    let base = RenderSettings {
        width: 64,
        height: 64,
        spp: 64,
        aov: true,
        seed: 3,
        sampler: Sampler::Independent,
        ..Default::default()
    };
    let render = |ls: LightSampler, strategy: Strategy, seed: u32| {
        let s = RenderSettings { light_sampler: ls, strategy, seed, ..base.clone() };
        let r = render_scene(&ctx, &scene, &s).unwrap();
        assert_eq!(r.counters.nonfinite_samples, 0);
        stats(&r)
    };
    let power = render(LightSampler::Power, Strategy::Light, 3);
    let bvh = render(LightSampler::Bvh, Strategy::Light, 4);
    let bvh_mis = render(LightSampler::Bvh, Strategy::Mis, 5);
    for (name, other) in [("bvh", &bvh), ("bvh+mis", &bvh_mis)] {
        for c in 0..3 {
            let z = (other.0[c] - power.0[c]) / (other.1[c].powi(2) + power.1[c].powi(2)).sqrt();
            eprintln!(
                "{name:<8} channel {c}: mean {:.5} (se {:.1e}) vs power {:.5} (se {:.1e}): z {z:+.2}",
                other.0[c], other.1[c], power.0[c], power.1[c]
            );
            assert!(z.abs() < 5.0, "{name}: channel {c} mean is {z:.2} standard errors from the power sampler's");
        }
    }
    // Error at equal samples against the committed 4096-spp reference (rendered by
    // assets/manylights/make_reference.sh with another seed). Per pixel, the relative squared error
    // (x - r)^2 / (r^2 + 0.01) averaged over the channels (relMSE's terms). The test: in how many
    // pixels is the BVH's error the smaller? Were the two samplers equally good, each pixel would go
    // either way with probability 1/2 (independent seeds), so the fraction would be 1/2 +- 0.5 /
    // sqrt(pixels); require 5 of those standard errors above 1/2. (A z-test on the two relMSEs is
    // printed but not asserted: the power sampler's terms are heavy-tailed, a few pixels near bright
    // emitters dominate its mean and its standard error. The variance layer alone does not serve
    // either: at 64 spp the power sampler rarely draws the few nearby emitters that light a pixel, so
    // its per-pixel sample variance mostly underestimates its true variance.) The reference's own
    // noise adds the same expected amount to both.
    let p_terms = rel_sq_terms(&power.4, &reference);
    let b_terms = rel_sq_terms(&bvh.4, &reference);
    let (p_err, p_se) = mean_se(&p_terms);
    let (b_err, b_se) = mean_se(&b_terms);
    let z = (p_err - b_err) / (p_se.powi(2) + b_se.powi(2)).sqrt();
    let m = p_terms.len() as f64;
    let better = p_terms.iter().zip(&b_terms).filter(|(p, b)| b < p).count() as f64 / m;
    let bound = 0.5 + 5.0 * 0.5 / m.sqrt();
    eprintln!(
        "relMSE at {} spp: power {p_err:.4} +- {p_se:.4}, bvh {b_err:.4} +- {b_se:.4}: ratio {:.3}, z {z:.2}; \
         bvh's error lower in {:.1}% of the pixels (bound {:.1}%); mean variance layer (green): power {:.3e}, bvh {:.3e}",
        base.spp,
        b_err / p_err,
        100.0 * better,
        100.0 * bound,
        power.2,
        bvh.2
    );
    assert!(better > bound, "the light BVH's error is not lower than the power sampler's at equal samples");
    common::assert_no_validation_messages(&ctx);
}

/// The light BVH in a participating medium: the many-light scene inside an index-matched box of
/// scattering fog (HG 0.3, optical depth about 0.5 across the scene; the camera is inside it). A
/// medium vertex selects with a zero normal (no receiver cosine) and MIS at the next surface re-walks
/// the bit trail with the same zero. Power sampling, the BVH and the BVH with MIS are unbiased
/// estimators of one image: per channel, the mean of the per-pixel differences between two of them
/// within 5 standard errors of that mean (from the differences' spread: pixels are independent, each
/// difference has expectation 0; valid for the Sobol' sampler too).
#[test]
fn light_bvh_in_a_medium_agrees_with_power_sampling() {
    use ashlight::scene::{Medium, Phase};
    let ctx = common::validated_context();
    let mut scene = manylights();
    let size = (scene.bounds_max - scene.bounds_min).max_element();
    let (lo, hi) = (scene.bounds_min - 0.05 * size, scene.bounds_max + 0.05 * size);
    let fog = Medium {
        sigma_a: Vec3::splat(0.1 / size),
        sigma_s: Vec3::new(0.5, 0.4, 0.3) / size,
        emission: Vec3::ZERO,
        phase: Phase::HenyeyGreenstein(0.3),
    };
    scene.materials.push(common::media::null_boundary("fog", fog));
    let m = scene.materials.len() as u32 - 1;
    scene.triangles.extend(common::media::boxed(lo, hi, m));
    (scene.bounds_min, scene.bounds_max) = (lo, hi);
    let base = RenderSettings { width: 48, height: 48, seed: 3, ..Default::default() };
    let render = |ls: LightSampler, strategy: Strategy, seed: u32, spp: u32| {
        let s = RenderSettings { light_sampler: ls, strategy, seed, spp, ..base.clone() };
        let r = render_scene(&ctx, &scene, &s).unwrap();
        assert_eq!(r.counters.nonfinite_samples, 0);
        assert_eq!(r.counters.media_capped, 0);
        r.image
    };
    // (Power sampling is the noisy one here: 4x the samples.)
    let power = render(LightSampler::Power, Strategy::Light, 3, 256);
    let bvh = render(LightSampler::Bvh, Strategy::Light, 4, 64);
    let bvh_mis = render(LightSampler::Bvh, Strategy::Mis, 5, 64);
    for (name, a, b) in
        [("bvh - power", &bvh, &power), ("bvh+mis - power", &bvh_mis, &power), ("bvh+mis - bvh", &bvh_mis, &bvh)]
    {
        for c in 0..3 {
            let d: Vec<f64> = a.pixels.iter().zip(&b.pixels).map(|(x, y)| x[c] as f64 - y[c] as f64).collect();
            let (m, se) = mean_se(&d);
            eprintln!(
                "{name:<16} channel {c}: {:.5} - {:.5} = {m:+.2e} (se {se:.1e}, z {:+.2})",
                a.mean()[c],
                b.mean()[c],
                m / se
            );
            assert!(m.abs() <= 5.0 * se, "{name}: channel {c} differs by {:.2} standard errors", m / se);
        }
    }
    common::assert_no_validation_messages(&ctx);
}
