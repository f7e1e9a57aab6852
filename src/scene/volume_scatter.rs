//! `KHR_materials_volume_scatter` (Khronos draft, glTF PR #2453; README and schema under
//! extensions/2.0/Khronos/KHR_materials_volume_scatter): scattering inside a `KHR_materials_volume`.
//!
//! ```json
//! "KHR_materials_volume":         { "thicknessFactor": 1, "attenuationColor": [c], "attenuationDistance": d },
//! "KHR_materials_volume_scatter": { "multiscatterColor": [ρms], "scatterAnisotropy": g }
//! ```
//!
//! The draft's mapping, followed exactly:
//! - attenuation now counts absorption *and* scattering: σt = −ln(c) / d per channel;
//! - the single-scattering albedo ρss = σs / σt comes from the multi-scatter albedo ρms
//!   (`multiscatterColor`, default 0, in [0, 1]) by the draft's formula (Kulla & Conty 2017),
//!   ρss = 1 − (4.09712 + 4.20863 ρms − √(9.59217 + 41.6808 ρms + 17.7126 ρms²))²;
//! - σs = σt ρss, σa = σt (1 − ρss);
//! - the phase function is Henyey–Greenstein with g = `scatterAnisotropy` (default 0), |g| < 1.
//!
//! The draft gives only that inversion. Its forward relation, used here for the round-trip test, is
//! van de Hulst's albedo of a semi-infinite medium, ρms = (1 − s)(1 − 0.139 s) / (1 + 1.17 s) with
//! s = √(1 − ρss), the approximation Kulla & Conty invert: solving it for s (a quadratic, the smaller
//! root) gives the draft's constants, 4.09712 = 1.139 / 0.278, 4.20863 = 1.17 / 0.278,
//! 9.59217 = (1.139² − 0.556) / 0.278², 41.6808 = (2·1.139·1.17 + 0.556) / 0.278²,
//! 17.7126 = 1.17² / 0.278² (each to the digits the draft prints).
//!
//! The multi-scatter colour is spelled `multiscatterColor` in the draft's README and schema and
//! `multiscatterColorFactor` in later revisions of the PR and in Khronos' sample models; both are read
//! (the same value twice is fine, two different values are an error). `multiscatterColorTexture` is
//! not supported (warned: the factor is used).

use anyhow::{anyhow, bail, Result};
use glam::Vec3;

use super::medium::{Medium, Phase};

pub const EXTENSION: &str = "KHR_materials_volume_scatter";

/// The draft's single-scattering albedo for a multi-scatter albedo `rho_ms` in [0, 1] (evaluated in
/// f64; clamped to [0, 1], which the rounded constants leave by at most 6e-6 at rho_ms = 0).
pub fn single_scatter_albedo(rho_ms: f32) -> f32 {
    let a = rho_ms as f64;
    let r = 4.09712 + 4.20863 * a - (9.59217 + 41.6808 * a + 17.7126 * a * a).sqrt();
    (1.0 - r * r).clamp(0.0, 1.0) as f32
}

/// van de Hulst's multi-scatter albedo of a semi-infinite medium of single-scattering albedo
/// `rho_ss` in [0, 1]: the relation [`single_scatter_albedo`] inverts (to the draft's 6 digits).
pub fn multiscatter_albedo(rho_ss: f32) -> f32 {
    let s = (1.0 - (rho_ss as f64).clamp(0.0, 1.0)).sqrt();
    ((1.0 - s) * (1.0 - 0.139 * s) / (1.0 + 1.17 * s)) as f32
}

/// The extension's parameters as read from a material.
#[derive(Clone, Debug, PartialEq)]
pub struct VolumeScatter {
    pub multiscatter_color: Vec3,
    pub anisotropy: f32,
    /// `multiscatterColorTexture` is present (not supported: the factor is used).
    pub has_texture: bool,
    /// Keys this draft does not define (ignored, warned).
    pub unknown_keys: Vec<String>,
}

impl VolumeScatter {
    /// Parse the extension object. Errors say what is wrong, not where (the caller names the file
    /// and material).
    pub fn parse(v: &serde_json::Value) -> Result<VolumeScatter> {
        let m = v.as_object().ok_or_else(|| anyhow!("must be an object"))?;
        let color = |key: &str| -> Result<Option<Vec3>> {
            let Some(v) = m.get(key) else { return Ok(None) };
            let a =
                v.as_array().filter(|a| a.len() == 3).ok_or_else(|| anyhow!("{key} must be an array of 3 numbers"))?;
            let mut c = [0f32; 3];
            for (k, x) in a.iter().enumerate() {
                let x = x.as_f64().ok_or_else(|| anyhow!("{key} must be an array of 3 numbers"))?;
                if !(0.0..=1.0).contains(&x) {
                    bail!("{key}[{k}] = {x}: the multi-scatter albedo must lie in [0, 1]");
                }
                c[k] = x as f32;
            }
            Ok(Some(Vec3::from(c)))
        };
        let multiscatter_color = match (color("multiscatterColor")?, color("multiscatterColorFactor")?) {
            (Some(a), Some(b)) if a != b => {
                bail!("multiscatterColor {a} and multiscatterColorFactor {b} differ (they name the same value)")
            }
            (a, b) => a.or(b).unwrap_or(Vec3::ZERO),
        };
        let anisotropy = match m.get("scatterAnisotropy") {
            None => 0.0,
            Some(g) => {
                let g = g.as_f64().ok_or_else(|| anyhow!("scatterAnisotropy must be a number"))?;
                if g.abs() >= 1.0 {
                    bail!("scatterAnisotropy = {g} must lie in (-1, 1)");
                }
                g as f32
            }
        };
        const KNOWN: [&str; 6] = [
            "multiscatterColor",
            "multiscatterColorFactor",
            "multiscatterColorTexture",
            "scatterAnisotropy",
            "extensions",
            "extras",
        ];
        let unknown_keys = m.keys().filter(|k| !KNOWN.contains(&k.as_str())).cloned().collect();
        Ok(VolumeScatter {
            multiscatter_color,
            anisotropy,
            has_texture: m.contains_key("multiscatterColorTexture"),
            unknown_keys,
        })
    }

    /// The medium of extinction `sigma_t` (KHR_materials_volume's −ln(c)/d) with this scattering.
    pub fn medium(&self, sigma_t: Vec3) -> Medium {
        let c = self.multiscatter_color;
        let rho_ss = Vec3::new(single_scatter_albedo(c.x), single_scatter_albedo(c.y), single_scatter_albedo(c.z));
        Medium {
            sigma_a: sigma_t * (Vec3::ONE - rho_ss),
            sigma_s: sigma_t * rho_ss,
            emission: Vec3::ZERO,
            // HG at g = 0 is the isotropic phase function: the same distribution, sampled directly.
            phase: if self.anisotropy == 0.0 { Phase::Isotropic } else { Phase::HenyeyGreenstein(self.anisotropy) },
        }
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn the_drafts_constants_are_the_inverse_of_van_de_hulst() {
        // Solving (1 - s)(1 - 0.139 s) = A (1 + 1.17 s) for s: 0.139 s² - (1.139 + 1.17 A) s + 1 - A = 0.
        let a = 2.0 * 0.139f64;
        let derived = [
            1.139 / a,
            1.17 / a,
            (1.139f64.powi(2) - 4.0 * 0.139) / (a * a),
            (2.0 * 1.139 * 1.17 + 4.0 * 0.139) / (a * a),
            1.17f64.powi(2) / (a * a),
        ];
        let draft = [4.09712, 4.20863, 9.59217, 41.6808, 17.7126];
        for (d, p) in derived.iter().zip(draft) {
            // The draft prints 6 significant digits.
            assert!((d - p).abs() <= 0.5e-5 * p, "derived {d} vs the draft's {p}");
        }
    }
}
