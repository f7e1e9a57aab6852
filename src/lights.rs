//! Emitter selection: emissive triangles chosen in proportion to their emitted power through an alias
//! table (Walker 1977, Vose 1991), so the GPU picks one in O(1).
//!
//! Power of a one-sided Lambertian emitter of radiance Le and area A: Phi = pi * A * Le; we weigh by
//! the luminance of Phi (Rec. 709 weights), as pbrt's PowerLightSampler does with its spectrum average.

use crate::gpu_types::GpuEmitter;
use crate::scene::Scene;

pub fn luminance(c: glam::Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Build the alias table over `weights` (non-negative, not all zero). Returns (q, alias, pmf) per slot.
pub fn alias_table(weights: &[f64]) -> Vec<(f32, u32, f32)> {
    let n = weights.len();
    let total: f64 = weights.iter().sum();
    let pmf: Vec<f64> = weights.iter().map(|w| w / total).collect();
    let mut scaled: Vec<f64> = pmf.iter().map(|p| p * n as f64).collect();
    let mut q = vec![1.0f64; n];
    let mut alias: Vec<u32> = (0..n as u32).collect();
    let (mut small, mut large): (Vec<usize>, Vec<usize>) = (0..n).partition(|&i| scaled[i] < 1.0);
    while let (Some(s), Some(&l)) = (small.pop(), large.last()) {
        q[s] = scaled[s];
        alias[s] = l as u32;
        scaled[l] -= 1.0 - scaled[s];
        if scaled[l] < 1.0 {
            large.pop();
            small.push(l);
        }
    }
    // Whatever is left has probability 1 up to rounding.
    for i in small.into_iter().chain(large) {
        q[i] = 1.0;
        alias[i] = i as u32;
    }
    (0..n).map(|i| (q[i] as f32, alias[i], pmf[i] as f32)).collect()
}

/// The emitter table for the scene, with triangles given by their BVH slot. Empty when nothing emits.
pub fn build_emitters(scene: &Scene, bvh_order: &[u32]) -> Vec<GpuEmitter> {
    let mut slots = Vec::new();
    let mut weights = Vec::new();
    for (slot, &orig) in bvh_order.iter().enumerate() {
        let t = &scene.triangles[orig as usize];
        let m = &scene.materials[t.material as usize];
        if !m.is_emissive() {
            continue;
        }
        let power = std::f64::consts::PI * t.area() as f64 * luminance(m.emission) as f64;
        if power > 0.0 && power.is_finite() {
            slots.push(slot as u32);
            weights.push(power);
        }
    }
    if slots.is_empty() {
        return Vec::new();
    }
    alias_table(&weights)
        .into_iter()
        .zip(slots)
        .map(|((q, alias, pmf), tri)| GpuEmitter { q, alias, tri, pmf })
        .collect()
}

/// Total emitted power of the emissive triangles (the weights of [`build_emitters`], summed).
pub fn total_emitted_power(scene: &Scene) -> f64 {
    scene
        .triangles
        .iter()
        .map(|t| {
            std::f64::consts::PI * t.area() as f64 * luminance(scene.materials[t.material as usize].emission) as f64
        })
        .filter(|p| *p > 0.0 && p.is_finite())
        .sum()
}

/// Power of an environment of mean radiance luminance `mean_luminance` around a scene of bounding
/// radius `radius`, as pbrt-v4 estimates it: the power a sphere of that radius receives,
/// 4 pi r^2 (area) x pi L (irradiance).
pub fn environment_power(mean_luminance: f64, radius: f64) -> f64 {
    4.0 * std::f64::consts::PI * std::f64::consts::PI * radius * radius * mean_luminance
}

/// Light selection between the environment and the emitter table (shaders/lights/environment.glsl
/// light_select_env_probability): the environment with probability in proportion to its power. One
/// small function on purpose: a light BVH will replace this choice. With both kinds of light present it
/// stays within [1e-3, 1 - 1e-3], so light sampling alone (`--strategy light`) still finds both.
pub fn env_selection_probability(env_power: f64, emitter_power: f64) -> f32 {
    if emitter_power <= 0.0 {
        return 1.0;
    }
    (env_power / (env_power + emitter_power)).clamp(1e-3, 1.0 - 1e-3) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The probability the alias table gives each slot: sum over slots j of (1/n) * (q_j if j == i) +
    /// (1/n) * (1 - q_j if alias_j == i).
    fn realised(table: &[(f32, u32, f32)]) -> Vec<f64> {
        let n = table.len() as f64;
        let mut p = vec![0.0; table.len()];
        for (j, &(q, a, _)) in table.iter().enumerate() {
            p[j] += q as f64 / n;
            p[a as usize] += (1.0 - q as f64) / n;
        }
        p
    }

    #[test]
    fn alias_table_reproduces_pmf_and_sums_to_one() {
        let weights = [1.0, 0.0, 3.5, 1e-6, 10.0, 2.0, 2.0];
        let table = alias_table(&weights);
        let total: f64 = weights.iter().sum();
        let pmf_sum: f64 = table.iter().map(|t| t.2 as f64).sum();
        assert!((pmf_sum - 1.0).abs() < 1e-6, "pmf sums to {pmf_sum}");
        for (i, p) in realised(&table).iter().enumerate() {
            assert!((p - weights[i] / total).abs() < 1e-6, "slot {i}: {p} vs {}", weights[i] / total);
        }
    }

    #[test]
    fn alias_table_single_and_uniform() {
        assert_eq!(alias_table(&[5.0]), vec![(1.0, 0, 1.0)]);
        let t = alias_table(&[1.0; 4]);
        assert!(t.iter().all(|&(q, _, p)| q == 1.0 && (p - 0.25).abs() < 1e-7));
    }
}
