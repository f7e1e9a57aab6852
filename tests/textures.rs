//! baseColor textures end to end (glTF image, sampler, KHR_texture_transform, sRGB decoding), on a
//! scene with an exact answer: a Lambertian quad filling the film under a uniform background of
//! radiance 1, path length 2, rendered with BSDF sampling alone (`--strategy bsdf`: the background is
//! also found by light sampling since it became a constant environment, which would add noise). Every
//! BSDF-sampled ray escapes to the background and cosine sampling's
//! weight is the albedo, so each sample's value is exactly the (linear) texture colour where it hits:
//! with NEAREST filtering, every pixel inside one texel's region equals that texel, decoded from sRGB.

mod common;

use ashlight::integrator::{render_scene, RenderSettings, Sampler};
use ashlight::scene::{load_gltf, LoadOptions};
use base64::Engine;
use glam::Vec3;
use serde_json::json;

const TEXELS: [[u8; 4]; 4] = [[255, 0, 0, 255], [0, 128, 0, 255], [0, 0, 64, 255], [200, 200, 30, 255]];

fn srgb_to_linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// A glTF file: the quad [-1,1]^2 at z = 0 facing +z, uv (0,0) at its top-left, a 2x2 PNG texture.
fn textured_quad(dir: &std::path::Path, mag_filter: u32, transform: Option<serde_json::Value>) -> std::path::PathBuf {
    textured_quad_with(dir, mag_filter, transform, TEXELS, "baseColor")
}

/// The same quad with `texels` in the material slot `slot`: "baseColor", "emissive" (black base,
/// emissiveFactor 1) or "metallicRoughness" (base colour 0.5).
fn textured_quad_with(
    dir: &std::path::Path,
    mag_filter: u32,
    transform: Option<serde_json::Value>,
    texels: [[u8; 4]; 4],
    slot: &str,
) -> std::path::PathBuf {
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, 2, 2);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().unwrap();
        w.write_image_data(&texels.concat()).unwrap();
    }
    let positions: [f32; 12] = [-1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, -1.0, 0.0, -1.0, -1.0, 0.0];
    let uvs: [f32; 8] = [0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0];
    let indices: [u16; 6] = [0, 3, 2, 0, 2, 1]; // counter-clockwise seen from +z
    let mut bin: Vec<u8> = bytemuck::cast_slice(&positions).to_vec();
    bin.extend_from_slice(bytemuck::cast_slice(&uvs));
    bin.extend_from_slice(bytemuck::cast_slice(&indices));
    let b64 = |b: &[u8]| base64::engine::general_purpose::STANDARD.encode(b);
    let mut texture_info = json!({"index": 0});
    if let Some(t) = transform {
        texture_info["extensions"] = json!({"KHR_texture_transform": t});
    }
    // yfov so that the quad exactly fills a square film from z = 3.
    let yfov = 2.0 * (1.0f64 / 3.0).atan();
    let doc = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_texture_transform", "KHR_materials_specular"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0}, {"camera": 0, "translation": [0.0, 0.0, 3.0]}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": yfov, "znear": 0.01}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0}]}],
        // Every non-metal without glTF's dielectric specular layer (specularFactor 0): Lambertian,
        // so the expected values are the texels themselves.
        "materials": [with_lambertian_base(match slot {
            "baseColor" => json!({"pbrMetallicRoughness": {"baseColorTexture": texture_info, "metallicFactor": 0.0, "roughnessFactor": 1.0}}),
            "emissive" => json!({"emissiveTexture": texture_info, "emissiveFactor": [1.0, 1.0, 1.0],
                                 "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}}),
            "normal" => json!({"normalTexture": texture_info, "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1.0],
                                                                                     "metallicFactor": 0.0, "roughnessFactor": 1.0}}),
            _ => json!({"pbrMetallicRoughness": {"metallicRoughnessTexture": texture_info, "baseColorFactor": [0.5, 0.5, 0.5, 1.0],
                                                 "metallicFactor": 1.0, "roughnessFactor": 1.0}}),
        })],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": mag_filter, "minFilter": 9728, "wrapS": 10497, "wrapT": 10497}],
        "images": [{"uri": format!("data:image/png;base64,{}", b64(&png_bytes))}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1.0, -1.0, 0.0], "max": [1.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 32},
            {"buffer": 0, "byteOffset": 80, "byteLength": 12}
        ],
        "buffers": [{"byteLength": bin.len(), "uri": format!("data:application/octet-stream;base64,{}", b64(&bin))}]
    });
    let path = dir.join(format!("quad-{slot}-{mag_filter}-{}.gltf", doc.to_string().len()));
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    path
}

fn with_lambertian_base(mut material: serde_json::Value) -> serde_json::Value {
    material["extensions"] = json!({"KHR_materials_specular": {"specularFactor": 0.0}});
    material
}

fn render(path: &std::path::Path, spp: u32) -> ashlight::output::Image {
    render_with(
        path,
        RenderSettings {
            width: 16,
            height: 16,
            spp,
            max_depth: 2,
            background: Vec3::ONE,
            strategy: ashlight::integrator::Strategy::Bsdf,
            ..Default::default()
        },
    )
}

fn render_with(path: &std::path::Path, s: RenderSettings) -> ashlight::output::Image {
    let scene = load_gltf(path, &LoadOptions::default()).unwrap();
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let ctx = common::validated_context();
    let r = render_scene(&ctx, &scene, &s).unwrap();
    common::assert_no_validation_messages(&ctx);
    r.image
}

/// The texel (tx, ty) pixel (x, y) of the 16x16 film lies in, with the uv offset given in texels.
fn expected(x: u32, y: u32, shift: u32) -> [f32; 3] {
    let (tx, ty) = (((x / 8) + shift) % 2, y / 8);
    let t = TEXELS[(ty * 2 + tx) as usize];
    [srgb_to_linear(t[0]), srgb_to_linear(t[1]), srgb_to_linear(t[2])]
}

#[test]
fn nearest_texels_are_reproduced_exactly_and_transforms_apply() {
    let dir = common::temp_dir("textures");
    for (transform, shift) in [(None, 0), (Some(json!({"offset": [0.5, 0.0]})), 1)] {
        let img = render(&textured_quad(&dir, 9728, transform), 8);
        for y in 0..16 {
            for x in 0..16 {
                let (got, want) = (img.pixels[(y * 16 + x) as usize], expected(x, y, shift));
                for c in 0..3 {
                    assert!((got[c] - want[c]).abs() < 1e-5, "pixel ({x},{y}) shift {shift}: {got:?} vs {want:?}");
                }
            }
        }
    }
}

/// Bilinear lookup with repeat wrapping, texel centres at half-integers (as the GLSL).
fn bilinear(u: f32, v: f32, c: usize) -> f32 {
    let texel = |x: i32, y: i32| srgb_to_linear(TEXELS[(y.rem_euclid(2) * 2 + x.rem_euclid(2)) as usize][c]);
    let (px, py) = (u * 2.0 - 0.5, v * 2.0 - 0.5);
    let (x, y) = (px.floor() as i32, py.floor() as i32);
    let (fx, fy) = (px - px.floor(), py - py.floor());
    let top = texel(x, y) * (1.0 - fx) + texel(x + 1, y) * fx;
    let bottom = texel(x, y + 1) * (1.0 - fx) + texel(x + 1, y + 1) * fx;
    top * (1.0 - fy) + bottom * fy
}

/// LINEAR filtering: each pixel is the average of the bilinear texture over its footprint (computed
/// here on a 32x32 grid per pixel). The render estimates it with 128 jittered samples: across one pixel
/// (1/8 of a texel) the texture changes by at most ~0.125 per axis, so a sample's standard deviation
/// is below 0.05 and the pixel's below 0.0045; 0.03 is over 6 of those for the worst of 768
/// pixel-channels. NEAREST filtering would differ by up to 0.5 at texel edges.
#[test]
fn bilinear_filtering_averages_the_interpolated_texture() {
    let dir = common::temp_dir("textures-linear");
    let img = render(&textured_quad(&dir, 9729, None), 128);
    let mut worst = 0.0f32;
    for y in 0..16u32 {
        for x in 0..16u32 {
            for c in 0..3 {
                let mut avg = 0.0;
                for j in 0..32 {
                    for i in 0..32 {
                        let u = (x as f32 + (i as f32 + 0.5) / 32.0) / 16.0;
                        let v = (y as f32 + (j as f32 + 0.5) / 32.0) / 16.0;
                        avg += bilinear(u, v, c) / 1024.0;
                    }
                }
                worst = worst.max((img.pixels[(y * 16 + x) as usize][c] - avg).abs());
            }
        }
    }
    eprintln!("bilinear: worst pixel difference {worst:.4}");
    assert!(worst < 0.03, "bilinear filtering differs from the expected footprint average by {worst}");
}

/// emissiveTexture: the quad seen directly (path length 1, black background) shows emissiveFactor
/// times the sRGB-decoded texel, exactly.
#[test]
fn emissive_texture_is_seen_directly() {
    let dir = common::temp_dir("textures-emissive");
    let path = textured_quad_with(&dir, 9728, None, TEXELS, "emissive");
    let img = render_with(&path, RenderSettings { width: 16, height: 16, spp: 4, max_depth: 1, ..Default::default() });
    for y in 0..16 {
        for x in 0..16 {
            let (got, want) = (img.pixels[(y * 16 + x) as usize], expected(x, y, 0));
            for c in 0..3 {
                assert!((got[c] - want[c]).abs() < 1e-5, "pixel ({x},{y}): {got:?} vs {want:?}");
            }
        }
    }
}

/// metallicRoughnessTexture: blue scales metallic, green roughness (linear, no sRGB decoding). Left
/// texels metal (blue 255) at roughness 1, right texels dielectric (blue 0): under the uniform sky the
/// right half is the Lambertian albedo 0.5 exactly, the left half a rough GGX conductor with F0 0.5,
/// whose single-scattering albedo at alpha 1 is about 0.31 near normal incidence, so about 0.5 x 0.31.
#[test]
fn metallic_roughness_texture_switches_the_lobe() {
    let dir = common::temp_dir("textures-mr");
    let texels = [[0, 255, 255, 255], [0, 255, 0, 255], [0, 255, 255, 255], [0, 255, 0, 255]];
    let path = textured_quad_with(&dir, 9728, None, texels, "metallicRoughness");
    let img = render(&path, 64);
    let (mut left, mut n_left) = (0.0f64, 0.0);
    for y in 0..16u32 {
        for x in 0..16u32 {
            let p = img.pixels[(y * 16 + x) as usize];
            if x >= 8 {
                assert!((p[0] - 0.5).abs() < 1e-5, "dielectric half ({x},{y}): {p:?}");
            } else {
                left += p[0] as f64;
                n_left += 1.0;
            }
        }
    }
    let left = left / n_left;
    eprintln!("metal half: mean {left:.4}");
    assert!(left > 0.1 && left < 0.25, "metal half {left} is not a rough conductor's");
}

/// Light sampling reads the emissive texture at the sampled point: a floor lit by a textured emitter
/// gets the same image mean from light sampling and from BSDF sampling (which reads the texture where
/// its rays hit), within 5 combined standard errors from the variance layers.
#[test]
fn light_sampling_uses_the_emissive_texture() {
    use ashlight::integrator::Strategy;
    use ashlight::scene::{Material, PerspectiveCamera, Scene, Texture, TextureRef, Triangle};
    use glam::Vec2;
    let quad = |y: f32, s: f32, up: bool, material: u32| {
        let c = [Vec3::new(-s, y, -s), Vec3::new(s, y, -s), Vec3::new(s, y, s), Vec3::new(-s, y, s)];
        let uv = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 1.0)];
        let (a, b) = if up { ([0, 2, 1], [0, 3, 2]) } else { ([0, 1, 2], [0, 2, 3]) };
        [a, b].map(|t| (Triangle { p: t.map(|i| c[i]), n: None, material }, t.map(|i| uv[i])))
    };
    let mut triangles = Vec::new();
    let mut uvs = Vec::new();
    for (t, uv) in quad(0.0, 2.0, true, 0).into_iter().chain(quad(1.0, 0.6, false, 1)) {
        triangles.push(t);
        uvs.push(uv);
    }
    let floor = Material::lambertian("floor", Vec3::splat(0.8));
    let light = Material {
        name: "light".into(),
        base_color: Vec3::ZERO,
        emission: Vec3::splat(4.0),
        emissive_texture: Some(TextureRef { texture: 0, transform: TextureRef::IDENTITY }),
        ..floor.clone()
    };
    let scene = Scene {
        name: "textured emitter".into(),
        triangles,
        materials: vec![floor, light],
        camera: Some(PerspectiveCamera::look_at(Vec3::new(0.0, 2.5, 3.5), Vec3::ZERO, Vec3::Y, 0.9, "test".into())),
        warnings: vec![],
        uvs,
        tangents: vec![],
        lights: vec![],
        textures: vec![Texture {
            name: "t".into(),
            width: 2,
            height: 2,
            texels: TEXELS.to_vec(),
            srgb: true,
            wrap: [1, 1],
            nearest: true,
        }],
        bounds_min: Vec3::new(-2.0, 0.0, -2.0),
        bounds_max: Vec3::new(2.0, 1.0, 2.0),
        density_grids: vec![],
    };
    let ctx = common::validated_context();
    let stats: Vec<([f64; 3], [f64; 3])> = [Strategy::Light, Strategy::Bsdf]
        .into_iter()
        .map(|strategy| {
            let s = RenderSettings {
                width: 32,
                height: 32,
                spp: 256,
                max_depth: 2,
                strategy,
                aov: true,
                sampler: Sampler::Independent, // the variance layer assumes independent samples
                ..Default::default()
            };
            let r = render_scene(&ctx, &scene, &s).unwrap();
            let n = r.image.pixels.len() as f64;
            let var = &r.aov.unwrap().variance;
            (r.image.mean(), [0, 1, 2].map(|c| var.iter().map(|p| p[c] as f64).sum::<f64>().sqrt() / n))
        })
        .collect();
    for c in 0..3 {
        let z = (stats[0].0[c] - stats[1].0[c]) / (stats[0].1[c].powi(2) + stats[1].1[c].powi(2)).sqrt();
        eprintln!("channel {c}: light {:.5} bsdf {:.5} z {z:+.2}", stats[0].0[c], stats[1].0[c]);
        assert!(z.abs() < 5.0, "light and BSDF sampling disagree on a textured emitter: z = {z}");
    }
    common::assert_no_validation_messages(&ctx);
}

/// normalTexture: a constant tangent-space normal tilted by theta from the surface normal, on the
/// Lambertian quad (albedo 0.5) under the uniform sky. Cosine sampling about the tilted normal sends
/// the fraction (1 - cos theta) / 2 of its directions below the geometric surface, where they carry
/// nothing, so the image is 0.5 (1 + cos theta) / 2 (the lune of two hemispheres), whatever the tilt's
/// direction; theta from the 8-bit texel as decoded. Tolerance: 5 standard errors of the image mean
/// (from the pixel spread). Without the normal map it would be 0.5.
#[test]
fn normal_map_tilts_the_shading_normal() {
    let dir = common::temp_dir("textures-normal");
    let texel = [238u8, 128, 191, 255]; // tilt of about 60 degrees towards +tangent
    let path = textured_quad_with(&dir, 9728, None, [texel; 4], "normal");
    let img = render(&path, 64);
    let c = texel.map(|v| v as f64 / 255.0 * 2.0 - 1.0);
    let cos_theta = c[2] / (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let expected = 0.5 * (1.0 + cos_theta) / 2.0;
    let (mean, se) = common::mean_and_standard_error(&img);
    eprintln!("normal map: mean {:.5} expected {expected:.5} (cos theta {cos_theta:.4}, se {:.1e})", mean[0], se[0]);
    assert!((mean[0] - expected).abs() < 5.0 * se[0] + 1e-6, "normal-mapped quad {} vs {expected}", mean[0]);
}

/// TANGENT attributes are used as authored (not regenerated): the normal-mapped quad with a TANGENT of
/// (0, 1, 0, -1) on every vertex, under a node that mirrors x. The loader must return that tangent
/// transformed as a direction (y unchanged by the mirror) with the bitangent sign flipped by the
/// mirroring transform (-1 -> +1), where MikkTSpace would have produced the uv direction (+-1, 0, 0).
#[test]
fn authored_tangents_are_read_and_transformed() {
    let dir = common::temp_dir("textures-tangent");
    let path = textured_quad_with(&dir, 9728, None, [[128, 128, 255, 255]; 4], "normal");
    let mut doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let tangents: [f32; 16] = [0.0, 1.0, 0.0, -1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 1.0, 0.0, -1.0];
    let b64 = base64::engine::general_purpose::STANDARD.encode(bytemuck::cast_slice(&tangents));
    doc["buffers"]
        .as_array_mut()
        .unwrap()
        .push(json!({"byteLength": 64, "uri": format!("data:application/octet-stream;base64,{b64}")}));
    doc["bufferViews"].as_array_mut().unwrap().push(json!({"buffer": 1, "byteOffset": 0, "byteLength": 64}));
    doc["accessors"]
        .as_array_mut()
        .unwrap()
        .push(json!({"bufferView": 3, "componentType": 5126, "count": 4, "type": "VEC4"}));
    doc["meshes"][0]["primitives"][0]["attributes"]["TANGENT"] = json!(3);
    doc["nodes"][0]["scale"] = json!([-1.0, 1.0, 1.0]);
    let tpath = dir.join("quad-tangent.gltf");
    std::fs::write(&tpath, serde_json::to_vec(&doc).unwrap()).unwrap();
    let scene = load_gltf(&tpath, &LoadOptions::default()).unwrap();
    assert_eq!(scene.tangents.len(), 2);
    for t in scene.tangents.iter().flatten() {
        assert!((t.truncate() - Vec3::Y).length() < 1e-6 && t.w == 1.0, "tangent {t:?} is not the authored one");
    }
    // Without the attribute the same quad gets MikkTSpace tangents along the mirrored u axis.
    let generated = load_gltf(&path, &LoadOptions::default()).unwrap();
    for t in generated.tangents.iter().flatten() {
        assert!((t.truncate().abs() - Vec3::X).length() < 1e-5, "MikkTSpace tangent {t:?}");
    }
}
