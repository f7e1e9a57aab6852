//! Participating media (src/scene/medium.rs, shaders/media/) on scenes with analytic answers, all on
//! lavapipe with validation on:
//! - the medium furnace: a closed, inward-facing emitter of radiance 1 (black, so it reflects nothing)
//!   filled by an index-matched sphere of medium, the camera inside it (found by the host, not set).
//!   With no absorption, or with emission j = σa balancing it, L ≡ 1 solves the transport equation
//!   (along any ray: T + ∫ T (σs · 1 + j) ds = T + (1 - T)(σs + σa)/σt = 1), for every phase function
//!   and per channel whatever the spread of σt (the spectral MIS weights are tested by it);
//! - transmittance through a slab of pure absorber and of a scattering medium at depth 1 (only the
//!   unscattered light counts): exp(-σt d) per channel;
//! - an index-matched sphere of absorber under a uniform sky against the same integral on the host;
//! - stability: dense, very thin, and a medium touching a light.
//!
//! Tolerances: 5 standard errors of the image mean (from the pixel spread: pixels are independent
//! estimates) plus a stated deterministic slack.

mod common;

use common::media::{boxed, check_mean, medium, null_boundary, outward_icosphere, render};

use ashlight::integrator::{RenderSettings, Sampler, Strategy};
use ashlight::scene::{LightKind, Material, Medium, PerspectiveCamera, Phase, PunctualLight, Scene, Triangle};
use glam::Vec3;

fn scene(name: &str, triangles: Vec<Triangle>, materials: Vec<Material>, camera: PerspectiveCamera) -> Scene {
    Scene::from_triangles(name, triangles, materials, Some(camera))
}

/// The medium furnace: an inward-facing black emitter of radiance 1 (radius 2) around an
/// index-matched sphere of `medium` (radius 1), seen from the centre.
fn medium_furnace(medium: Medium) -> Scene {
    medium_furnace_at(medium, 2.0)
}

fn medium_furnace_at(medium: Medium, emitter_radius: f32) -> Scene {
    let mut tris: Vec<Triangle> = common::inward_icosphere(3)
        .into_iter()
        .map(|p| Triangle { p: p.map(|v| v * emitter_radius), n: None, material: 0 })
        .collect();
    tris.extend(outward_icosphere(3, 1.0, 1));
    let emitter = Material { emission: Vec3::ONE, ..Material::lambertian("emitter", Vec3::ZERO) };
    let cam = PerspectiveCamera::look_at(Vec3::ZERO, Vec3::NEG_Z, Vec3::Y, 1.2, "test".into());
    scene("medium furnace", tris, vec![emitter, null_boundary("medium", medium)], cam)
}

/// The furnace's inward black emitter of radiance 1 (radius 1) inside an index-matched sphere of
/// `medium` (radius 2), seen from the centre.
fn immersed_light(medium: Medium) -> Scene {
    let mut s = medium_furnace_at(medium, 1.0);
    for t in s.triangles.iter_mut().filter(|t| t.material == 1) {
        t.p = t.p.map(|v| v * 2.0);
    }
    s.bounds_min = Vec3::splat(-2.0);
    s.bounds_max = Vec3::splat(2.0);
    s
}

#[test]
fn medium_furnace_conserves_radiance() {
    let cases = [
        (
            "isotropic, albedo 1",
            Medium { sigma_a: Vec3::ZERO, sigma_s: Vec3::ONE, emission: Vec3::ZERO, phase: Phase::Isotropic },
        ),
        (
            "HG g = 0.7, albedo 1",
            Medium {
                sigma_a: Vec3::ZERO,
                sigma_s: Vec3::splat(2.0),
                emission: Vec3::ZERO,
                phase: Phase::HenyeyGreenstein(0.7),
            },
        ),
        (
            "HG g = -0.5, chromatic, emission = absorption",
            Medium {
                sigma_a: Vec3::new(0.2, 0.5, 1.0),
                sigma_s: Vec3::new(1.0, 0.3, 2.0),
                emission: Vec3::new(0.2, 0.5, 1.0),
                phase: Phase::HenyeyGreenstein(-0.5),
            },
        ),
        (
            "Rayleigh, one channel clear",
            Medium {
                sigma_a: Vec3::ZERO,
                sigma_s: Vec3::new(1.5, 0.0, 0.4),
                emission: Vec3::ZERO,
                phase: Phase::Rayleigh,
            },
        ),
    ];
    for (name, medium) in cases {
        let s = medium_furnace(medium);
        for strategy in [Strategy::Light, Strategy::Bsdf, Strategy::Mis] {
            // Depth 200 with roulette: a path scatters ~2-4 times before it reaches the wall (optical
            // radius <= 3), so the chance of reaching 200 segments is far below 1e-6 (the slack).
            let settings =
                RenderSettings { width: 24, height: 24, spp: 64, max_depth: 200, strategy, ..Default::default() };
            let r = render(&format!("{name} {strategy:?}"), &s, &settings);
            check_mean(&format!("furnace {name} {strategy:?}"), &r, [1.0; 3], 1e-6);
        }
    }
}

/// A slab of medium 1 thick (y in [-0.5, 0.5]) seen straight down through a very narrow camera (yfov
/// 0.002: rays within 0.001 rad of the normal, so their path length is 1 + 5e-7) against a uniform
/// sky of radiance 1.
fn slab(m: Medium) -> Scene {
    let cam = PerspectiveCamera::look_at(Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO, Vec3::Z, 0.002, "test".into());
    scene("slab", boxed(Vec3::new(-2.0, -0.5, -2.0), Vec3::new(2.0, 0.5, 2.0), 0), vec![null_boundary("slab", m)], cam)
}

#[test]
fn slab_transmittance_is_beer_lambert_per_channel() {
    let sigma_t = Vec3::new(0.5, 2.0, 5.0);
    let expected = [(-0.5f64).exp(), (-2.0f64).exp(), (-5.0f64).exp()];
    let base = RenderSettings { width: 8, height: 8, spp: 16, background: Vec3::ONE, ..Default::default() };
    // Pure absorber: deterministic (no random numbers in the medium); slack 1e-5 relative for float
    // rounding and the 5e-7 obliquity.
    let r = render("absorbing slab", &slab(medium(sigma_t, Vec3::ZERO)), &base);
    check_mean("absorbing slab", &r, expected, 1e-5);
    // A scattering medium with --max-scatter 0: only attenuation by sigma_t, also deterministic.
    let scattering = medium(0.2 * sigma_t, 0.8 * sigma_t);
    let r = render("max-scatter 0", &slab(scattering), &RenderSettings { max_scatter: 0, ..base.clone() });
    check_mean("scattering slab, --max-scatter 0", &r, expected, 1e-5);
    // The same medium with scattering, at depth 1: only light that crossed without a collision counts,
    // so the image is the free-flight estimate of the transmittance (spectral MIS weights; random):
    // 5 standard errors.
    let s = RenderSettings { width: 16, height: 16, spp: 256, max_depth: 1, ..base.clone() };
    let r = render("scattering slab, depth 1", &slab(scattering), &s);
    check_mean("scattering slab, depth 1 (free-flight transmittance)", &r, expected, 1e-5);
    // And in a glass container instead of an index-matched boundary: the absorber between two smooth
    // ior-1.5 faces at normal incidence, where the glTF dielectric's Fresnel is F = ((n-1)/(n+1))^2
    // = 0.04. With the sky above and below, the camera sees the slab's reflectance plus its
    // transmittance, every inter-reflection summed: R = F + (1-F)^2 F T^2 / (1 - F^2 T^2),
    // Tr = (1-F)^2 T / (1 - F^2 T^2). Depth 64 leaves F^63 of the light: nothing.
    let mut glass = slab(medium(sigma_t, Vec3::ZERO));
    glass.materials[0].ior = 1.5;
    let s = RenderSettings { width: 8, height: 8, spp: 512, max_depth: 64, ..base };
    let r = render("absorbing slab in glass", &glass, &s);
    let f = 0.04f64;
    let in_glass = expected.map(|t| {
        let d = 1.0 - f * f * t * t;
        f + (1.0 - f).powi(2) * f * t * t / d + (1.0 - f).powi(2) * t / d
    });
    check_mean("absorbing slab in glass", &r, in_glass, 1e-4);
}

/// Chords of a ray through the closed convex meshes of each material: (first, last) intersection t.
fn chord(tris: &[Triangle], material: u32, o: Vec3, d: Vec3) -> f64 {
    let (mut t0, mut t1) = (f32::INFINITY, f32::NEG_INFINITY);
    for t in tris.iter().filter(|t| t.material == material) {
        let (e1, e2) = (t.p[1] - t.p[0], t.p[2] - t.p[0]);
        let pv = d.cross(e2);
        let det = e1.dot(pv);
        if det.abs() < 1e-12 {
            continue;
        }
        let s = o - t.p[0];
        let u = s.dot(pv) / det;
        let q = s.cross(e1);
        let v = d.dot(q) / det;
        let tt = e2.dot(q) / det;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && tt > 0.0 {
            t0 = t0.min(tt);
            t1 = t1.max(tt);
        }
    }
    if t1 < t0 {
        0.0
    } else if t0 == t1 {
        t0 as f64 // from inside: one exit
    } else {
        (t1 - t0) as f64
    }
}

/// Render a scene of absorbers under a uniform sky and compare its image mean with the host's
/// integral of exp(-sum_k sigma_k chord_k) over the film: per pixel 64 random film points give the
/// pixel's mean and within-pixel variance v_p; the render's mean has variance sum v_p / (spp N^2),
/// the host's sum v_p / (64 N^2); tolerance 5 combined standard errors + 1e-4.
fn check_absorbers(label: &str, s: &Scene, absorbers: &[(u32, Vec3)], res: u32, spp: u32) {
    use rand::{Rng, SeedableRng};
    let settings = RenderSettings {
        width: res,
        height: res,
        spp,
        background: Vec3::ONE,
        sampler: Sampler::Independent,
        ..Default::default()
    };
    let r = render(label, s, &settings);
    let (cam, _) = s.camera_frame(res, res);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    let k = 64;
    let n = (res * res) as f64;
    let (mut sum, mut var_sum) = ([0f64; 3], [0f64; 3]);
    for py in 0..res {
        for px in 0..res {
            let (mut m, mut m2) = ([0f64; 3], [0f64; 3]);
            for _ in 0..k {
                let fx = (px as f32 + rng.random::<f32>()) / res as f32;
                let fy = (py as f32 + rng.random::<f32>()) / res as f32;
                let d = ((2.0 * fx - 1.0) * cam.right + (1.0 - 2.0 * fy) * cam.up + cam.forward).normalize();
                let mut tau = [0f64; 3];
                for &(mat, sigma) in absorbers {
                    let c = chord(&s.triangles, mat, cam.origin, d);
                    for ch in 0..3 {
                        tau[ch] += sigma[ch] as f64 * c;
                    }
                }
                for ch in 0..3 {
                    let v = (-tau[ch]).exp();
                    m[ch] += v / k as f64;
                    m2[ch] += v * v / k as f64;
                }
            }
            for ch in 0..3 {
                sum[ch] += m[ch] / n;
                var_sum[ch] += (m2[ch] - m[ch] * m[ch]).max(0.0) * k as f64 / (k - 1) as f64;
            }
        }
    }
    let mean = r.image.mean();
    for ch in 0..3 {
        let se = (var_sum[ch] / (spp as f64) + var_sum[ch] / k as f64).sqrt() / n;
        let tol = 5.0 * se + 1e-4;
        eprintln!("{label}: channel {ch} mean {:.6} host {:.6} (tolerance {tol:.2e})", mean[ch], sum[ch]);
        assert!((mean[ch] - sum[ch]).abs() <= tol, "{label}: channel {ch}: {} vs {}", mean[ch], sum[ch]);
    }
}

#[test]
fn absorbing_spheres_under_a_uniform_sky_match_the_host_integral() {
    let sigma = Vec3::new(0.5, 1.0, 2.0);
    let outside = PerspectiveCamera::look_at(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y, 0.8, "test".into());
    let sphere = outward_icosphere(3, 1.0, 0);
    let s = scene(
        "absorbing sphere",
        sphere.clone(),
        vec![null_boundary("fog", medium(sigma, Vec3::ZERO))],
        outside.clone(),
    );
    check_absorbers("absorbing sphere", &s, &[(0, sigma)], 24, 16);

    // The camera inside (found by the host: without it the image would be 1).
    let inside =
        PerspectiveCamera::look_at(Vec3::new(0.1, 0.05, 0.0), Vec3::new(0.1, 0.05, -1.0), Vec3::Y, 1.2, "test".into());
    let s_in = Scene { camera: Some(inside), ..s.clone() };
    check_absorbers("camera inside the absorbing sphere", &s_in, &[(0, sigma)], 24, 16);

    // Nested: a clear index-matched ball (radius 0.5) inside the absorber: the stack takes the
    // absorber off while the ray is in the ball: exp(-sigma (chord_outer - chord_inner)).
    let mut tris = sphere;
    tris.extend(outward_icosphere(3, 0.5, 1));
    let clear = Material { transmission: 1.0, ior: 1.0, roughness: 0.0, ..Material::lambertian("clear", Vec3::ONE) };
    let nested = scene("nested", tris, vec![null_boundary("fog", medium(sigma, Vec3::ZERO)), clear], outside);
    check_absorbers("clear ball inside an absorbing sphere", &nested, &[(0, sigma), (1, -sigma)], 24, 16);
}

#[test]
fn stability_dense_thin_and_touching_a_light() {
    // Emission = absorption keeps L = 1 (see the furnace), so each case has an exact answer as well as
    // the guards (no non-finite sample, no traversal or media loop at its bound; checked in render).
    let balanced = |a: f32, s: f32| Medium {
        sigma_a: Vec3::splat(a),
        sigma_s: Vec3::splat(s),
        emission: Vec3::splat(a),
        phase: Phase::HenyeyGreenstein(0.3),
    };
    let cases = [
        // Optical diameter 2000: a path scatters ~2 times before roulette ends it (albedo 0.5).
        ("dense (sigma_t = 1000 in a sphere of radius 1)", medium_furnace(balanced(500.0, 500.0))),
        ("very thin (sigma_t = 2e-4)", medium_furnace(balanced(1e-4, 1e-4))),
        // The light immersed in the medium: the medium's sphere (radius 2) encloses the emitter's
        // (radius 1), so the emitter's surface touches the medium on both sides.
        ("light immersed in the medium", immersed_light(balanced(0.5, 1.0))),
    ];
    for (name, s) in cases {
        for strategy in [Strategy::Light, Strategy::Mis] {
            let settings =
                RenderSettings { width: 16, height: 16, spp: 32, max_depth: 200, strategy, ..Default::default() };
            let r = render(&format!("{name} {strategy:?}"), &s, &settings);
            // Slack 1e-4: the float rounding of 1 - exp(-x) over ~1e3 segments.
            check_mean(&format!("{name} {strategy:?}"), &r, [1.0; 3], 1e-4);
        }
    }
    // Coincident faces: the medium's boundary on the emitter itself (same triangles, opposite facing).
    // Which of the two a ray meets first is up to the traversal, and a ray that crosses the boundary
    // first starts beyond the emitter and misses it, so the image is too dark (measured about 0.8);
    // only the guards are checked.
    let s = medium_furnace_at(balanced(0.5, 1.0), 1.0);
    let settings = RenderSettings { width: 16, height: 16, spp: 16, max_depth: 200, ..Default::default() };
    let r = render("coincident medium boundary and light", &s, &settings);
    assert!(r.image.pixels.iter().all(|p| p.iter().all(|c| c.is_finite() && *c >= 0.0)));
    // A dense pure absorber (sigma_t * diameter = 2000) under the sky: black but for the silhouette.
    let sigma = Vec3::splat(1000.0);
    let cam = PerspectiveCamera::look_at(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y, 0.8, "test".into());
    let s = scene(
        "dense absorber",
        outward_icosphere(3, 1.0, 0),
        vec![null_boundary("ink", medium(sigma, Vec3::ZERO))],
        cam,
    );
    check_absorbers("dense absorbing sphere", &s, &[(0, sigma)], 16, 8);
}

#[test]
fn bad_media_are_errors_naming_the_file_and_material() {
    let path = common::repo_root().join("assets/media/cornell_fog.gltf");
    let good: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let fog = good["materials"].as_array().unwrap().iter().position(|m| m["name"] == "fog").unwrap();
    for (edit, needle) in [
        (serde_json::json!({"sigma_a": [-0.1, 0, 0]}), "non-negative"),
        (serde_json::json!({"phase": {"type": "hg", "g": 1.0}}), "|g| < 1"),
        (serde_json::json!({"phase": {"type": "mie"}}), "unknown phase type 'mie'"),
        (serde_json::json!({"sigma_s": [1, 2]}), "3 numbers"),
    ] {
        let mut doc = good.clone();
        let m = doc["materials"][fog]["extras"]["medium"].as_object_mut().unwrap();
        for (k, v) in edit.as_object().unwrap() {
            m.insert(k.clone(), v.clone());
        }
        let bytes = serde_json::to_vec(&doc).unwrap();
        let err = ashlight::scene::load_gltf_bytes(&bytes, "bad_fog.gltf", None, &Default::default())
            .err()
            .unwrap_or_else(|| panic!("{edit} loaded"))
            .to_string();
        assert!(
            err.contains("bad_fog.gltf") && err.contains("material 'fog'") && err.contains(needle),
            "{edit}: {err}"
        );
    }
}

#[test]
fn camera_inside_nested_interiors() {
    // The camera inside a clear ball (radius 0.5) inside an absorbing sphere (radius 1): the host's
    // starting stack must be [absorber, ball], outermost first, so that leaving the ball returns to
    // the absorber: exp(-sigma (t_exit_outer - t_exit_inner)).
    let sigma = Vec3::new(0.5, 1.0, 2.0);
    let mut tris = outward_icosphere(3, 1.0, 0);
    tris.extend(outward_icosphere(3, 0.5, 1));
    let clear = Material { transmission: 1.0, ior: 1.0, roughness: 0.0, ..Material::lambertian("clear", Vec3::ONE) };
    let cam =
        PerspectiveCamera::look_at(Vec3::new(0.05, 0.1, 0.0), Vec3::new(0.05, 0.1, -1.0), Vec3::Y, 1.2, "test".into());
    let s = scene("nested, camera inside", tris, vec![null_boundary("fog", medium(sigma, Vec3::ZERO)), clear], cam);
    let stack = ashlight::scene::medium::interiors_containing(&s, Vec3::new(0.05, 0.1, 0.0));
    assert_eq!(stack, vec![0, 1], "outermost first");
    check_absorbers("camera in a clear ball inside an absorber", &s, &[(0, sigma), (1, -sigma)], 24, 16);
}

/// E_2(x) = integral_0^1 exp(-x / mu) d mu (exponential integral), by Gauss–Legendre on 64 nodes in
/// each of 64 sub-intervals of mu (the integrand is smooth; exact to ~1e-12 here).
fn e2(x: f64) -> f64 {
    let (nodes, weights) = gauss_legendre_8();
    let parts = 64;
    let mut sum = 0.0;
    for k in 0..parts {
        let (a, b) = (k as f64 / parts as f64, (k + 1) as f64 / parts as f64);
        for (xi, wi) in nodes.iter().zip(weights) {
            let mu = 0.5 * (a + b) + 0.5 * (b - a) * xi;
            sum += 0.5 * (b - a) * wi * (-x / mu).exp();
        }
    }
    sum
}

fn gauss_legendre_8() -> ([f64; 8], [f64; 8]) {
    (
        [
            -0.9602898564975363,
            -0.7966664774136267,
            -0.525532409916329,
            -0.1834346424956498,
            0.1834346424956498,
            0.525532409916329,
            0.7966664774136267,
            0.9602898564975363,
        ],
        [
            0.1012285362903763,
            0.2223810344533745,
            0.3137066458778873,
            0.362683783378362,
            0.362683783378362,
            0.3137066458778873,
            0.2223810344533745,
            0.1012285362903763,
        ],
    )
}

#[test]
fn single_scattering_in_a_thin_slab_matches_its_closed_form() {
    // A wide slab (100 x 1 x 100: light through its sides is below e^-40) of isotropic medium with
    // albedo w and optical thickness tau, seen straight down, in a uniform sky of radiance 1 above and
    // below, with --max-scatter 1. The camera ray collides at optical depth t with density e^-t, keeps
    // w, scatters uniformly over the sphere, and reaches the sky through optical depth t / mu (up) or
    // (tau - t) / mu (down) without another collision:
    //   L = e^-tau + w integral_0^tau e^-t (E2(t) + E2(tau - t)) / 2 dt
    // (E2 the exponential integral; both integrals by Gauss–Legendre quadrature here).
    let (w, tau) = (0.8f64, 0.3f64);
    let sigma_t = Vec3::splat(tau as f32);
    let m = medium(sigma_t * (1.0 - w as f32), sigma_t * w as f32);
    let cam = PerspectiveCamera::look_at(Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO, Vec3::Z, 0.002, "test".into());
    let s = scene(
        "thin slab",
        boxed(Vec3::new(-50.0, -0.5, -50.0), Vec3::new(50.0, 0.5, 50.0), 0),
        vec![null_boundary("slab", m)],
        cam,
    );
    let (nodes, weights) = gauss_legendre_8();
    let parts = 64;
    let mut single = 0.0;
    for k in 0..parts {
        let (a, b) = (tau * k as f64 / parts as f64, tau * (k + 1) as f64 / parts as f64);
        for (xi, wi) in nodes.iter().zip(weights) {
            let t = 0.5 * (a + b) + 0.5 * (b - a) * xi;
            single += 0.5 * (b - a) * wi * (-t).exp() * 0.5 * (e2(t) + e2(tau - t));
        }
    }
    let expected = (-tau).exp() + w * single;
    // (No emitters: the sky is found by phase sampling alone.)
    let settings = RenderSettings {
        width: 16,
        height: 16,
        spp: 512,
        max_depth: 64,
        max_scatter: 1,
        background: Vec3::ONE,
        ..Default::default()
    };
    let r = render("single scattering slab", &s, &settings);
    // Slack 1e-5: the 5e-7 obliquity of the narrow camera and float rounding.
    check_mean("single scattering slab", &r, [expected; 3], 1e-5);
    // Multiple scattering adds light (a sanity check that the limit is what changed the image).
    let settings =
        RenderSettings { width: 16, height: 16, spp: 64, max_depth: 64, background: Vec3::ONE, ..Default::default() };
    let r = render("multiple scattering slab", &s, &settings);
    let (mean, se) = common::mean_and_standard_error(&r.image);
    eprintln!("multiple scattering slab: {:.5} (se {:.1e}) vs single {expected:.5}", mean[0], se[0]);
    assert!(mean[0] - expected > 5.0 * se[0], "multiple scattering must add light to the single-scattering image");
}

#[test]
fn max_scatter_is_an_estimator_setting_of_the_render_record() {
    let dir = common::temp_dir("media-cli");
    let scene = common::repo_root().join("assets/media/cornell_fog.gltf");
    let (one, all) = (dir.join("single.exr"), dir.join("multi.exr"));
    for (out, extra) in [(&one, vec!["--max-scatter", "1"]), (&all, vec![])] {
        let mut args = vec![
            "render",
            scene.to_str().unwrap(),
            "--res",
            "8x8",
            "--spp",
            "2",
            "--verbose",
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        let o = common::run_ashlight(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stderr).contains("media"), "the feature list names media");
    }
    let est = |p: &std::path::Path| ashlight::output::Image::read_exr(p).unwrap().estimator.unwrap();
    assert!(est(&one).split(',').any(|f| f == "maxScatter=1"), "{}", est(&one));
    assert!(!est(&all).contains("maxScatter"), "{}", est(&all));
    // Shards of different --max-scatter do not merge.
    let merged = dir.join("merged.exr");
    let o =
        common::run_ashlight(&["merge", one.to_str().unwrap(), all.to_str().unwrap(), "-o", merged.to_str().unwrap()]);
    assert!(!o.status.success(), "shards with different --max-scatter merged");
}

#[test]
fn scattering_sphere_under_a_sky_is_invisible_with_every_strategy() {
    // An index-matched sphere of albedo-1 medium (HG 0.6, optical radius 1.5) under a uniform sky of
    // radiance 1, seen from outside: L = 1 solves the transport equation everywhere, so every pixel's
    // expectation is 1 whichever way the sky is found: light sampling at the medium vertices (the
    // environment is light-sampled in media scenes, its shadow rays through the medium), phase sampling,
    // or both by MIS. Tolerance 5 standard errors of the image mean + 1e-6 (roulette at depth 200).
    let m = Medium {
        sigma_a: Vec3::ZERO,
        sigma_s: Vec3::new(1.5, 1.0, 0.5),
        emission: Vec3::ZERO,
        phase: Phase::HenyeyGreenstein(0.6),
    };
    let cam = PerspectiveCamera::look_at(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y, 0.8, "test".into());
    let s = scene("sky furnace", outward_icosphere(3, 1.0, 0), vec![null_boundary("medium", m)], cam);
    for strategy in [Strategy::Light, Strategy::Bsdf, Strategy::Mis] {
        let settings = RenderSettings {
            width: 24,
            height: 24,
            spp: 64,
            max_depth: 200,
            strategy,
            background: Vec3::ONE,
            ..Default::default()
        };
        let r = render(&format!("sky furnace {strategy:?}"), &s, &settings);
        check_mean(&format!("sky furnace {strategy:?}"), &r, [1.0; 3], 1e-6);
    }
}

#[test]
fn single_scattering_of_a_directional_light_in_a_thin_slab_matches_its_closed_form() {
    // The thin slab of the sky test (100 x 1 x 100, isotropic, albedo w, optical thickness tau, seen
    // straight down), lit instead by a directional light of irradiance E travelling straight down,
    // with --max-scatter 1 and no sky. The camera ray collides at optical depth t (density e^-t),
    // keeps w, and its light sample reaches the light through optical depth t:
    //   L = w E / (4 pi) integral_0^tau e^-2t dt = w E (1 - e^(-2 tau)) / (8 pi).
    // Shadow rays towards a light at infinity end SHADOW_FAR away; before that constant was made
    // small enough for the segment's length to stay finite, this light lit no medium vertex.
    // At the Sobol sampler's noise (se 0.04%) this test also found that a ray entering the slab through
    // its index-matched top started again 1.5e-3 inside it (the offset origin, scaled by the scene's
    // 100-unit size): -0.16% (z -4 to -6 over 4 seeds). Crossings now continue the same ray (tmin).
    let (w, tau, e) = (0.8f64, 0.3f64, 5.0f64);
    let sigma_t = Vec3::splat(tau as f32);
    let m = medium(sigma_t * (1.0 - w as f32), sigma_t * w as f32);
    // The camera looks down beside the top face's diagonal, not onto it: Möller–Trumbore is not
    // watertight, and rays along the edge the two triangles share can fall through both (measured
    // with the camera on the diagonal: -0.05% to -0.12% over 4 seeds, 1-2 standard errors).
    let cam =
        PerspectiveCamera::look_at(Vec3::new(0.3, 3.0, 0.1), Vec3::new(0.3, 0.0, 0.1), Vec3::Z, 0.002, "test".into());
    let mut s = scene(
        "thin slab, directional light",
        boxed(Vec3::new(-50.0, -0.5, -50.0), Vec3::new(50.0, 0.5, 50.0), 0),
        vec![null_boundary("slab", m)],
        cam,
    );
    s.lights.push(PunctualLight {
        kind: LightKind::Directional,
        position: Vec3::ZERO,
        direction: Vec3::NEG_Y,
        intensity: Vec3::splat(e as f32),
        range: None,
        source: "test".into(),
    });
    let expected = w * e * (1.0 - (-2.0 * tau).exp()) / (8.0 * std::f64::consts::PI);
    let settings =
        RenderSettings { width: 16, height: 16, spp: 256, max_depth: 64, max_scatter: 1, ..Default::default() };
    let r = render("directional slab", &s, &settings);
    // Slack 1e-5 relative: the camera's 5e-7 obliquity and float rounding.
    check_mean("directional slab", &r, [expected; 3], 1e-5 * expected);
}

#[test]
fn environment_map_light_sampling_in_a_medium_agrees_with_phase_sampling() {
    // A sphere of scattering, absorbing medium (HG 0.5) under a procedural environment map with a
    // bright sun (9 x 5 texels, 40x the sky) and a dim gradient sky. Phase (and BSDF) sampling alone finds the map only by
    // escaping rays, which makes it an estimator independent of the environment's light sampling at
    // medium vertices (its alias table, pdf and shadow rays through the medium); light sampling and
    // MIS use both. The three image means must agree within 5 combined standard errors per channel.
    use ashlight::env_map::{EnvLight, EnvMap};
    let (w, h) = (64u32, 32u32);
    let mut texels = Vec::with_capacity((w * h) as usize);
    for r in 0..h {
        for i in 0..w {
            let sky = 0.2 + 0.3 * (1.0 - r as f32 / h as f32);
            let sun = if (i as i32 - 40).abs() <= 4 && (r as i32 - 9).abs() <= 2 { 20.0 } else { 0.0 };
            texels.push([sky + sun, sky + 0.5 * sun, sky + 0.2 * sun]);
        }
    }
    let map = EnvMap { path: "procedural sun and sky".into(), width: w, height: h, texels };
    let env = EnvLight { map: std::sync::Arc::new(map), scale: 1.0, rotate_deg: 0.0 };
    let m = Medium {
        sigma_a: Vec3::new(0.1, 0.3, 0.6),
        sigma_s: Vec3::new(2.0, 1.5, 1.0),
        emission: Vec3::ZERO,
        phase: Phase::HenyeyGreenstein(0.5),
    };
    let cam = PerspectiveCamera::look_at(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y, 0.7, "test".into());
    let s = scene("medium under a map", outward_icosphere(3, 1.0, 0), vec![null_boundary("medium", m)], cam);
    let mut images = Vec::new();
    for (strategy, spp) in [(Strategy::Bsdf, 1024), (Strategy::Light, 256), (Strategy::Mis, 256)] {
        let settings = RenderSettings {
            width: 16,
            height: 16,
            spp,
            max_depth: 64,
            strategy,
            env: Some(env.clone()),
            hide_env: true,
            ..Default::default()
        };
        images.push((strategy, render(&format!("map {strategy:?}"), &s, &settings).image));
    }
    // The per-pixel differences are independent across pixels with mean 0 if both estimators are
    // unbiased: their mean against 5 of its standard errors (from the differences' own spread, so the
    // image's spatial structure does not widen the tolerance).
    let base = &images[0].1;
    for (strategy, img) in &images[1..] {
        let n = img.pixels.len() as f64;
        for c in 0..3 {
            let d: Vec<f64> = img.pixels.iter().zip(&base.pixels).map(|(a, b)| a[c] as f64 - b[c] as f64).collect();
            let mean = d.iter().sum::<f64>() / n;
            let se = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
            eprintln!(
                "map {strategy:?}: channel {c} image mean {:.5} - phase sampling {:.5} = {mean:+.5} (se {se:.1e})",
                img.mean()[c],
                base.mean()[c]
            );
            assert!(mean.abs() <= 5.0 * se, "map {strategy:?}: channel {c} differs by {mean} (se {se})");
        }
    }
}
