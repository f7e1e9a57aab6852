//! Emitter selection: emissive triangles chosen in proportion to their emitted power through an alias
//! table (Walker 1977, Vose 1991), so the GPU picks one in O(1).
//!
//! Power of a one-sided Lambertian emitter of radiance Le and area A: Phi = pi * A * Le; we weigh by
//! the luminance of Phi (Rec. 709 weights), as pbrt's PowerLightSampler does with its spectrum average.
//!
//! KHR_lights_punctual lights join the same table (their records tagged with their kind, see
//! gpu_types::EMITTER_KIND_SHIFT), weighed by their power as pbrt computes it: point 4 pi I, spot
//! 2 pi I (1 - (cos_inner + cos_outer) / 2), directional pi r^2 E over the scene's bounding sphere of
//! radius r (pbrt-v3). One function per kind, below.

use crate::gpu_types::{
    GpuEmitter, GpuPunctualLight, EMITTER_KIND_DIRECTIONAL, EMITTER_KIND_POINT, EMITTER_KIND_SHIFT, EMITTER_KIND_SPOT,
};
use crate::scene::{LightKind, PunctualLight, Scene};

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

/// Emitted power of a one-sided Lambertian emissive triangle (luminance): pi x area x Le.
pub fn triangle_power(scene: &Scene, t: &crate::scene::Triangle) -> f64 {
    std::f64::consts::PI * t.area() as f64 * luminance(scene.materials[t.material as usize].emission) as f64
}

/// The emitter table for the scene, with triangles given by their BVH slot and punctual lights by
/// their index in `scene.lights` (tagged with their kind). Empty when nothing emits.
pub fn build_emitters(scene: &Scene, bvh_order: &[u32]) -> Vec<GpuEmitter> {
    let mut slots = Vec::new();
    let mut weights = Vec::new();
    // A triangle with several BVH slots (spatial splits) is one emitter, at its first slot.
    let first = crate::bvh::first_slots(bvh_order, scene.triangles.len());
    for (slot, &orig) in bvh_order.iter().enumerate() {
        if first[orig as usize] != slot as u32 {
            continue;
        }
        let t = &scene.triangles[orig as usize];
        let m = &scene.materials[t.material as usize];
        if !m.is_emissive() {
            continue;
        }
        let power = triangle_power(scene, t);
        if power > 0.0 && power.is_finite() {
            slots.push(slot as u32);
            weights.push(power);
        }
    }
    for (i, light) in scene.lights.iter().enumerate() {
        let power = punctual_power(light, scene.bounding_radius() as f64);
        if power > 0.0 && power.is_finite() {
            slots.push((punctual_kind(light) << EMITTER_KIND_SHIFT) | i as u32);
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

/// Emitted power of a point light of intensity I (W/sr): 4 pi I.
fn point_power(intensity: f64) -> f64 {
    4.0 * std::f64::consts::PI * intensity
}

/// Emitted power of a spot light (pbrt-v4's SpotLight::Phi): 2 pi I (1 - (cos_inner + cos_outer) / 2),
/// the cone's solid angle with the falloff band counted half.
fn spot_power(intensity: f64, cos_inner: f64, cos_outer: f64) -> f64 {
    2.0 * std::f64::consts::PI * intensity * (1.0 - 0.5 * (cos_inner + cos_outer))
}

/// Power a directional light of irradiance E (W/m^2) delivers to the scene: pi r^2 E over the disc of
/// the scene's bounding sphere (pbrt-v3's DistantLight::Power).
fn directional_power(irradiance: f64, scene_radius: f64) -> f64 {
    std::f64::consts::PI * scene_radius * scene_radius * irradiance
}

/// The selection weight of a punctual light: the luminance of its power.
pub fn punctual_power(light: &PunctualLight, scene_radius: f64) -> f64 {
    let i = luminance(light.intensity) as f64;
    match light.kind {
        LightKind::Point => point_power(i),
        LightKind::Spot { cos_inner, cos_outer } => spot_power(i, cos_inner as f64, cos_outer as f64),
        LightKind::Directional => directional_power(i, scene_radius),
    }
}

fn punctual_kind(light: &PunctualLight) -> u32 {
    match light.kind {
        LightKind::Point => EMITTER_KIND_POINT,
        LightKind::Spot { .. } => EMITTER_KIND_SPOT,
        LightKind::Directional => EMITTER_KIND_DIRECTIONAL,
    }
}

/// The scene's punctual lights as the shader reads them (indexed by their emitter records).
pub fn punctual_lights(scene: &Scene) -> Vec<GpuPunctualLight> {
    scene
        .lights
        .iter()
        .map(|l| {
            let (scale, cos_outer) = match l.kind {
                // The glTF spec's reference falloff saturate((cd - cos_outer) * scale)^2 with
                // scale = 1 / (cos_inner - cos_outer); for inner == outer its limit, a hard edge
                // (f32::MAX: any cd above cos_outer saturates to 1). The spec's sample code floors the
                // difference at 1e-3 only to avoid dividing by zero; that floor would narrow cones
                // whose falloff band is thinner than 1e-3 in cos.
                LightKind::Spot { cos_inner, cos_outer } if cos_inner > cos_outer => {
                    (1.0 / (cos_inner - cos_outer), cos_outer)
                }
                LightKind::Spot { cos_outer, .. } => (f32::MAX, cos_outer),
                _ => (0.0, 0.0),
            };
            let inv_range = l.range.map_or(0.0, |r| 1.0 / r);
            GpuPunctualLight {
                position_inv_range: [l.position.x, l.position.y, l.position.z, inv_range],
                direction_angle_scale: [l.direction.x, l.direction.y, l.direction.z, scale],
                intensity_cos_outer: [l.intensity.x, l.intensity.y, l.intensity.z, cos_outer],
            }
        })
        .collect()
}

/// Total power of the emitter table: emissive triangles and punctual lights (the weights of
/// [`build_emitters`], summed).
pub fn total_emitted_power(scene: &Scene) -> f64 {
    let triangles: f64 =
        scene.triangles.iter().map(|t| triangle_power(scene, t)).filter(|p| *p > 0.0 && p.is_finite()).sum();
    let radius = scene.bounding_radius() as f64;
    let punctual: f64 =
        scene.lights.iter().map(|l| punctual_power(l, radius)).filter(|p| *p > 0.0 && p.is_finite()).sum();
    triangles + punctual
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
    fn punctual_lights_join_the_table_by_power() {
        use crate::scene::{Material, Triangle};
        use glam::Vec3;
        let light = |kind, intensity: f32| PunctualLight {
            kind,
            position: Vec3::Y,
            direction: Vec3::NEG_Y,
            intensity: Vec3::splat(intensity),
            range: None,
            source: String::new(),
        };
        let (ci, co) = (0.3f32.cos(), 0.5f32.cos());
        let scene = Scene {
            name: "t".into(),
            // One emissive triangle of area 0.5 and radiance 2: power pi.
            triangles: vec![Triangle { p: [Vec3::ZERO, Vec3::X, Vec3::Z], n: None, material: 0 }],
            materials: vec![Material { emission: Vec3::splat(2.0), ..Material::lambertian("e", Vec3::ONE) }],
            camera: None,
            warnings: vec![],
            uvs: vec![],
            tangents: vec![],
            textures: vec![],
            lights: vec![
                light(LightKind::Point, 1.0),
                light(LightKind::Spot { cos_inner: ci, cos_outer: co }, 3.0),
                light(LightKind::Directional, 0.0), // no power: not in the table
                light(LightKind::Directional, 2.0),
            ],
            density_grids: vec![],
            bounds_min: Vec3::splat(-1.0),
            bounds_max: Vec3::splat(1.0),
        };
        let pi = std::f64::consts::PI;
        let r2 = 3.0; // bounding radius sqrt(3)
        let powers = [pi, 4.0 * pi, 2.0 * pi * 3.0 * (1.0 - 0.5 * (ci as f64 + co as f64)), pi * r2 * 2.0];
        let total: f64 = powers.iter().sum();
        let table = build_emitters(&scene, &[0]);
        let tags: Vec<u32> = table.iter().map(|e| e.tri).collect();
        let k = |kind: u32, i: u32| (kind << EMITTER_KIND_SHIFT) | i;
        assert_eq!(tags, vec![0, k(EMITTER_KIND_POINT, 0), k(EMITTER_KIND_SPOT, 1), k(EMITTER_KIND_DIRECTIONAL, 3)]);
        for (e, p) in table.iter().zip(powers) {
            assert!((e.pmf as f64 - p / total).abs() < 1e-6, "{e:?}: pmf {} vs {}", e.pmf, p / total);
        }
        let gpu = punctual_lights(&scene);
        assert_eq!(gpu.len(), 4);
        assert_eq!(gpu[1].direction_angle_scale[3], 1.0 / (ci - co));
        assert_eq!(gpu[1].intensity_cos_outer[3], co);
    }

    #[test]
    fn alias_table_single_and_uniform() {
        assert_eq!(alias_table(&[5.0]), vec![(1.0, 0, 1.0)]);
        let t = alias_table(&[1.0; 4]);
        assert!(t.iter().all(|&(q, _, p)| q == 1.0 && (p - 0.25).abs() < 1e-7));
    }
}
