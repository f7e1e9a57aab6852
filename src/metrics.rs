//! Image error metrics against a reference, as the shared reference's README defines them.

use crate::output::Image;
use anyhow::{bail, Result};

fn check(test: &Image, reference: &Image) -> Result<()> {
    if (test.width, test.height) != (reference.width, reference.height) {
        bail!("image is {}x{} but the reference is {}x{}", test.width, test.height, reference.width, reference.height);
    }
    Ok(())
}

/// relMSE: mean over pixels and channels of (x - ref)^2 / (ref^2 + 0.01).
pub fn rel_mse(test: &Image, reference: &Image) -> Result<f64> {
    check(test, reference)?;
    let mut sum = 0.0;
    for (a, b) in test.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            let (x, r) = (a[c] as f64, b[c] as f64);
            sum += (x - r).powi(2) / (r * r + 0.01);
        }
    }
    Ok(sum / (3.0 * test.pixels.len() as f64))
}

/// RMSE with both images clamped to [0, 1] (robust to the few very bright pixels, e.g. light edges).
pub fn rmse_clamped(test: &Image, reference: &Image) -> Result<f64> {
    check(test, reference)?;
    let mut sum = 0.0;
    for (a, b) in test.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            let (x, r) = ((a[c] as f64).clamp(0.0, 1.0), (b[c] as f64).clamp(0.0, 1.0));
            sum += (x - r).powi(2);
        }
    }
    Ok((sum / (3.0 * test.pixels.len() as f64)).sqrt())
}

/// Percentile (0..=100) of a sample by linear interpolation between order statistics.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let x = (p / 100.0) * (sorted.len() - 1) as f64;
    let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (x - lo as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&v, 100.0), 4.0);
        assert_eq!(percentile(&v, 50.0), 2.5);
    }

    #[test]
    fn metrics_of_identical_images_are_zero() {
        let img = Image {
            width: 2,
            height: 1,
            pixels: vec![[0.5; 3], [2.0; 3]],
            spp: None,
            spp_offset: None,
            seed: None,
            scene: None,
            estimator: None,
        };
        assert_eq!(rel_mse(&img, &img).unwrap(), 0.0);
        assert_eq!(rmse_clamped(&img, &img).unwrap(), 0.0);
        let mut other = img.clone();
        other.pixels[1] = [3.0; 3];
        assert_eq!(rmse_clamped(&other, &img).unwrap(), 0.0, "clamped above 1");
        assert!((rel_mse(&other, &img).unwrap() - 0.5 * 1.0 / 4.01).abs() < 1e-12);
    }
}
