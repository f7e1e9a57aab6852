//! The default scene against the 32768-spp Mitsuba 3 reference (`assets/cornell/ref_cornell_256.exr`,
//! half floats), rendered with the reference's conventions (256x256, box filter, max_depth 8, rr_depth 5).
//!
//! Tolerances:
//! Both samplers are checked: independent numbers and the default Sobol' sampler.
//! - image-mean bias per channel within 1% of the reference mean (the bound), and within 5
//!   standard errors of the image mean (from the spread of the per-pixel differences: pixels are
//!   independent estimates under both samplers) plus the reference's half-float rounding (below). At 64
//!   spp the standard error is about 0.05% (printed).
//! - Sobol': relMSE below 0.7x Mitsuba's independent-sampling 0.00426 (measured 0.52x).
//! - relMSE at 64 spp within 1.25x of what Mitsuba 3 reaches with the same spp (0.00426, reference
//!   README). relMSE's run-to-run spread at 64 spp is about 2% (Mitsuba: 0.00423..0.00426 over
//!   variants), far inside the 25% margin, which leaves room for our estimator (NEE without MIS) to be
//!   slightly noisier, not for a wrong one: a 1% bias alone adds (0.01 * 0.24)^2 / (0.24^2 + 0.01)
//!   ~ 8.6e-5 per channel on average, while a camera or filter mismatch adds far more than 1e-3.
//! - the committed reference is the Mitsuba float32 image rounded to half floats. A stored value v
//!   stands for an original within half an ulp of v: relative error <= 2^-11 = 4.9e-4 (computed from
//!   the file below). That moves the image mean by at most 4.9e-4 relative (1/20 of the 1% bound), and
//!   sqrt(relMSE) by at most the same 4.9e-4 (a weighted L2 distance, and the rounding is one more
//!   vector of that norm; the denominator's change is of second order), so relMSE by at most
//!   2 * 4.9e-4 * sqrt(relMSE) + (4.9e-4)^2 ~ 7e-5 near the bound 0.0053: 1.3% of it, next to the
//!   25% margin.

mod common;

use ashlight::integrator::{render_scene, RenderSettings, Sampler};
use ashlight::scene::{default_scene, LoadOptions};

const MITSUBA_RELMSE_64SPP: f64 = 0.00426;
/// The Sobol' sampler's bound, as a fraction of Mitsuba's independent-sampling relMSE: measured 0.52
/// (0.00222-0.00224 over seeds 1-3; seed-to-seed spread under 1%). Independent sampling sits at 1.0,
/// so a sampler that lost its stratification (a scramble or index shuffle gone wrong) fails.
const SOBOL_RELMSE_FACTOR: f64 = 0.7;

#[test]
fn default_scene_matches_mitsuba_reference() {
    let reference = common::cornell_reference();
    assert_eq!((reference.width, reference.height), (256, 256));
    // Half-float storage: the worst relative rounding the file can hide, against the tolerances.
    let (rounding, abs_rounding) = common::half_float_rounding_bound(&reference);
    // relMSE's denominator is ref^2 + 0.01 >= 0.01: an absolute error d counts at most as d / 0.1.
    let e = rounding.max(abs_rounding / 0.1);
    let relmse_shift = 2.0 * e * (1.25 * MITSUBA_RELMSE_64SPP).sqrt() + e * e;
    eprintln!(
        "reference stored as half floats: relative rounding <= {rounding:.2e} (abs {abs_rounding:.1e} below 2^-14): \
         image mean moves <= {:.3}% (bound 1%), relMSE <= {relmse_shift:.1e} ({:.1}% of its bound)",
        100.0 * rounding,
        100.0 * relmse_shift / (1.25 * MITSUBA_RELMSE_64SPP)
    );
    assert!(rounding <= 2f64.powi(-11) && rounding < 0.01 / 10.0, "reference precision {rounding}");
    assert!(relmse_shift < 0.05 * 1.25 * MITSUBA_RELMSE_64SPP, "reference precision moves relMSE by {relmse_shift}");
    let ctx = common::validated_context();
    let scene = default_scene(&LoadOptions::default()).unwrap();
    for (sampler, relmse_bound) in [(Sampler::Independent, 1.25), (Sampler::Sobol, SOBOL_RELMSE_FACTOR)] {
        let settings = RenderSettings { width: 256, height: 256, spp: 64, seed: 7, sampler, ..Default::default() };
        let r = render_scene(&ctx, &scene, &settings).unwrap();
        assert_eq!(r.counters.nonfinite_samples, 0);
        assert_eq!(r.counters.traversal_capped, 0);
        let name = sampler.name();

        let mean = r.image.mean();
        let ref_mean = reference.mean();
        // Standard error of the image mean from the noise alone: the spread of the per-pixel differences
        // to the (nearly noise-free) reference, over the square root of the pixel count (pixels are
        // independent estimates under both samplers).
        let n = r.image.pixels.len() as f64;
        let se: Vec<f64> = (0..3)
            .map(|c| {
                let d: Vec<f64> =
                    r.image.pixels.iter().zip(&reference.pixels).map(|(a, b)| (a[c] - b[c]) as f64).collect();
                let m = d.iter().sum::<f64>() / n;
                (d.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt()
            })
            .collect();
        for c in 0..3 {
            let rel_bias = (mean[c] - ref_mean[c]) / ref_mean[c];
            let allowed = 5.0 * se[c] + rounding * ref_mean[c];
            eprintln!(
                "{name}: channel {c}: mean {:.6} reference {:.6} bias {:+.4}% ({:+.2} standard errors of {:.2e}; allowed {:.2e})",
                mean[c],
                ref_mean[c],
                100.0 * rel_bias,
                (mean[c] - ref_mean[c]) / se[c],
                se[c],
                allowed
            );
            assert!(rel_bias.abs() < 0.01, "{name}: channel {c}: image-mean bias {:.3}% exceeds 1%", 100.0 * rel_bias);
            assert!(
                (mean[c] - ref_mean[c]).abs() <= allowed,
                "{name}: channel {c}: image-mean bias {:.2e} beyond 5 standard errors + the reference's rounding ({allowed:.2e})",
                mean[c] - ref_mean[c]
            );
        }
        let rel = common::rel_mse(&r.image, &reference);
        eprintln!(
            "{name}: relMSE {rel:.5} (Mitsuba 3 at 64 spp, independent sampler: {MITSUBA_RELMSE_64SPP}; bound {:.5})",
            relmse_bound * MITSUBA_RELMSE_64SPP
        );
        assert!(
            rel < relmse_bound * MITSUBA_RELMSE_64SPP,
            "{name}: relMSE {rel} is over {relmse_bound}x Mitsuba's {MITSUBA_RELMSE_64SPP}"
        );
    }
    common::assert_no_validation_messages(&ctx);
}
