//! Reference suites described by a manifest.json (assets/stability, assets/specular): render each
//! scene as the manifest says and compare its image mean with the expected one (its own Mitsuba
//! reference, another scene's, or an analytic image) within 5 standard errors, after checking that no
//! sample was non-finite and no ray hit a loop cap.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::Path;

use ashlight::integrator::{render_scene, RenderSettings, Sampler};
use ashlight::output::Image;
use ashlight::scene::{load_gltf, LoadOptions};
use glam::Vec3;
use serde::Deserialize;

#[derive(Deserialize)]
pub struct Manifest {
    pub scenes: BTreeMap<String, Entry>,
}

#[derive(Deserialize, Clone)]
pub struct Entry {
    pub file: String,
    pub ashlight_args: Vec<String>,
    reference: String,
    reference_var: String,
    compare_to: String,
    #[serde(default)]
    hot_pixels: Vec<HotPixel>,
    analytic: Option<Analytic>,
}

#[derive(Deserialize, Clone)]
struct HotPixel {
    x: u32,
    y: u32,
}

#[derive(Deserialize, Clone)]
struct Analytic {
    sky: f32,
    plane: f32,
    horizon_row: u32,
    horizon_row_value: f32,
}

pub fn manifest(dir: &Path) -> Manifest {
    serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap()
}

pub fn settings_from_args(args: &[String], spp: u32) -> RenderSettings {
    let mut s = RenderSettings { spp, aov: true, seed: 1, sampler: Sampler::Independent, ..Default::default() };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let v = it.next().unwrap_or_else(|| panic!("{a} needs a value"));
        match a.as_str() {
            "--res" => {
                let (w, h) = v.split_once('x').unwrap();
                (s.width, s.height) = (w.parse().unwrap(), h.parse().unwrap());
            }
            "--max-depth" => s.max_depth = v.parse().unwrap(),
            "--rr-depth" => s.rr_depth = v.parse().unwrap(),
            "--background" => {
                let c: Vec<f32> = v.split(',').map(|x| x.parse().unwrap()).collect();
                s.background = Vec3::new(c[0], c[1], c[2]);
            }
            "--light-sampler" => {
                s.light_sampler = match v.as_str() {
                    "power" => ashlight::integrator::LightSampler::Power,
                    "bvh" => ashlight::integrator::LightSampler::Bvh,
                    "auto" => ashlight::integrator::LightSampler::Auto,
                    other => panic!("--light-sampler {other}"),
                }
            }
            other => panic!("manifest argument {other} is not understood by the test"),
        }
    }
    s
}

/// Mean and standard error of the mean over the pixels not in `skip`, per channel.
fn masked_mean(img: &Image, var: Option<&[[f32; 3]]>, skip: &[usize]) -> ([f64; 3], [f64; 3]) {
    let mut mean = [0.0f64; 3];
    let mut v = [0.0f64; 3];
    let mut n = 0.0;
    for i in 0..img.pixels.len() {
        if skip.contains(&i) {
            continue;
        }
        n += 1.0;
        for c in 0..3 {
            mean[c] += img.pixels[i][c] as f64;
            if let Some(var) = var {
                v[c] += var[i][c] as f64;
            }
        }
    }
    (mean.map(|m| m / n), v.map(|x| x.sqrt() / n))
}

pub fn check(dir: &Path, scene_key: &str, spp: u32) {
    let m = manifest(dir);
    let e = m.scenes.get(scene_key).unwrap_or_else(|| panic!("{scene_key} not in the manifest")).clone();
    let scene = load_gltf(&dir.join(&e.file), &LoadOptions::default()).unwrap();
    let settings = settings_from_args(&e.ashlight_args, spp);
    let ctx = super::validated_context();
    let r = render_scene(&ctx, &scene, &settings).unwrap();
    assert_eq!(r.counters.nonfinite_samples, 0, "{scene_key}: non-finite samples");
    assert_eq!(r.counters.traversal_capped, 0, "{scene_key}: rays cut by the traversal caps");
    let aov = r.aov.unwrap();
    let skip: Vec<usize> = e.hot_pixels.iter().map(|h| (h.y * settings.width + h.x) as usize).collect();
    let (mean, se) = masked_mean(&r.image, Some(&aov.variance), &skip);

    let (expected, se_ref, source) = if e.compare_to == "analytic" {
        let a = e.analytic.as_ref().expect("analytic values");
        let mut img = r.image.clone();
        for y in 0..settings.height {
            let v = match y.cmp(&a.horizon_row) {
                std::cmp::Ordering::Less => a.sky,
                std::cmp::Ordering::Equal => a.horizon_row_value,
                std::cmp::Ordering::Greater => a.plane,
            };
            for x in 0..settings.width {
                img.pixels[(y * settings.width + x) as usize] = [v; 3];
            }
        }
        let (m, _) = masked_mean(&img, None, &skip);
        (m, [0.0; 3], "the analytic image".to_string())
    } else {
        let other = if e.compare_to == "self" { e.clone() } else { m.scenes[&e.compare_to].clone() };
        let reference = Image::read_exr(&dir.join(&other.reference)).unwrap();
        let ref_var = Image::read_exr(&dir.join(&other.reference_var)).unwrap();
        assert_eq!((reference.width, reference.height), (settings.width, settings.height));
        let (m, s) = masked_mean(&reference, Some(&ref_var.pixels), &skip);
        (m, s, format!("the Mitsuba reference of {}", other.file))
    };
    for c in 0..3 {
        let sigma = (se[c] * se[c] + se_ref[c] * se_ref[c]).sqrt();
        let z = (mean[c] - expected[c]) / sigma;
        eprintln!(
            "{scene_key} channel {c}: mean {:.6} vs {:.6} ({source}), se {:.2e} (ours) {:.2e} (reference), z {z:+.2}",
            mean[c], expected[c], se[c], se_ref[c]
        );
        assert!(z.abs() < 5.0, "{scene_key} channel {c}: {z:.2} standard errors from {source}");
    }
    super::assert_no_validation_messages(&ctx);
}
