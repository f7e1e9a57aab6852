//! `KHR_materials_volume_scatter` (src/scene/volume_scatter.rs): the draft's multi-scatter ->
//! single-scatter albedo mapping on the host, the loader's Medium from a glTF with the extension,
//! its bad values as errors naming the file and material, and a render check: the fog sphere of
//! assets/media/cornell_fog.gltf described by the extension renders bit-identically to the same
//! sphere with `extras.medium` holding the coefficients the loader derived (same f32 values, same
//! shaders and random numbers: any difference in the loader's Medium or in how it reaches the GPU
//! would change the image).

mod common;

use ashlight::integrator::{render_scene, RenderSettings, Strategy};
use ashlight::scene::volume_scatter::{multiscatter_albedo, single_scatter_albedo};
use ashlight::scene::{load_gltf_bytes, Medium, Phase, Scene};
use base64::Engine as _;
use glam::Vec3;
use serde_json::{json, Value};

#[test]
fn the_drafts_albedo_mapping() {
    // The draft's formula at a few points, evaluated independently in f64 (Python):
    // 1 - (4.09712 + 4.20863 A - sqrt(9.59217 + 41.6808 A + 17.7126 A^2))^2.
    for (rho_ms, rho_ss) in
        [(0.1, 0.384_240_453_8), (0.5, 0.911_708_854_7), (0.8, 0.990_588_779_7), (0.9, 0.997_907_095_6)]
    {
        let got = single_scatter_albedo(rho_ms) as f64;
        assert!((got - rho_ss).abs() < 1e-6, "rho_ms {rho_ms}: {got} vs {rho_ss}");
    }
    // The ends: 0 -> 0 (5.7e-6 with the draft's rounded constants), 1 -> 1 (to 3e-11).
    assert!(single_scatter_albedo(0.0) < 1e-5);
    assert!(single_scatter_albedo(1.0) > 1.0 - 1e-6);
    // Round trip through van de Hulst's forward relation (the one the formula inverts): the draft's
    // 6-digit constants leave at most 1.2e-5 (measured in f64: 1.2e-5 at 1, 1.0e-5 at 0.9). Near
    // rho_ms = 1 the f32 rounding of rho_ss (<= 6e-8 below 1) is amplified by
    // |d rho_ms / d rho_ss| = |dA/ds| / (2 s) <= 2.3 / (2 s), s = sqrt(1 - rho_ss): 7e-8 / s more.
    let mut last = -1.0;
    for i in 0..=1000 {
        let a = i as f32 / 1000.0;
        let ss = single_scatter_albedo(a);
        assert!(ss >= last, "not increasing at {a}");
        last = ss;
        let back = multiscatter_albedo(ss);
        let tol = 2e-5 + 7e-8 / (1.0 - ss).sqrt().max(1e-4);
        assert!((back - a).abs() < tol, "round trip {a} -> {ss} -> {back} (tolerance {tol:.1e})");
    }
}

fn data_uri(bin: &[u8]) -> String {
    format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(bin))
}

/// One triangle with material `material` (extensions used: what it names).
fn one_triangle(material: Value) -> Vec<u8> {
    let bin: Vec<u8> =
        [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]].iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
    let doc = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_volume",
                           "KHR_materials_volume_scatter"],
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "material": 0}]}],
        "materials": [material],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]}],
        "bufferViews": [{"buffer": 0, "byteLength": bin.len()}],
        "buffers": [{"byteLength": bin.len(), "uri": data_uri(&bin)}]
    });
    serde_json::to_vec(&doc).unwrap()
}

fn wax(volume: Value, scatter: Value) -> Value {
    json!({
        "name": "wax",
        "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0, "roughnessFactor": 0},
        "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1}, "KHR_materials_ior": {"ior": 1},
                       "KHR_materials_volume": volume, "KHR_materials_volume_scatter": scatter}
    })
}

fn volume() -> Value {
    json!({"thicknessFactor": 1, "attenuationColor": [0.5, 0.25, 0.8], "attenuationDistance": 2})
}

fn load(material: Value) -> anyhow::Result<Scene> {
    load_gltf_bytes(&one_triangle(material), "wax.gltf", None, &Default::default())
}

fn close(a: Vec3, b: Vec3, rel: f32) -> bool {
    (a - b).abs().cmple(b.abs() * rel + Vec3::splat(1e-12)).all()
}

#[test]
fn a_gltf_with_the_extension_loads_into_the_mapped_medium() {
    let scatter = json!({"multiscatterColor": [0.9, 0.5, 0.0], "scatterAnisotropy": 0.3});
    let s = load(wax(volume(), scatter)).unwrap();
    let m = s.materials[0].medium.expect("a medium");
    // sigma_t = -ln(attenuationColor) / attenuationDistance; rho_ss from the draft's formula (the
    // values above); sigma_s = sigma_t rho_ss, sigma_a = sigma_t (1 - rho_ss).
    let sigma_t = Vec3::new(-(0.5f32.ln()), -(0.25f32.ln()), -(0.8f32.ln())) / 2.0;
    let rho_ss = Vec3::new(0.997_907_1, 0.911_708_85, 5.716_784e-6);
    assert!(close(m.sigma_t(), sigma_t, 1e-6), "{m:?}");
    assert!(close(m.sigma_s, sigma_t * rho_ss, 1e-5), "{m:?}");
    assert!(close(m.sigma_a, sigma_t * (Vec3::ONE - rho_ss), 1e-5), "{m:?}");
    assert_eq!(m.emission, Vec3::ZERO);
    assert_eq!(m.phase, Phase::HenyeyGreenstein(0.3));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);

    // The later spelling, and both spellings agreeing, give the same medium.
    for scatter in [
        json!({"multiscatterColorFactor": [0.9, 0.5, 0.0], "scatterAnisotropy": 0.3}),
        json!({"multiscatterColor": [0.9, 0.5, 0.0], "multiscatterColorFactor": [0.9, 0.5, 0.0], "scatterAnisotropy": 0.3}),
    ] {
        assert_eq!(load(wax(volume(), scatter.clone())).unwrap().materials[0].medium, Some(m), "{scatter}");
    }
    // Defaults: multiscatterColor 0 is a pure absorber (rho_ss = 5.7e-6), scatterAnisotropy 0 isotropic.
    let d = load(wax(volume(), json!({}))).unwrap().materials[0].medium.unwrap();
    assert!(close(d.sigma_a, sigma_t, 1e-5) && d.sigma_s.max_element() < 1e-5 * sigma_t.max_element(), "{d:?}");
    assert_eq!(d.phase, Phase::Isotropic);

    // Explicit extras.medium takes precedence (and says so).
    let mut mat = wax(volume(), json!({"multiscatterColor": [0.9, 0.5, 0.0]}));
    mat["extras"] = json!({"medium": {"sigma_a": [1, 2, 3]}});
    let s = load(mat).unwrap();
    assert_eq!(s.materials[0].medium, Some(Medium::absorbing(Vec3::new(1.0, 2.0, 3.0))));
    assert!(
        s.warnings.iter().any(|w| w.contains("overridden by extras.medium") && w.contains("'wax'")),
        "{:?}",
        s.warnings
    );

    // No volume to scatter in: thin-walled (thicknessFactor 0, the default) or no KHR_materials_volume.
    let thin = json!({"attenuationColor": [0.5, 0.25, 0.8], "attenuationDistance": 2});
    let mut no_volume = wax(volume(), json!({"multiscatterColor": [0.5, 0.5, 0.5]}));
    no_volume["extensions"].as_object_mut().unwrap().remove("KHR_materials_volume");
    for mat in [wax(thin, json!({"multiscatterColor": [0.5, 0.5, 0.5]})), no_volume] {
        let s = load(mat).unwrap();
        assert_eq!(s.materials[0].medium, None);
        assert!(s.warnings.iter().any(|w| w.contains("thicknessFactor > 0")), "{:?}", s.warnings);
    }
    // No extinction (attenuationDistance absent: infinite): a clear interior, no medium.
    let clear = json!({"thicknessFactor": 1, "attenuationColor": [0.5, 0.5, 0.5]});
    assert_eq!(load(wax(clear, json!({"multiscatterColor": [0.5, 0.5, 0.5]}))).unwrap().materials[0].medium, None);
    // The texture is warned about (the factor is used), unknown keys too.
    let s = load(wax(
        volume(),
        json!({"multiscatterColor": [0.9, 0.5, 0.0], "scatterAnisotropy": 0.3, "multiscatterColorTexture": {"index": 0}, "scatterAlbedo": [1, 1, 1]}),
    ))
    .unwrap();
    assert_eq!(s.materials[0].medium, Some(m));
    assert!(s.warnings.iter().any(|w| w.contains("multiscatterColorTexture is not supported")), "{:?}", s.warnings);
    assert!(s.warnings.iter().any(|w| w.contains("unknown key 'scatterAlbedo'")), "{:?}", s.warnings);
}

#[test]
fn bad_volume_scatter_values_are_errors_naming_the_file_and_material() {
    for (scatter, needle) in [
        (json!({"multiscatterColor": [1.2, 0, 0]}), "[0, 1]"),
        (json!({"multiscatterColor": [0.5, -0.1, 0]}), "[0, 1]"),
        (json!({"multiscatterColorFactor": [0.5, 0.5]}), "3 numbers"),
        (json!({"multiscatterColor": "red"}), "3 numbers"),
        (json!({"multiscatterColor": [0.5, 0.5, 0.5], "multiscatterColorFactor": [0.5, 0.5, 0.6]}), "differ"),
        (json!({"scatterAnisotropy": 1.0}), "(-1, 1)"),
        (json!({"scatterAnisotropy": -1.5}), "(-1, 1)"),
        (json!({"scatterAnisotropy": "forward"}), "must be a number"),
        (json!([0.5, 0.5, 0.5]), "must be an object"),
    ] {
        let err = load(wax(volume(), scatter.clone())).err().unwrap_or_else(|| panic!("{scatter} loaded")).to_string();
        assert!(
            err.contains("wax.gltf")
                && err.contains("material 'wax'")
                && err.contains("KHR_materials_volume_scatter")
                && err.contains(needle),
            "{scatter}: {err}"
        );
    }
}

/// The fog sphere of cornell_fog.gltf with its material's medium given by `edit`.
fn cornell_fog_with(edit: impl Fn(&mut Value)) -> Scene {
    let path = common::repo_root().join("assets/media/cornell_fog.gltf");
    let mut doc: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let fog = doc["materials"].as_array().unwrap().iter().position(|m| m["name"] == "fog").unwrap();
    edit(&mut doc["materials"][fog]);
    let used = doc["extensionsUsed"].as_array_mut().unwrap();
    used.extend([json!("KHR_materials_volume"), json!("KHR_materials_volume_scatter")]);
    load_gltf_bytes(&serde_json::to_vec(&doc).unwrap(), "cornell_fog_edited.gltf", None, &Default::default()).unwrap()
}

#[test]
fn a_volume_scatter_sphere_renders_as_its_extras_medium_equivalent() {
    // The extension's parameters for cornell_fog's medium (sigma_a (0.3, 0.6, 1), sigma_s 3, HG 0.7):
    // attenuationColor exp(-sigma_t) at distance 1, multiscatterColor = van de Hulst's rho_ms of
    // rho_ss = sigma_s / sigma_t. The loaded medium is that one to the mapping's round-trip precision,
    // so assets/media/refs/cornell_fog (tests/media_reference.rs) is its reference as well.
    let (sigma_a, sigma_s) = (Vec3::new(0.3, 0.6, 1.0), Vec3::splat(3.0));
    let sigma_t = sigma_a + sigma_s;
    let rho_ms = (sigma_s / sigma_t).to_array().map(multiscatter_albedo);
    let c = sigma_t.to_array().map(|t| (-t).exp());
    let scattering = cornell_fog_with(|m| {
        m.as_object_mut().unwrap().remove("extras");
        let ext = m["extensions"].as_object_mut().unwrap();
        ext.insert(
            "KHR_materials_volume".into(),
            json!({"thicknessFactor": 1, "attenuationColor": c, "attenuationDistance": 1}),
        );
        ext.insert(
            "KHR_materials_volume_scatter".into(),
            json!({"multiscatterColor": rho_ms, "scatterAnisotropy": 0.7}),
        );
    });
    let fog = scattering.materials.iter().position(|m| m.name == "fog").unwrap();
    let m = scattering.materials[fog].medium.expect("the extension's medium");
    // Round trip 2e-5 in rho_ms, amplified by d rho_ss / d rho_ms (< 1 here) and relative to
    // sigma_a = sigma_t (1 - rho_ss) >= 0.075 sigma_t: within 5e-4 relative.
    assert!(close(m.sigma_s, sigma_s, 5e-4) && close(m.sigma_a, sigma_a, 5e-4), "{m:?}");
    assert_eq!(m.phase, Phase::HenyeyGreenstein(0.7));

    // The same sphere with extras.medium holding exactly the loaded f32 coefficients (Rust prints the
    // shortest string that parses back to the same f32).
    let f = |v: Vec3| {
        json!([
            v.x.to_string().parse::<f64>().unwrap(),
            v.y.to_string().parse::<f64>().unwrap(),
            v.z.to_string().parse::<f64>().unwrap()
        ])
    };
    let explicit = cornell_fog_with(|mm| {
        mm["extras"] =
            json!({"medium": {"sigma_a": f(m.sigma_a), "sigma_s": f(m.sigma_s), "phase": {"type": "hg", "g": 0.7}}});
    });
    assert_eq!(explicit.materials[fog].medium, Some(m));

    let ctx = common::validated_context();
    let settings = RenderSettings {
        width: 32,
        height: 32,
        spp: 8,
        max_depth: 100,
        strategy: Strategy::Mis,
        seed: 5,
        ..Default::default()
    };
    let a = render_scene(&ctx, &scattering, &settings).unwrap();
    let b = render_scene(&ctx, &explicit, &settings).unwrap();
    assert_eq!(a.counters.nonfinite_samples + a.counters.media_capped + a.counters.traversal_capped, 0);
    let differing =
        a.image.pixels.iter().zip(&b.image.pixels).filter(|(p, q)| p.map(f32::to_bits) != q.map(f32::to_bits)).count();
    assert_eq!(differing, 0, "pixels differ between the extension's sphere and its extras.medium equivalent");
    // And the fog is in the picture: the same scene without the medium differs.
    let clear = cornell_fog_with(|mm| {
        mm.as_object_mut().unwrap().remove("extras");
    });
    let c = render_scene(&ctx, &clear, &settings).unwrap();
    assert!(a.image.pixels.iter().zip(&c.image.pixels).any(|(p, q)| p != q));
    common::assert_no_validation_messages(&ctx);
}
