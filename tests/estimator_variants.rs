//! Every unbiased estimator variant that `converge` offers (Russian roulette off / constant /
//! throughput-driven, roulette start depth, BSDF sampling only) converges to the same image: the
//! Mitsuba reference, box-downsampled from 256x256 to 32x32 (exact for a box pixel filter).
//!
//! Tolerance per channel: |image mean - reference mean| < 5 standard errors, the standard error of the
//! image mean being sqrt(sum of the per-pixel variance of the mean) / pixels, from the variance layer
//! of the same render (the reference's own error, ~4e-6, is negligible next to it, and so is its
//! half-float rounding, <= 4.9e-4 relative: checked against the standard error below).

mod common;

use ashlight::converge::VARIANTS;
use ashlight::integrator::{render_scene, RenderSettings, Sampler, Strategy};
use ashlight::scene::{default_scene, LoadOptions};

#[test]
fn unbiased_variants_agree_with_the_reference_mean() {
    let reference = common::cornell_reference();
    // Half floats: the downsampled mean is off by at most this relative amount (printed against se).
    let (rounding, _) = common::half_float_rounding_bound(&reference);
    let reference = common::downsample(&reference, 8);
    let ref_mean = reference.mean();
    let ctx = common::validated_context();
    let scene = default_scene(&LoadOptions::default()).unwrap();
    for v in VARIANTS.iter().filter(|v| v.bias.is_none()) {
        let mut s = RenderSettings {
            width: 32,
            height: 32,
            aov: true,
            seed: 11,
            sampler: Sampler::Independent,
            ..Default::default()
        };
        (v.apply)(&mut s);
        // BSDF-only sampling finds the small light rarely: give it more samples.
        s.spp = if s.strategy == Strategy::Bsdf { 2048 } else { 256 };
        let r = render_scene(&ctx, &scene, &s).unwrap();
        assert_eq!(r.counters.nonfinite_samples, 0, "{}", v.name);
        let aov = r.aov.unwrap();
        let mean = r.image.mean();
        let n = r.image.pixels.len() as f64;
        for c in 0..3 {
            let se = aov.variance.iter().map(|p| p[c] as f64).sum::<f64>().sqrt() / n;
            let z = (mean[c] - ref_mean[c]) / se;
            eprintln!(
                "{:<13} channel {c}: mean {:.5} reference {:.5} z {z:+.2} (se {se:.1e})",
                v.name, mean[c], ref_mean[c]
            );
            // The reference's half-float rounding, at worst, moves z by this much.
            assert!(rounding * ref_mean[c] < 0.2 * se, "reference precision {rounding} is not << se {se}");
            assert!(z.abs() < 5.0, "{}: channel {c} is {z:.2} standard errors from the reference", v.name);
        }
    }
    common::assert_no_validation_messages(&ctx);
}
