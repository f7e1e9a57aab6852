//! KHR_lights_punctual lights against their analytic direct light on a Lambertian plane.
//!
//! Scene: the plane y = 0 (albedo a, one-sided, facing +y) seen straight down by a pinhole camera,
//! lit by one punctual light. With max depth 2 (direct light only) and one light in the emitter table
//! the estimate has no randomness except the pixel jitter: each sample's radiance is exactly
//!     L(x) = a / pi * I * cos(theta) / r^2 * falloff * window      (point, spot)
//!     L(x) = a / pi * E * cos(theta)                                (directional)
//! at the point x its camera ray hits. The test evaluates L in f64 at the same jittered film
//! positions the shader uses (each sample's first 2D draw of shaders/sampling/rng.glsl, from the host
//! twin in tests/common/rng.rs: the Sobol' sampler by default, the independent one where a case asks),
//! so expected and rendered pixels differ by float rounding alone.
//!
//! Tolerance (derived, not tuned): |rendered - expected| <= 5e-5 * expected + 1e-5 * peak.
//!  - The hit point from the f32 ray-triangle test is off by a few ulps of the scene scale (plane
//!    half-size 4: ulp 4.8e-7; allow 8 ulps = 4e-6). L changes by at most ~3 |dx| / r relative for the
//!    inverse-square law and cosine (r >= 0.6 here): 2e-5 relative.
//!  - The f32 shading arithmetic (~30 operations, 6e-8 each) and the f32 running sum over 64 samples
//!    (64 x 6e-8): under 6e-6 relative.
//!  - Together under 2.6e-5 relative; the bound allows 2x that. The absolute 1e-5 * peak term covers
//!    pixels near the edge of a spot cone or a range, where L falls to 0 with a steep slope (d falloff
//!    / d cos = 2 a / (cos_inner - cos_outer) <= 25 here; a cos error of 7e-7 (4e-6 / r) moves L by
//!    under 2e-5 of the peak, and only in pixels whose samples straddle the edge).
//!    Measured: the worst error is 0.6 % (point) to 6 % (spot) of this bound.
//!
//! The same expected image holds for the Whitted integrator (direct light with a shadow ray at diffuse
//! vertices), for MIS (a delta light's MIS weight is 1) and at any max depth on a lone plane; BSDF
//! sampling alone never finds a delta light (black image).

mod common;

use ashlight::integrator::{render_scene, Integrator, LightSampler, RenderSettings, Sampler, Strategy};
use ashlight::scene::{
    load_gltf, load_gltf_bytes, LightKind, LoadOptions, Material, PerspectiveCamera, PunctualLight, Scene, Triangle,
};
use glam::{DVec3, Vec3};

const RES: u32 = 48;
const SPP: u32 = 64;
const HALF: f32 = 4.0;

fn plane_scene(albedo: Vec3, lights: Vec<PunctualLight>, eye: Vec3, tan_half: f32) -> Scene {
    let c = |x: f32, z: f32| Vec3::new(x, 0.0, z);
    let (l, h) = (-HALF, HALF);
    // Counter-clockwise seen from +y.
    let triangles = vec![
        Triangle { p: [c(l, l), c(l, h), c(h, h)], n: None, material: 0 },
        Triangle { p: [c(l, l), c(h, h), c(h, l)], n: None, material: 0 },
    ];
    let target = Vec3::new(eye.x, 0.0, eye.z);
    Scene {
        name: "punctual plane".into(),
        triangles,
        materials: vec![Material::lambertian("plane", albedo)],
        camera: Some(PerspectiveCamera::look_at(eye, target, Vec3::NEG_Z, 2.0 * tan_half.atan(), "test".into())),
        warnings: vec![],
        uvs: vec![],
        textures: vec![],
        tangents: vec![],
        lights,
        bounds_min: Vec3::new(l, 0.0, l),
        bounds_max: Vec3::new(h, 0.0, h),
        density_grids: vec![],
    }
}

/// Radiance towards the camera from plane point x lit by `light` (the glTF formulas, in f64).
fn analytic(light: &PunctualLight, albedo: f64, x: DVec3) -> f64 {
    let n = DVec3::Y;
    let i = light.intensity.as_dvec3();
    let (wi, li) = match light.kind {
        LightKind::Directional => (-light.direction.as_dvec3(), i.x),
        _ => {
            let to = light.position.as_dvec3() - x;
            let r2 = to.length_squared();
            let wi = to / r2.sqrt();
            let window = light.range.map_or(1.0, |r| (1.0 - (r2.sqrt() / r as f64).powi(4)).clamp(0.0, 1.0));
            let falloff = match light.kind {
                LightKind::Spot { cos_inner, cos_outer } => {
                    let cd = light.direction.as_dvec3().dot(-wi);
                    let a = ((cd - cos_outer as f64) / (cos_inner as f64 - cos_outer as f64)).clamp(0.0, 1.0);
                    a * a
                }
                _ => 1.0,
            };
            (wi, i.x * falloff * window / r2)
        }
    };
    albedo / std::f64::consts::PI * li * n.dot(wi).max(0.0)
}

/// Expected image: the analytic radiance for the light's first channel at the shader's jittered film
/// positions, scaled per channel by the light's colour and the albedo.
fn expected_image(scene: &Scene, light: &PunctualLight, settings: &RenderSettings) -> Vec<[f64; 3]> {
    let sobol = settings.sampler == Sampler::Sobol;
    let (cam, _) = scene.camera_frame(RES, RES);
    let o = cam.origin.as_dvec3();
    let albedo = scene.materials[0].base_color.as_dvec3();
    let colour = light.intensity.as_dvec3() / light.intensity.x as f64;
    let mono = PunctualLight { intensity: Vec3::splat(light.intensity.x), ..light.clone() };
    let mut out = vec![[0.0; 3]; (RES * RES) as usize];
    for py in 0..RES {
        for px in 0..RES {
            let pixel = py * RES + px;
            let mut sum = 0.0;
            for s in 0..SPP {
                let (jx, jy) = common::rng::next2(sobol, pixel, s, 0, settings.seed);
                let fx = (px as f32 + jx) / RES as f32;
                let fy = (py as f32 + jy) / RES as f32;
                let d = (2.0 * fx as f64 - 1.0) * cam.right.as_dvec3()
                    + (1.0 - 2.0 * fy as f64) * cam.up.as_dvec3()
                    + cam.forward.as_dvec3();
                let t = -o.y / d.y;
                let x = o + t * d;
                assert!(x.x.abs() < HALF as f64 && x.z.abs() < HALF as f64, "the view must stay on the plane");
                sum += analytic(&mono, 1.0, x);
            }
            let v = sum / SPP as f64;
            out[pixel as usize] = [v * albedo.x * colour.x, v * albedo.y * colour.y, v * albedo.z * colour.z];
        }
    }
    out
}

/// Render and compare with the analytic image; returns the peak expected value.
fn check(scene: &Scene, settings: &RenderSettings, what: &str) -> f64 {
    let ctx = common::validated_context();
    let r = render_scene(&ctx, scene, settings).unwrap();
    common::assert_no_validation_messages(&ctx);
    assert_eq!(r.counters.nonfinite_samples, 0);
    let expected = expected_image(scene, &scene.lights[0], settings);
    let peak = expected.iter().flat_map(|p| p.iter()).cloned().fold(0.0, f64::max);
    assert!(peak > 0.0, "{what}: the analytic image is black (test setup)");
    let mut worst = 0.0f64;
    for (i, (got, want)) in r.image.pixels.iter().zip(&expected).enumerate() {
        for c in 0..3 {
            let err = (got[c] as f64 - want[c]).abs();
            let tol = 5e-5 * want[c] + 1e-5 * peak;
            assert!(
                err <= tol,
                "{what}: pixel ({}, {}) channel {c}: rendered {} expected {} (error {err:.3e}, tolerance {tol:.3e})",
                i as u32 % RES,
                i as u32 / RES,
                got[c],
                want[c]
            );
            worst = worst.max(err / tol);
        }
    }
    eprintln!("{what}: peak {peak:.5}, worst error / tolerance {worst:.3}");
    peak
}

fn direct(settings: RenderSettings) -> RenderSettings {
    RenderSettings { width: RES, height: RES, spp: SPP, max_depth: 2, seed: 7, ..settings }
}

fn point(position: Vec3, intensity: Vec3, range: Option<f32>) -> PunctualLight {
    PunctualLight { kind: LightKind::Point, position, direction: Vec3::NEG_Y, intensity, range, source: "test".into() }
}

#[test]
fn point_light_on_lambertian_plane() {
    let light = point(Vec3::new(0.3, 1.0, -0.2), Vec3::new(2.0, 1.0, 0.5), None);
    let scene = plane_scene(Vec3::new(0.8, 0.5, 0.3), vec![light], Vec3::new(0.0, 2.0, 0.0), 0.6);
    check(&scene, &direct(RenderSettings::default()), "point");
    // A delta light: MIS gives it weight 1, a longer path adds nothing on a lone plane.
    check(&scene, &direct(RenderSettings { strategy: Strategy::Mis, ..Default::default() }), "point, MIS");
    check(&scene, &RenderSettings { max_depth: 8, ..direct(RenderSettings::default()) }, "point, max depth 8");
    let independent = RenderSettings { sampler: Sampler::Independent, ..Default::default() };
    check(&scene, &direct(independent), "point, independent sampler");
}

#[test]
fn whitted_point_light_gives_the_same_direct_light() {
    let light = point(Vec3::new(-0.4, 0.8, 0.3), Vec3::new(1.5, 1.5, 3.0), None);
    let scene = plane_scene(Vec3::new(0.6, 0.7, 0.2), vec![light], Vec3::new(0.0, 2.0, 0.0), 0.6);
    let s = direct(RenderSettings { integrator: Integrator::Whitted, max_depth: 8, ..Default::default() });
    check(&scene, &s, "Whitted point");
}

#[test]
fn point_light_range_fades_as_the_spec_recommends() {
    // range 1.2 from a light 0.7 above the plane: the window clamp(1 - (d/range)^4, 0, 1) cuts the
    // lit disc at radius sqrt(1.2^2 - 0.7^2) = 0.97, inside the view.
    let light = point(Vec3::new(0.1, 0.7, 0.0), Vec3::splat(1.0), Some(1.2));
    let scene = plane_scene(Vec3::splat(0.5), vec![light], Vec3::new(0.0, 2.0, 0.0), 0.7);
    check(&scene, &direct(RenderSettings::default()), "point with range");
}

#[test]
fn spot_light_cone_falloff() {
    // inner 0.3, outer 0.5 rad from 1.2 above, tilted: the cone and its falloff band are in view.
    let light = PunctualLight {
        kind: LightKind::Spot { cos_inner: 0.3f32.cos(), cos_outer: 0.5f32.cos() },
        position: Vec3::new(0.0, 1.2, 0.0),
        direction: Vec3::new(0.3, -1.0, 0.1).normalize(),
        intensity: Vec3::new(3.0, 2.0, 1.0),
        range: None,
        source: "test".into(),
    };
    let scene = plane_scene(Vec3::splat(0.7), vec![light], Vec3::new(0.3, 2.0, 0.1), 0.6);
    check(&scene, &direct(RenderSettings::default()), "spot");
}

#[test]
fn directional_light_is_constant_irradiance() {
    let light = PunctualLight {
        kind: LightKind::Directional,
        position: Vec3::ZERO,
        direction: Vec3::new(0.5, -1.0, 0.3).normalize(),
        intensity: Vec3::new(3.0, 2.5, 2.0),
        range: None,
        source: "test".into(),
    };
    let scene = plane_scene(Vec3::new(0.5, 0.4, 0.9), vec![light], Vec3::new(0.0, 2.0, 0.0), 0.6);
    check(&scene, &direct(RenderSettings::default()), "directional");
    // The light BVH takes it as an infinite light beside an empty tree (probability 1): the same image.
    check(
        &scene,
        &direct(RenderSettings { light_sampler: LightSampler::Bvh, ..Default::default() }),
        "directional through the light BVH",
    );
    // BSDF sampling alone cannot find a delta light.
    let ctx = common::validated_context();
    let r =
        render_scene(&ctx, &scene, &direct(RenderSettings { strategy: Strategy::Bsdf, ..Default::default() })).unwrap();
    assert!(r.image.pixels.iter().all(|p| p.iter().all(|&x| x == 0.0)), "BSDF-only sampling must not see it");
}

/// A glTF plane (4 x 4, facing +y) and `nodes` (node 0 the plane), `lights` in KHR_lights_punctual.
fn gltf_plane(nodes: serde_json::Value, lights: serde_json::Value) -> Vec<u8> {
    let positions: [[f32; 3]; 4] = [[-HALF, 0.0, -HALF], [-HALF, 0.0, HALF], [HALF, 0.0, HALF], [HALF, 0.0, -HALF]];
    let indices: [u32; 6] = [0, 1, 2, 0, 2, 3];
    let mut bin: Vec<u8> = bytemuck::cast_slice(&positions).to_vec();
    bin.extend_from_slice(bytemuck::cast_slice(&indices));
    let mut roots: Vec<usize> = vec![0];
    roots.extend(1..nodes.as_array().unwrap().len());
    // Only top-level nodes that are nobody's child are scene roots.
    let children: Vec<u64> = nodes
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|n| n["children"].as_array().cloned().unwrap_or_default())
        .map(|c| c.as_u64().unwrap())
        .collect();
    roots.retain(|r| !children.contains(&(*r as u64)));
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_specular"],
        "extensions": {"KHR_lights_punctual": {"lights": lights}},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1.0], "metallicFactor": 0.0},
                       "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [-HALF, 0.0, -HALF], "max": [HALF, 0.0, HALF]},
            {"bufferView": 1, "componentType": 5125, "count": 6, "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 24}
        ],
        "buffers": [{"byteLength": bin.len()}]
    });
    common::glb_bytes(&doc, &bin)
}

#[test]
fn spot_light_under_a_scaled_rotated_node() {
    // Parent: translation (0, 0.5, 0), rotation -90 deg about X, scale (2, 3, 0.5). Child: translation
    // (0.1, 0.2, 0.3), rotation phi = 20 deg about Y, holding the spot. By hand:
    //   position  = T_p + R_x(-90) S (0.1, 0.2, 0.3) = (0, 0.5, 0) + R_x(-90) (0.2, 0.6, 0.15)
    //             = (0.2, 0.65, -0.6)     [R_x(-90) maps (x, y, z) to (x, z, -y)]
    //   direction = normalize(R_x(-90) S R_y(phi) (0, 0, -1)) = normalize(R_x(-90) (-2 sin phi, 0, -0.5 cos phi))
    //             = normalize(-2 sin phi, -0.5 cos phi, 0)
    // The intensity is not scaled.
    let phi = 20f64.to_radians();
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let nodes = serde_json::json!([
        {"mesh": 0},
        {"translation": [0.0, 0.5, 0.0], "rotation": [-h, 0.0, 0.0, h], "scale": [2.0, 3.0, 0.5], "children": [2]},
        {"translation": [0.1, 0.2, 0.3], "rotation": [0.0, (phi / 2.0).sin(), 0.0, (phi / 2.0).cos()],
         "extensions": {"KHR_lights_punctual": {"light": 0}}}
    ]);
    let lights = serde_json::json!([
        {"type": "spot", "color": [1.0, 0.8, 0.6], "intensity": 2.5,
         "spot": {"innerConeAngle": 0.25, "outerConeAngle": 0.45}}
    ]);
    let bytes = gltf_plane(nodes, lights);
    let mut scene = load_gltf_bytes(&bytes, "scaled-spot.glb", None, &LoadOptions::default()).unwrap();
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    assert_eq!(scene.lights.len(), 1);
    let l = &scene.lights[0];
    let want_pos = DVec3::new(0.2, 0.65, -0.6);
    let want_dir = DVec3::new(-2.0 * phi.sin(), -0.5 * phi.cos(), 0.0).normalize();
    assert!((l.position.as_dvec3() - want_pos).length() < 1e-6, "position {:?}", l.position);
    assert!((l.direction.as_dvec3() - want_dir).length() < 1e-6, "direction {:?} vs {want_dir:?}", l.direction);
    assert!((l.intensity - Vec3::new(2.5, 2.0, 1.5)).abs().max_element() < 1e-6, "intensity {:?}", l.intensity);
    assert_eq!(l.kind, LightKind::Spot { cos_inner: 0.25f32.cos(), cos_outer: 0.45f32.cos() });
    // The cone axis meets the plane at (0.2 + 0.65 * 2 tan(phi) / 0.5, -0.6) = (1.146, -0.6): look there.
    let axis_hit = want_pos.x - want_pos.y * want_dir.x / want_dir.y;
    scene.camera = Some(PerspectiveCamera::look_at(
        Vec3::new(axis_hit as f32, 2.0, -0.6),
        Vec3::new(axis_hit as f32, 0.0, -0.6),
        Vec3::NEG_Z,
        2.0 * 0.6f32.atan(),
        "test".into(),
    ));
    check(&scene, &direct(RenderSettings::default()), "spot under a scaled, rotated node");
}

#[test]
fn bad_lights_are_errors_naming_the_light() {
    let node = serde_json::json!([{"mesh": 0}, {"translation": [0.0, 1.0, 0.0], "extensions": {"KHR_lights_punctual": {"light": 0}}}]);
    let cases = [
        (serde_json::json!([{"type": "point", "intensity": -1.0, "name": "neg"}]), "intensity -1 is negative"),
        (
            serde_json::json!([{"type": "point", "color": [1.0, -0.5, 1.0], "name": "neg"}]),
            "has a negative or non-finite component",
        ),
        (
            serde_json::json!([{"type": "spot", "name": "cone", "spot": {"innerConeAngle": 0.6, "outerConeAngle": 0.4}}]),
            "must satisfy 0 <= inner <= outer <= pi/2",
        ),
        (
            serde_json::json!([{"type": "spot", "name": "wide", "spot": {"innerConeAngle": 0.1, "outerConeAngle": 2.0}}]),
            "must satisfy 0 <= inner <= outer <= pi/2",
        ),
        (serde_json::json!([{"type": "spot", "name": "nospot"}]), "lights[0].spot: Missing data"),
        (serde_json::json!([{"type": "point", "range": 0.0, "name": "r"}]), "range 0 must be positive"),
        (serde_json::json!([{"type": "area", "name": "unknown"}]), "lights[0].type: Invalid value"),
    ];
    for (lights, needle) in cases {
        let bytes = gltf_plane(node.clone(), lights.clone());
        let err = match load_gltf_bytes(&bytes, "bad-light.glb", None, &LoadOptions::default()) {
            Ok(_) => panic!("{lights}: loaded without an error"),
            Err(e) => format!("{e:#}"),
        };
        eprintln!("{lights} -> {err}");
        assert!(err.starts_with("bad-light.glb: "), "{err}");
        assert!(err.contains(needle), "{lights}: '{err}' does not say '{needle}'");
        assert!(!err.contains("internal inconsistency"), "{err}");
    }
}

/// LightsPunctualLamp (shared corpus): its five point lights are loaded and light the scene.
#[test]
fn lights_punctual_lamp_is_lit() {
    let Some(dir) = common::scene_corpus("LightsPunctualLamp") else { return };
    let path = dir.join("LightsPunctualLamp/glTF/LightsPunctualLamp.gltf");
    let scene = ashlight::scene::load_gltf(&path, &LoadOptions::default()).unwrap();
    assert_eq!(scene.lights.len(), 5, "five point lights");
    assert!(scene.lights.iter().all(|l| l.kind == LightKind::Point));
    // (The message after the file name: a clone's path may contain "light", e.g. ".../ashlight/...".)
    let about_lights = |w: &String| w.split_once(".gltf: ").map_or(w.as_str(), |(_, m)| m).contains("light");
    assert!(!scene.warnings.iter().any(about_lights), "{:?}", scene.warnings);
    let ctx = common::validated_context();
    let settings = RenderSettings { width: 48, height: 48, spp: 8, ..Default::default() };
    let lit = render_scene(&ctx, &scene, &settings).unwrap();
    let unlit = render_scene(&ctx, &Scene { lights: vec![], ..scene.clone() }, &settings).unwrap();
    common::assert_no_validation_messages(&ctx);
    let mean = |img: &ashlight::output::Image| {
        img.pixels.iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum::<f64>() / img.pixels.len() as f64
    };
    let (with, without) = (mean(&lit.image), mean(&unlit.image));
    eprintln!("LightsPunctualLamp mean: with its lights {with:.5}, without {without:.5}");
    assert!(with > 1.5 * without + 1e-3, "the point lights add light: {with} vs {without}");
}

/// The default Cornell box with a point and a spot light added (the spot under a rotated node scaled
/// by 3), against its Mitsuba 3 reference (assets/punctual: 16384 spp, 64x64; units 1 cd = 1 W/sr as
/// the peer converts them): image mean within 5 standard errors per channel (ours from the variance
/// layer, the reference's from its _var.exr). The spot is hard-edged (inner = outer), where glTF's and
/// Mitsuba's falloffs agree. (With the glTF sample code's 1e-3 floor on cos_inner - cos_outer, which
/// ashlight does not apply, the cone lost 0.38 % of the spot's light and this test measured z -1.8,
/// -2.1, -2.3.)
#[test]
fn cornell_with_point_and_spot_matches_mitsuba() {
    let dir = common::repo_root().join("assets/punctual");
    common::manifest::check(&dir, "cornell_punctual", 512);
}

/// The same scene with its point and spot light chosen by the light BVH (their LightBounds:
/// src/light_bvh.rs punctual_bounds) against the same Mitsuba reference and tolerance.
#[test]
fn cornell_with_point_and_spot_through_the_light_bvh_matches_mitsuba() {
    let dir = common::repo_root().join("assets/punctual");
    common::manifest::check(&dir, "cornell_punctual_light_bvh", 512);
}

/// Emissive triangles, a point, a spot and a directional light (shining in through the box's open
/// side) together: the light BVH (tree for the first three, the directional light beside it with
/// probability 1/2) and the power sampler agree in image mean within 5 standard errors (from the
/// variance layers of both), and the directional light adds light (more than 5 standard errors).
#[test]
fn light_bvh_with_a_directional_light_beside_the_tree_agrees_with_power_sampling() {
    let mut scene =
        load_gltf(&common::repo_root().join("assets/punctual/cornell_punctual.gltf"), &LoadOptions::default()).unwrap();
    let forward = scene.camera.as_ref().expect("the scene has a camera").forward;
    let without = scene.clone();
    scene.lights.push(PunctualLight {
        kind: LightKind::Directional,
        position: Vec3::ZERO,
        direction: (forward + Vec3::new(0.1, -0.3, 0.0)).normalize(),
        intensity: Vec3::new(2.0, 1.8, 1.5),
        range: None,
        source: "test directional".into(),
    });
    let ctx = common::validated_context();
    let run = |scene: &Scene, sampler: LightSampler| {
        let s = RenderSettings {
            width: 64,
            height: 64,
            spp: 256,
            seed: 3,
            aov: true,
            sampler: Sampler::Independent, // the variance layer assumes independent samples
            light_sampler: sampler,
            ..Default::default()
        };
        let r = render_scene(&ctx, scene, &s).unwrap();
        assert_eq!(r.counters.nonfinite_samples, 0);
        let var = r.aov.unwrap().variance;
        let n = r.image.pixels.len() as f64;
        let mean: Vec<f64> = (0..3).map(|c| r.image.pixels.iter().map(|p| p[c] as f64).sum::<f64>() / n).collect();
        let se: Vec<f64> = (0..3).map(|c| var.iter().map(|v| v[c] as f64).sum::<f64>().sqrt() / n).collect();
        (mean, se)
    };
    let (power, se_p) = run(&scene, LightSampler::Power);
    let (bvh, se_b) = run(&scene, LightSampler::Bvh);
    let (dark, se_d) = run(&without, LightSampler::Power);
    for c in 0..3 {
        let z = (bvh[c] - power[c]) / (se_p[c].powi(2) + se_b[c].powi(2)).sqrt();
        let gain = (power[c] - dark[c]) / (se_p[c].powi(2) + se_d[c].powi(2)).sqrt();
        eprintln!(
            "channel {c}: power {:.6} bvh {:.6} (z {z:+.2}); without the directional light {:.6} ({gain:.1} se less)",
            power[c], bvh[c], dark[c]
        );
        assert!(z.abs() <= 5.0, "channel {c}: the light BVH and power sampling disagree (z {z:+.2})");
        assert!(gain > 5.0, "channel {c}: the directional light adds no light that the test can see");
    }
    common::assert_no_validation_messages(&ctx);
}
