//! Environment maps (`--env FILE.hdr|FILE.exr`): a lat-long image of linear RGB radiance around the
//! scene, and the distribution light sampling draws directions from.
//!
//! **Orientation** (the Mitsuba peer's default, `../shared/peers/mitsuba/README.md`, "Environment
//! map"): the world direction d = (x, y, z), Y up, reads the map at u = 0.5 + atan2(z, x) / 2π
//! (wrapped to [0, 1)) and v = acos(y) / π, so the image centre looks along +X, u = 0.75 along +Z
//! and the top row is +Y. Texel (i, r) is centred at u = (i + ½)/W, v = (r + ½)/H; the lookup is
//! bilinear, periodic in u and clamped at the poles. `--env-rotate R` turns the map by R degrees
//! about +Y (right-handed): looking along d shows what was at rot_y(−R)·d, as the peer's converter.
//!
//! **Sampling**: a piecewise-constant density over the W × H texel cells in (u, v), cell weight =
//! luminance of the bilinear lookup averaged over the cell × sin θ at its centre, chosen through an
//! alias table (O(1), no loop: lavapipe's loop budget and the bounded-loop rule favour it over a
//! binary search of a marginal/conditional CDF; hierarchical warps keep stratification, which an
//! independent sampler does not use), then a uniform point in the cell. The solid-angle pdf is
//! pmf(cell) · W · H / (2π² sin θ). The bilinear average over a cell is exact for the lookup (a 3 × 3
//! tap filter of weights (1/8, 3/4, 1/8)²), so every cell where the lookup is non-zero has a non-zero
//! weight: the estimator is unbiased, and the pdf the kernel reports is the sampler's own.
//!
//! **Large maps**: the texels and the table are uniform texel buffers, addressed up to
//! maxTexelBufferElements texels (2^27 on lavapipe). A larger map is box-filtered by 2 × 2 until it
//! fits (with a warning), and both the lookup and the distribution use the filtered map, so they stay
//! consistent.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Result};
use glam::Vec3;

use crate::lights::{alias_table, luminance};

/// A loaded lat-long map: `width` × `height` linear RGB texels, row 0 at the top (+Y).
#[derive(Clone)]
pub struct EnvMap {
    pub path: PathBuf,
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[f32; 3]>,
}

impl std::fmt::Debug for EnvMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "EnvMap({}, {}x{})", self.path.display(), self.width, self.height)
    }
}

/// The environment light of a render: the map and how it is placed.
#[derive(Clone, Debug)]
pub struct EnvLight {
    pub map: std::sync::Arc<EnvMap>,
    /// Radiance multiplier (`--env-scale`).
    pub scale: f32,
    /// Rotation about +Y in degrees (`--env-rotate`).
    pub rotate_deg: f32,
}

/// The device form of a map: per texel (r, g, b, pmf of its cell) and (alias q, alias slot).
pub struct EnvTables {
    pub texels: Vec<[f32; 4]>,
    pub alias: Vec<[u32; 2]>,
    /// Mean radiance luminance over the sphere (solid-angle weighted, of the bilinear lookup), unscaled.
    pub mean_luminance: f64,
}

impl EnvMap {
    /// Read a Radiance RGBE (.hdr) or OpenEXR (.exr) lat-long map. Errors name the file.
    pub fn load(path: &Path) -> Result<EnvMap> {
        let name = path.display();
        let meta = std::fs::metadata(path).map_err(|e| anyhow!("{name}: cannot read the environment map: {e}"))?;
        if !meta.is_file() {
            bail!("{name}: the environment map is not a regular file");
        }
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let (width, height, texels) = match ext.as_deref() {
            Some("hdr") => {
                use image::ImageDecoder;
                let file = std::fs::File::open(path).map_err(|e| anyhow!("{name}: cannot open: {e}"))?;
                let decoder = image::codecs::hdr::HdrDecoder::new(std::io::BufReader::new(file))
                    .map_err(|e| anyhow!("{name}: not a valid Radiance HDR (RGBE) image: {e}"))?;
                let (w, h) = decoder.dimensions();
                check_size(path, w as u64, h as u64)?;
                let mut bytes = vec![0u8; decoder.total_bytes() as usize];
                decoder
                    .read_image(&mut bytes)
                    .map_err(|e| anyhow!("{name}: corrupt Radiance HDR (RGBE) image data: {e}"))?;
                let floats: Vec<f32> = bytemuck::pod_collect_to_vec(&bytes);
                (w, h, floats.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
            }
            Some("exr") => {
                let img =
                    crate::output::Image::read_exr(path).map_err(|e| anyhow!("{e} (reading the environment map)"))?;
                check_size(path, img.width as u64, img.height as u64)?;
                (img.width, img.height, img.pixels.clone())
            }
            _ => bail!("{name}: the environment map must be a .hdr (Radiance RGBE) or .exr (OpenEXR) file"),
        };
        if let Some(i) = texels.iter().position(|t| t.iter().any(|c| !c.is_finite() || *c < 0.0)) {
            bail!(
                "{name}: texel ({}, {}) is {:?}: radiance must be finite and non-negative",
                i as u32 % width,
                i as u32 / width,
                texels[i]
            );
        }
        if texels.iter().all(|t| t.iter().all(|&c| c == 0.0)) {
            bail!("{name}: the environment map is black everywhere (it would light nothing)");
        }
        Ok(EnvMap { path: path.to_path_buf(), width, height, texels })
    }

    /// A hash of the texels and size (for render records: shards of different maps do not merge).
    pub fn content_hash(&self) -> String {
        let mut h = blake3::Hasher::new();
        h.update(&self.width.to_le_bytes());
        h.update(&self.height.to_le_bytes());
        h.update(bytemuck::cast_slice(&self.texels));
        h.finalize().to_hex()[..16].to_string()
    }

    /// Box-filter by 2 × 2 (odd sizes keep their last column/row) until at most `max_texels` texels.
    /// Returns the (possibly unchanged) map and whether it was reduced.
    pub fn fit_to(&self, max_texels: u64) -> (std::borrow::Cow<'_, EnvMap>, bool) {
        if self.width as u64 * self.height as u64 <= max_texels {
            return (std::borrow::Cow::Borrowed(self), false);
        }
        let mut m = self.clone();
        while m.width as u64 * m.height as u64 > max_texels && (m.width > 1 || m.height > 1) {
            let (w, h) = (m.width.div_ceil(2), m.height.div_ceil(2));
            let mut t = vec![[0f32; 3]; (w * h) as usize];
            for r in 0..h {
                for i in 0..w {
                    let mut s = [0f32; 3];
                    let mut n = 0.0;
                    for rr in (2 * r)..(2 * r + 2).min(m.height) {
                        for ii in (2 * i)..(2 * i + 2).min(m.width) {
                            let p = m.texels[(rr * m.width + ii) as usize];
                            for c in 0..3 {
                                s[c] += p[c];
                            }
                            n += 1.0;
                        }
                    }
                    t[(r * w + i) as usize] = s.map(|x| x / n);
                }
            }
            m = EnvMap { path: m.path, width: w, height: h, texels: t };
        }
        (std::borrow::Cow::Owned(m), true)
    }

    fn texel(&self, i: i64, r: i64) -> [f32; 3] {
        let i = i.rem_euclid(self.width as i64) as u32;
        let r = r.clamp(0, self.height as i64 - 1) as u32;
        self.texels[(r * self.width + i) as usize]
    }

    /// The bilinear lookup at (u, v), as the kernel does it (for tests and the host's integrals).
    pub fn lookup_uv(&self, u: f64, v: f64) -> Vec3 {
        let x = u * self.width as f64 - 0.5;
        let y = v * self.height as f64 - 0.5;
        let (i0, j0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - i0) as f32, (y - j0) as f32);
        let (i0, j0) = (i0 as i64, j0 as i64);
        let t = |i, j| Vec3::from(self.texel(i, j));
        let top = t(i0, j0) * (1.0 - fx) + t(i0 + 1, j0) * fx;
        let bottom = t(i0, j0 + 1) * (1.0 - fx) + t(i0 + 1, j0 + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// Cell weights of the sampling distribution: luminance of the cell's bilinear average × sin θ.
    pub fn cell_weights(&self) -> Vec<f64> {
        let (w, h) = (self.width as i64, self.height as i64);
        let taps = [0.125f64, 0.75, 0.125];
        let mut out = Vec::with_capacity((w * h) as usize);
        for r in 0..h {
            let sin_theta = (std::f64::consts::PI * (r as f64 + 0.5) / h as f64).sin();
            for i in 0..w {
                let mut avg = 0.0f64;
                for (dj, wj) in taps.iter().enumerate() {
                    for (di, wi) in taps.iter().enumerate() {
                        let t = self.texel(i + di as i64 - 1, r + dj as i64 - 1);
                        avg += wi * wj * luminance(Vec3::from(t)) as f64;
                    }
                }
                out.push(avg * sin_theta);
            }
        }
        out
    }

    /// The device tables: texels with their cell pmf, and the alias table over cells.
    pub fn tables(&self) -> EnvTables {
        let weights = self.cell_weights();
        let table = alias_table(&weights);
        // Mean luminance over the sphere: sum of (cell average × solid angle of the cell) / 4π, where
        // the cell's solid angle is 2π/W × (cos θ_top − cos θ_bottom).
        let (w, h) = (self.width as f64, self.height as f64);
        let mut mean = 0.0;
        for (k, weight) in weights.iter().enumerate() {
            let r = (k as u64 / self.width as u64) as f64;
            let sin_c = (std::f64::consts::PI * (r + 0.5) / h).sin();
            let omega = 2.0 * std::f64::consts::PI / w
                * ((std::f64::consts::PI * r / h).cos() - (std::f64::consts::PI * (r + 1.0) / h).cos());
            mean += weight / sin_c * omega;
        }
        mean /= 4.0 * std::f64::consts::PI;
        EnvTables {
            texels: self.texels.iter().zip(&table).map(|(t, &(_, _, pmf))| [t[0], t[1], t[2], pmf]).collect(),
            alias: table.iter().map(|&(q, a, _)| [q.to_bits(), a]).collect(),
            mean_luminance: mean,
        }
    }
}

fn check_size(path: &Path, w: u64, h: u64) -> Result<()> {
    if w == 0 || h == 0 {
        bail!("{}: the environment map is empty ({w}x{h} texels)", path.display());
    }
    if w * h > u32::MAX as u64 / 4 {
        bail!("{}: the environment map has {w}x{h} texels, more than ashlight addresses", path.display());
    }
    Ok(())
}

/// Map a world direction to the map's (u, v), with the rotation `rotate_deg` about +Y undone.
pub fn direction_to_uv(d: Vec3, rotate_deg: f32) -> (f64, f64) {
    let (s, c) = (-(rotate_deg as f64).to_radians()).sin_cos();
    let (x, y, z) = (d.x as f64, d.y as f64, d.z as f64);
    // rot_y(a): x' = c x + s z, z' = −s x + c z
    let (xm, zm) = (c * x + s * z, -s * x + c * z);
    let u = (0.5 + zm.atan2(xm) / (2.0 * std::f64::consts::PI)).rem_euclid(1.0);
    let v = y.clamp(-1.0, 1.0).acos() / std::f64::consts::PI;
    (u, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 3]) -> EnvMap {
        let texels = (0..h).flat_map(|r| (0..w).map(move |i| (i, r))).map(|(i, r)| f(i, r)).collect();
        EnvMap { path: "test".into(), width: w, height: h, texels }
    }

    #[test]
    fn orientation_matches_the_peer_convention() {
        // Image centre along +X, u = 0.75 along +Z, u = 0.25 along −Z, top row +Y.
        let close = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 1e-6 && (a.1 - b.1).abs() < 1e-6;
        assert!(close(direction_to_uv(Vec3::X, 0.0), (0.5, 0.5)));
        assert!(close(direction_to_uv(Vec3::Z, 0.0), (0.75, 0.5)));
        assert!(close(direction_to_uv(Vec3::NEG_Z, 0.0), (0.25, 0.5)));
        assert!(direction_to_uv(Vec3::Y, 0.0).1.abs() < 1e-6);
        // Rotating by +90° (right-handed about +Y, which takes +X to −Z): looking along −Z shows what
        // was along +X.
        assert!(close(direction_to_uv(Vec3::NEG_Z, 90.0), (0.5, 0.5)));
    }

    #[test]
    fn cell_weights_cover_the_bilinear_support_and_mean_is_exact_for_constant() {
        let m = map(8, 4, |i, r| if (i, r) == (3, 1) { [10.0; 3] } else { [0.0; 3] });
        let w = m.cell_weights();
        for r in 0..4 {
            for i in 0..8 {
                let nonzero_lookup = (0..16).any(|a| {
                    (0..16).any(|b| {
                        let u = (i as f64 + (a as f64 + 0.5) / 16.0) / 8.0;
                        let v = (r as f64 + (b as f64 + 0.5) / 16.0) / 4.0;
                        m.lookup_uv(u, v).max_element() > 0.0
                    })
                });
                assert_eq!(w[(r * 8 + i) as usize] > 0.0, nonzero_lookup, "cell ({i}, {r})");
            }
        }
        let c = map(16, 8, |_, _| [2.0, 2.0, 2.0]);
        let t = c.tables();
        assert!((t.mean_luminance - 2.0).abs() < 1e-9, "{}", t.mean_luminance);
        let sum: f64 = t.texels.iter().map(|x| x[3] as f64).sum();
        assert!((sum - 1.0).abs() < 1e-5);
    }

    #[test]
    fn fit_to_halves_until_it_fits_and_keeps_the_mean() {
        let m = map(10, 5, |i, r| [i as f32, r as f32, 1.0]);
        let (f, reduced) = m.fit_to(16);
        assert!(reduced);
        assert_eq!((f.width, f.height), (5, 3)); // 10x5 -> 5x3 = 15 texels <= 16
        let (same, reduced) = m.fit_to(50);
        assert!(!reduced && same.width == 10);
        let m = map(8, 4, |i, r| [(i * r) as f32, 1.0, 2.0]);
        let (f, _) = m.fit_to(8);
        let mean = |m: &EnvMap| m.texels.iter().map(|t| t[0] as f64).sum::<f64>() / m.texels.len() as f64;
        assert!((mean(&f) - mean(&m)).abs() < 1e-6);
    }
}
