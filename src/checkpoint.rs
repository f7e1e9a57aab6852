//! Checkpoints (`render --checkpoint SECONDS`, `render --resume PARTIAL.exr`): the EXR of a partial
//! render carries, besides the mean image, the accumulation buffer's raw running sums, so a resumed
//! render continues exactly where the partial one stopped and ends bit-identical to an uninterrupted
//! render (the random numbers are keyed by pixel and sample index, and each sample is added to the
//! running sum in order, so only the sums' exact bits matter).
//!
//! Why raw sums and not mean × spp: the mean is stored as sum × (1/spp) rounded to f32, and
//! multiplying back rounds again, so sum' differs from sum in the last bits for a fraction of the
//! pixels (`tests/checkpoint.rs` measures it), and every later sample would add to a different sum.

use std::path::Path;

use anyhow::{anyhow, bail, Result};

use crate::gpu_types::AOV_STRIDE;
use crate::output::Image;

/// EXR channels of the beauty sums.
pub const SUM_CHANNELS: [&str; 3] = ["sums.R", "sums.G", "sums.B"];

/// EXR channel of component `c` (0..4) of layer-sum vector `k` (0..AOV_STRIDE).
fn aov_sum_channel(k: usize, c: usize) -> String {
    format!("aovsums.{k}.{}", ["R", "G", "B", "A"][c])
}

/// The raw sums as EXR channels (beauty RGB, and every component of the layer sums when present).
pub fn sum_channels(sums: &[[f32; 4]], aov: Option<&[[f32; 4]]>) -> Vec<(String, Vec<f32>)> {
    let mut out: Vec<(String, Vec<f32>)> =
        SUM_CHANNELS.iter().enumerate().map(|(c, n)| (n.to_string(), sums.iter().map(|s| s[c]).collect())).collect();
    if let Some(a) = aov {
        for k in 0..AOV_STRIDE {
            for c in 0..4 {
                out.push((aov_sum_channel(k, c), a.iter().skip(k).step_by(AOV_STRIDE).map(|v| v[c]).collect()));
            }
        }
    }
    out
}

/// A partial render read back for `--resume`.
pub struct Checkpoint {
    pub image: Image,
    pub sums: Vec<[f32; 4]>,
    pub aov_sums: Option<Vec<[f32; 4]>>,
}

impl Checkpoint {
    /// Read a checkpoint EXR and check that its sums are the sums of its image (each mean is exactly
    /// sum × (1/spp) in f32, as the renderer computes it), so the file is one render's state.
    pub fn read(path: &Path) -> Result<Checkpoint> {
        let name = path.display();
        let image = Image::read_exr(path)?;
        let spp =
            image.spp.ok_or_else(|| anyhow!("{name}: no spp in its ashlight attribute: not an ashlight render"))?;
        let spp = u32::try_from(spp).map_err(|_| anyhow!("{name}: spp {spp} is out of range"))?;
        let channels = Image::read_exr_channels(path)?;
        let n = image.pixels.len();
        let plane = |c: &str| -> Result<&Vec<f32>> {
            let p = channels.get(c).ok_or_else(|| {
                anyhow!("{name}: no raw sums (channel {c}): only renders written with --checkpoint can be resumed bit-identically")
            })?;
            if p.len() != n {
                bail!("{name}: channel {c} has {} samples for {n} pixels", p.len());
            }
            Ok(p)
        };
        let planes = SUM_CHANNELS.iter().map(|c| plane(c)).collect::<Result<Vec<_>>>()?;
        let sums: Vec<[f32; 4]> = (0..n).map(|i| [planes[0][i], planes[1][i], planes[2][i], 0.0]).collect();
        let inv = if spp > 0 { 1.0 / spp as f32 } else { 0.0 };
        if let Some(i) = (0..n).find(|&i| (0..3).any(|c| (sums[i][c] * inv).to_bits() != image.pixels[i][c].to_bits()))
        {
            bail!(
                "{name}: the raw sums do not match the image at pixel ({}, {}) (sum {:?} / {spp} spp vs mean {:?}): the file was edited or its layers come from another render",
                i as u32 % image.width,
                i as u32 / image.width,
                &sums[i][..3],
                image.pixels[i]
            );
        }
        let aov_sums = if channels.contains_key(&aov_sum_channel(0, 0)) {
            let mut a = vec![[0f32; 4]; n * AOV_STRIDE];
            for k in 0..AOV_STRIDE {
                for c in 0..4 {
                    let p = plane(&aov_sum_channel(k, c))?;
                    for (v, x) in a.iter_mut().skip(k).step_by(AOV_STRIDE).zip(p) {
                        v[c] = *x;
                    }
                }
            }
            Some(a)
        } else {
            None
        };
        Ok(Checkpoint { image, sums, aov_sums })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layer_sums_round_trip_through_channels() {
        let n = 3;
        let aov: Vec<[f32; 4]> = (0..n * AOV_STRIDE).map(|i| [i as f32, i as f32 + 0.25, -(i as f32), 7.0]).collect();
        let sums = vec![[1.0, 2.0, 3.0, 0.0]; n];
        let ch = sum_channels(&sums, Some(&aov));
        assert_eq!(ch.len(), 3 + 4 * AOV_STRIDE);
        let get = |name: &str| &ch.iter().find(|(c, _)| c == name).unwrap().1;
        // Pixel 2, vector 5, component G.
        assert_eq!(get("aovsums.5.G")[2], aov[2 * AOV_STRIDE + 5][1]);
        assert_eq!(get("sums.B"), &vec![3.0; n]);
    }
}
