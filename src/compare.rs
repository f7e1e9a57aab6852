//! The portability verdict (`ashlight compare`, `ashlight crosscheck`): are two renders of one scene,
//! e.g. from two drivers, estimates of the same expected image?
//!
//! Each render carries the variance of each pixel's mean (the `variance` layer, `render --aov`). The
//! two renders use independent samples (different seeds or devices), so for every pixel p and channel c
//!
//!   z = (a − b) / sqrt(var_a + var_b)
//!
//! is approximately standard normal when both estimate the same value. The verdict passes when both hold:
//!
//! 1. **per pixel**: |z| ≤ `z_max` (3) on at least `min_fraction` (99.5 %) of the pixel-channels whose
//!    summed variance is positive (pixel-channels with zero variance in both, such as the black
//!    background or a directly seen emitter, carry no noise scale; they are counted and reported, not
//!    judged). For normal z, 99.73 % lie within ±3; between independent renders of the default scene
//!    (64×64, 64 and 128 spp, 14 seed pairs) we measured 99.71–99.90 %, so a 99.75 % threshold would fail
//!    about one equal pair in four; 99.5 % is 4–5 standard deviations of that spread below its mean.
//!    A baseColor change of 5 % gives 97.3–97.6 % at 128 spp;
//! 2. **image means**: per channel, |mean_a − mean_b| ≤ `mean_sigmas` (5) × the standard error of the
//!    difference of the means. Pixels are independent estimates, so the variance of an image mean over
//!    N pixels is Σ_p var_p / N², and the standard error of the difference is
//!    sqrt(Σ_p (var_a,p + var_b,p)) / N.
//!
//! Both renders must come from independent samples within each pixel (`--sampler independent`; a Sobol
//! render is refused): only then is the variance layer the variance of the pixel mean.
//!
//! The first catches local differences (a missing caustic, a broken texture), the second small global
//! ones that are invisible per pixel at practical sample counts (a 2% albedo change).

use std::path::Path;

use anyhow::{bail, Result};

use crate::output::Image;

/// The variance layer's channel names in the EXR (see [`crate::output::AovImages::channels`]).
pub const VARIANCE_CHANNELS: [&str; 3] = ["variance.R", "variance.G", "variance.B"];

/// A render with the variance of each pixel's mean.
#[derive(Clone, Debug)]
pub struct RenderWithVariance {
    pub image: Image,
    pub variance: Vec<[f32; 3]>,
}

impl RenderWithVariance {
    /// Read an EXR written by `ashlight render --aov`: R, G, B and variance.{R,G,B}.
    pub fn read_exr(path: &Path) -> Result<RenderWithVariance> {
        let image = Image::read_exr(path)?;
        let channels = Image::read_exr_channels(path)?;
        let mut planes = Vec::new();
        for name in VARIANCE_CHANNELS {
            match channels.get(name) {
                Some(p) if p.len() == image.pixels.len() => planes.push(p),
                Some(p) => bail!(
                    "{}: channel {name} has {} samples for {} pixels",
                    path.display(),
                    p.len(),
                    image.pixels.len()
                ),
                None => bail!(
                    "{}: no variance layer (channel {name} is missing): render it with `ashlight render --aov --sampler independent`",
                    path.display()
                ),
            }
        }
        let sobol = crate::integrator::Sampler::Sobol.record_field();
        if image.estimator.as_deref().is_some_and(|e| e.split(',').any(|f| Some(f) == sobol)) {
            bail!(
                "{}: rendered with the Sobol sampler, whose samples within a pixel are stratified, not independent: \
                 its variance layer (sample variance / spp) is not the variance of the pixel mean the verdict needs; \
                 render it with `--sampler independent`",
                path.display()
            );
        }
        let variance = (0..image.pixels.len()).map(|i| [planes[0][i], planes[1][i], planes[2][i]]).collect();
        Ok(RenderWithVariance { image, variance })
    }
}

/// The thresholds of the verdict (module documentation).
#[derive(Clone, Copy, Debug)]
pub struct Criteria {
    pub z_max: f64,
    pub min_fraction: f64,
    pub mean_sigmas: f64,
    /// Side of the square regions ranked by mean |z|.
    pub tile: u32,
}

impl Default for Criteria {
    fn default() -> Self {
        Criteria { z_max: 3.0, min_fraction: 0.995, mean_sigmas: 5.0, tile: 8 }
    }
}

/// One channel's image means and their comparison.
#[derive(Clone, Copy, Debug)]
pub struct MeanComparison {
    pub mean_a: f64,
    pub mean_b: f64,
    /// Standard error of mean_a − mean_b: sqrt(Σ (var_a + var_b)) / N.
    pub standard_error: f64,
    /// (mean_a − mean_b) / standard_error (0 when both are exactly equal with no variance).
    pub z: f64,
    pub pass: bool,
}

/// A tile of the image ranked by the mean |z| of its pixel-channels with positive variance.
#[derive(Clone, Copy, Debug)]
pub struct Region {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
    pub mean_abs_z: f64,
    pub mean_z: f64,
    pub counted: usize,
}

#[derive(Clone, Debug)]
pub struct Verdict {
    pub width: u32,
    pub height: u32,
    /// Pixel-channels with positive summed variance (the ones judged).
    pub counted: usize,
    /// Of those, the ones with |z| ≤ z_max.
    pub within: usize,
    /// within / counted (1 when nothing is counted).
    pub fraction: f64,
    /// Pixel-channels with zero variance in both renders, and how many of them differ by more than
    /// 1e-5 relative (reported, not judged).
    pub zero_variance: usize,
    pub zero_variance_differ: usize,
    pub means: [MeanComparison; 3],
    /// The regions with the largest mean |z|, worst first.
    pub worst: Vec<Region>,
    /// z per pixel and channel, 0 where the variance is zero; row 0 at the top.
    pub z: Vec<[f32; 3]>,
    pub pixels_pass: bool,
    pub means_pass: bool,
    pub criteria: Criteria,
}

impl Verdict {
    pub fn pass(&self) -> bool {
        self.pixels_pass && self.means_pass
    }

    /// The report `compare` and `crosscheck` print.
    pub fn report(&self, name_a: &str, name_b: &str) -> String {
        let c = &self.criteria;
        let mut s = String::new();
        s += &format!(
            "verdict: {} ({name_a} vs {name_b}, {}x{})\n",
            if self.pass() { "PASS" } else { "FAIL" },
            self.width,
            self.height
        );
        s += &format!(
            "pixels: |z| <= {} on {:.4}% of {} pixel-channels with variance > 0 (needed {:.2}%): {}\n",
            c.z_max,
            100.0 * self.fraction,
            self.counted,
            100.0 * c.min_fraction,
            if self.pixels_pass { "pass" } else { "FAIL" }
        );
        s += &format!(
            "        {} pixel-channels have zero variance in both ({} of them differ by more than 1e-5 relative; not judged)\n",
            self.zero_variance, self.zero_variance_differ
        );
        s += &format!("means (|difference| <= {} standard errors of the difference):\n", c.mean_sigmas);
        for (ch, m) in ["R", "G", "B"].iter().zip(&self.means) {
            s += &format!(
                "  {ch}: {:.6} vs {:.6}, difference {:+.3e}, standard error {:.3e}, z {:+.2}: {}\n",
                m.mean_a,
                m.mean_b,
                m.mean_a - m.mean_b,
                m.standard_error,
                m.z,
                if m.pass { "pass" } else { "FAIL" }
            );
        }
        s += &format!("worst {}x{} regions by mean |z|:\n", c.tile, c.tile);
        for r in &self.worst {
            s += &format!(
                "  x {:>4}..{:<4} y {:>4}..{:<4} mean |z| {:.2}, mean z {:+.2} ({} pixel-channels)\n",
                r.x,
                r.x + r.width,
                r.y,
                r.y + r.height,
                r.mean_abs_z,
                r.mean_z,
                r.counted
            );
        }
        s
    }
}

/// Compare two renders (module documentation). Errors when their sizes differ.
#[allow(clippy::needless_range_loop)] // pixel and channel indices address four parallel arrays
pub fn compare(a: &RenderWithVariance, b: &RenderWithVariance, names: (&str, &str), c: &Criteria) -> Result<Verdict> {
    let (ia, ib) = (&a.image, &b.image);
    if (ia.width, ia.height) != (ib.width, ib.height) {
        bail!(
            "{} is {}x{} but {} is {}x{}: compare needs renders of one size",
            names.0,
            ia.width,
            ia.height,
            names.1,
            ib.width,
            ib.height
        );
    }
    let positive = |x: f64| x > 0.0 && x.is_finite();
    if c.tile == 0 || !positive(c.z_max) || !(0.0..=1.0).contains(&c.min_fraction) || !positive(c.mean_sigmas) {
        bail!("invalid comparison criteria {c:?}");
    }
    let (w, h) = (ia.width, ia.height);
    let n = ia.pixels.len();
    let mut z = vec![[0f32; 3]; n];
    let (mut counted, mut within, mut zero_variance, mut zero_variance_differ) = (0usize, 0usize, 0usize, 0usize);
    let mut sum_a = [0f64; 3];
    let mut sum_b = [0f64; 3];
    let mut sum_var = [0f64; 3];
    for p in 0..n {
        for ch in 0..3 {
            let (x, y) = (ia.pixels[p][ch] as f64, ib.pixels[p][ch] as f64);
            let v = a.variance[p][ch] as f64 + b.variance[p][ch] as f64;
            sum_a[ch] += x;
            sum_b[ch] += y;
            sum_var[ch] += v;
            if v > 0.0 {
                let zz = (x - y) / v.sqrt();
                z[p][ch] = zz as f32;
                counted += 1;
                if zz.abs() <= c.z_max {
                    within += 1;
                }
            } else {
                zero_variance += 1;
                if (x - y).abs() > 1e-5 * x.abs().max(y.abs()) {
                    zero_variance_differ += 1;
                }
            }
        }
    }
    let nf = n.max(1) as f64;
    let means = [0, 1, 2].map(|ch| {
        let (ma, mb) = (sum_a[ch] / nf, sum_b[ch] / nf);
        let se = sum_var[ch].sqrt() / nf;
        let d = ma - mb;
        let zz = if se > 0.0 {
            d / se
        } else if d == 0.0 {
            0.0
        } else {
            f64::INFINITY.copysign(d)
        };
        MeanComparison { mean_a: ma, mean_b: mb, standard_error: se, z: zz, pass: zz.abs() <= c.mean_sigmas }
    });
    let fraction = if counted > 0 { within as f64 / counted as f64 } else { 1.0 };

    let mut regions = Vec::new();
    for ty in (0..h).step_by(c.tile as usize) {
        for tx in (0..w).step_by(c.tile as usize) {
            let (tw, th) = (c.tile.min(w - tx), c.tile.min(h - ty));
            let (mut abs, mut sum, mut k) = (0f64, 0f64, 0usize);
            for y in ty..ty + th {
                for x in tx..tx + tw {
                    let p = (y * w + x) as usize;
                    for ch in 0..3 {
                        if a.variance[p][ch] as f64 + b.variance[p][ch] as f64 > 0.0 {
                            abs += (z[p][ch] as f64).abs();
                            sum += z[p][ch] as f64;
                            k += 1;
                        }
                    }
                }
            }
            if k > 0 {
                let kf = k as f64;
                regions.push(Region {
                    x: tx,
                    y: ty,
                    width: tw,
                    height: th,
                    mean_abs_z: abs / kf,
                    mean_z: sum / kf,
                    counted: k,
                });
            }
        }
    }
    regions.sort_by(|p, q| q.mean_abs_z.total_cmp(&p.mean_abs_z));
    regions.truncate(5);
    Ok(Verdict {
        width: w,
        height: h,
        counted,
        within,
        fraction,
        zero_variance,
        zero_variance_differ,
        means_pass: means.iter().all(|m| m.pass),
        means,
        worst: regions,
        z,
        pixels_pass: fraction >= c.min_fraction,
        criteria: *c,
    })
}

/// The diverging colour of z: blue (z ≤ −4) → white (0) → red (z ≥ 4), linear in z; NaN is black.
pub fn heat_colour(z: f32) -> [u8; 3] {
    if z.is_nan() {
        return [0, 0, 0];
    }
    let t = (z / 4.0).clamp(-1.0, 1.0);
    let fade = |t: f32| (255.0 * (1.0 - t) + 0.5) as u8;
    if t >= 0.0 {
        [255, fade(t), fade(t)]
    } else {
        [fade(-t), fade(-t), 255]
    }
}

/// Write the z-score heat map: per pixel, the z of the channel with the largest |z|, coloured by
/// [`heat_colour`].
pub fn write_heatmap(path: &Path, v: &Verdict) -> Result<()> {
    let mut rgb = Vec::with_capacity(v.z.len() * 3);
    for z in &v.z {
        let worst = z.iter().copied().fold(0f32, |m, x| if x.abs() > m.abs() { x } else { m });
        rgb.extend_from_slice(&heat_colour(worst));
    }
    crate::output::write_png_rgb8(path, v.width, v.height, &rgb)
}

/// The heat map's default path: beside A, `A.zscore.png`.
pub fn default_heatmap_path(a: &Path) -> std::path::PathBuf {
    a.with_extension("zscore.png")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn render(pixels: Vec<[f32; 3]>, variance: Vec<[f32; 3]>, width: u32) -> RenderWithVariance {
        let height = pixels.len() as u32 / width;
        RenderWithVariance {
            image: Image {
                width,
                height,
                pixels,
                spp: Some(4),
                spp_offset: Some(0),
                seed: Some(0),
                scene: None,
                estimator: None,
            },
            variance,
        }
    }

    #[test]
    fn z_scores_means_and_regions() {
        // 16x8 pixels of value 1 and variance 0.01 in each render: z = (a - b) / sqrt(0.02).
        let n = 16 * 8;
        let a = render(vec![[1.0; 3]; n], vec![[0.01; 3]; n], 16);
        let mut bp = vec![[1.0f32; 3]; n];
        // One pixel 1 higher in the right half: z = -1 / sqrt(0.02) = -7.07 in red.
        bp[3 * 16 + 12][0] = 2.0;
        let b = render(bp, vec![[0.01; 3]; n], 16);
        let strict = Criteria { min_fraction: 0.9975, ..Criteria::default() };
        let v = compare(&a, &b, ("a", "b"), &strict).unwrap();
        assert_eq!(v.counted, 3 * n);
        assert_eq!(v.within, 3 * n - 1);
        assert!((v.z[3 * 16 + 12][0] + 7.0711).abs() < 1e-3);
        // 383 of 384 within is 99.74%, just short of 99.75%.
        assert!((v.fraction - 383.0 / 384.0).abs() < 1e-12 && !v.pixels_pass);
        // The red mean differs by 1/128; its standard error is sqrt(128 * 0.02) / 128: z = -0.625.
        let m = v.means[0];
        assert!((m.standard_error - (128.0f64 * 0.02).sqrt() / 128.0).abs() < 1e-9);
        assert!((m.z + 0.625).abs() < 1e-6 && m.pass, "z {}", m.z);
        assert!(!v.pass());
        // All red pixels 0.1 lower: per pixel |z| = 0.71 (pass), the mean's z = 0.1 / 0.0125 = 8 (fail).
        let lower = render(vec![[0.9, 1.0, 1.0]; n], vec![[0.01; 3]; n], 16);
        let v2 = compare(&a, &lower, ("a", "lower"), &strict).unwrap();
        assert!(v2.pixels_pass && !v2.means_pass && !v2.pass());
        assert!((v2.means[0].z - 8.0).abs() < 1e-4 && v2.means[1].z == 0.0, "{:?}", v2.means);
        // The worst 8x8 region is the right one.
        assert_eq!((v.worst[0].x, v.worst[0].y), (8, 0));
        assert!((v.worst[0].mean_abs_z - 7.0711 / 192.0).abs() < 1e-3);
        // Equal renders pass with z = 0 everywhere.
        let v = compare(&a, &a, ("a", "a"), &Criteria::default()).unwrap();
        assert!(v.pass() && v.fraction == 1.0);
        // Size mismatch is an error naming both.
        let small = render(vec![[1.0; 3]; 8], vec![[0.01; 3]; 8], 4);
        let e = compare(&a, &small, ("a.exr", "small.exr"), &Criteria::default()).unwrap_err().to_string();
        assert!(e.contains("a.exr is 16x8") && e.contains("small.exr is 4x2"), "{e}");
    }

    #[test]
    fn heat_colours() {
        assert_eq!(heat_colour(0.0), [255, 255, 255]);
        assert_eq!(heat_colour(4.0), [255, 0, 0]);
        assert_eq!(heat_colour(-9.0), [0, 0, 255]);
        assert_eq!(heat_colour(2.0), [255, 128, 128]);
    }
}
