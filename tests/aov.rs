//! Auxiliary layers (`aov`): the per-bounce layers sum to the beauty image; the variance layer (from
//! per-sample second moments) predicts the spread of independent renders; the EXR carries the layers
//! under their EXR names.

mod common;

use ashlight::integrator::{render_scene, RenderSettings, Sampler};
use ashlight::output::{AovImages, Image};
use ashlight::scene::{default_scene, LoadOptions};

#[test]
fn bounce_layers_sum_to_beauty_and_exr_has_named_layers() {
    let ctx = common::validated_context();
    let scene = default_scene(&LoadOptions::default()).unwrap();
    let settings = RenderSettings { width: 40, height: 40, spp: 16, aov: true, ..Default::default() };
    let r = render_scene(&ctx, &scene, &settings).unwrap();
    let aov = r.aov.as_ref().unwrap();
    assert_eq!(aov.bounce.len(), 5);
    // The same finite samples, summed per layer then added: float rounding only (relative 1e-5).
    let mut worst = 0.0f32;
    for (i, b) in r.image.pixels.iter().enumerate() {
        for c in 0..3 {
            let sum: f32 = aov.bounce.iter().map(|l| l[i][c]).sum();
            worst = worst.max((sum - b[c]).abs() / b[c].abs().max(1e-4));
        }
    }
    eprintln!("layers vs beauty: worst relative difference {worst:.2e}");
    assert!(worst < 1e-5, "bounce layers do not sum to the beauty image ({worst})");
    // Every layer contributes in the Cornell box (light seen directly, direct, and 2, 3, 4+ bounces).
    for (name, l) in AovImages::BOUNCE_LAYERS.iter().zip(&aov.bounce) {
        assert!(l.iter().any(|p| p[0] > 0.0), "{name} is empty");
    }
    // First-hit data: every camera ray of the closed-ish box hits something in the central pixels.
    let centre = (20 * 40 + 20) as usize;
    assert!(aov.depth[centre] > 3.0 && aov.depth[centre] < 5.5, "depth {}", aov.depth[centre]);
    assert!((glam::Vec3::from(aov.normal[centre]).length() - 1.0).abs() < 1e-4);

    let dir = common::temp_dir("aov");
    let path = dir.join("aov.exr");
    r.image.write_exr_with_layers(&path, &aov.channels()).unwrap();
    let channels = Image::read_exr_channels(&path).unwrap();
    for name in ["R", "G", "B", "bounce0.R", "bounce1.G", "bounce4+.B", "albedo.R", "normal.Z", "depth.Z", "variance.R"]
    {
        assert!(channels.contains_key(name), "EXR lacks channel {name}: {:?}", channels.keys().collect::<Vec<_>>());
    }
    assert_eq!(channels["bounce1.R"], aov.bounce[1].iter().map(|p| p[0]).collect::<Vec<_>>());
    common::assert_no_validation_messages(&ctx);
}

/// The variance layer estimates Var[pixel mean]. Over K = 16 renders with different seeds, the sample
/// variance of each pixel's value estimates the same quantity; we compare their image-wide averages.
/// Scene: the furnace sphere (tests/furnace.rs) at max depth 24, where sample values are bounded
/// (the NEE geometry term is nearly constant inside a sphere and roulette keeps beta near 1), so both
/// estimates are well behaved. (On the Cornell box the light's 1/r^2 tails make the ratio swing by
/// +-30% between seed sets, a property of the scene, not of the layer.)
/// Noise of the ratio: 1024 independent pixels; the observed per-pixel variance has 15 degrees of
/// freedom (relative sd sqrt(2/15) = 0.37, averaged: 1.1%), the predicted one 16 x 7 = 112 (0.4%), so
/// the ratio's sd is about 1.2%: the bound |ratio - 1| < 0.06 is 5 sd. Wrong formulas fail it: without
/// the 1/n the ratio is n = 8; with n instead of n - 1 in s^2 it is 7/8.
#[test]
fn variance_layer_predicts_the_spread_of_independent_renders() {
    let ctx = common::validated_context();
    let scene = common::furnace_scene();
    let (k, spp) = (16u32, 8u32);
    let base = RenderSettings {
        width: 32,
        height: 32,
        spp,
        max_depth: 24,
        aov: true,
        sampler: Sampler::Independent,
        ..Default::default()
    };
    let renders: Vec<_> = (0..k)
        .map(|s| render_scene(&ctx, &scene, &RenderSettings { seed: 100 + s, ..base.clone() }).unwrap())
        .collect();
    let n = renders[0].image.pixels.len();
    let (mut predicted, mut observed) = (0.0f64, 0.0f64);
    for i in 0..n {
        let c = 0; // the furnace is grey: the three channels are the same numbers
        let values: Vec<f64> = renders.iter().map(|r| r.image.pixels[i][c] as f64).collect();
        let mean = values.iter().sum::<f64>() / k as f64;
        observed += values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (k - 1) as f64;
        predicted += renders.iter().map(|r| r.aov.as_ref().unwrap().variance[i][c] as f64).sum::<f64>() / k as f64;
    }
    let ratio = predicted / observed;
    eprintln!("variance layer / observed spread over {k} seeds: {ratio:.4}");
    assert!((ratio - 1.0).abs() < 0.06, "variance layer mispredicts the spread: ratio {ratio}");
    common::assert_no_validation_messages(&ctx);
}
