//! Participating media: the homogeneous medium a closed mesh encloses, from its material's
//! `extras.medium` (explicit coefficients, what references use):
//!
//! ```json
//! "extras": { "medium": { "sigma_a": [r, g, b], "sigma_s": [r, g, b], "emission": [r, g, b],
//!                         "phase": { "type": "isotropic" } | { "type": "hg", "g": G } | { "type": "rayleigh" },
//!                         "density": { "uri": "FILE.vdb", "grid": "density" }, "scale": S } }
//! ```
//!
//! Coefficients are per unit length of the scene (inverse scene units); `scale` (default 1) multiplies
//! all three. `emission` is the volume's source term j: the radiance a ray gains per unit length,
//! dL/ds = -σt L + σs ∫ p L_i + j, so a purely absorbing, emitting slab of depth d shows
//! j (1 - e^(-σa d)) / σa. The mesh's material still gives the boundary: `KHR_materials_transmission`
//! 1 with `KHR_materials_ior` 1 is an invisible, index-matched boundary (crossed without a path
//! vertex), ior 1.5 a glass container. A material with a medium is never thin-walled.
//! `KHR_materials_volume` alone stays absorption only (FEATURE_VOLUME) unless the scene has media, in
//! which case its σa becomes a medium too, so that one tracker follows every interior.
//!
//! `density` (optional) names an OpenVDB float grid (`uri` relative to the glTF file, `grid` its name,
//! default "density") whose value multiplies all three coefficients, placed by the node of the mesh
//! that carries the material (src/scene/density_grid.rs); the loader reads it ([`DensitySpec`]).

use anyhow::{anyhow, bail, Result};
use glam::Vec3;

use super::{Material, Scene};

/// A phase function: the angular distribution of scattered light (normalised over the sphere).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    Isotropic,
    /// Henyey–Greenstein with mean cosine g, |g| < 1 (g > 0 scatters forward).
    HenyeyGreenstein(f32),
    /// Rayleigh: 3/(16π) (1 + cos²θ).
    Rayleigh,
}

impl Phase {
    /// The shader's phase code (shaders/media/phase.glsl PHASE_*).
    pub fn code(self) -> u32 {
        match self {
            Phase::Isotropic => 0,
            Phase::HenyeyGreenstein(_) => 1,
            Phase::Rayleigh => 2,
        }
    }
    pub fn g(self) -> f32 {
        match self {
            Phase::HenyeyGreenstein(g) => g,
            _ => 0.0,
        }
    }
}

/// A homogeneous medium: absorption, scattering and emission coefficients (scale applied).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Medium {
    pub sigma_a: Vec3,
    pub sigma_s: Vec3,
    pub emission: Vec3,
    pub phase: Phase,
}

impl Medium {
    pub fn sigma_t(&self) -> Vec3 {
        self.sigma_a + self.sigma_s
    }
    /// The absorption-only medium of `KHR_materials_volume` (σa from the attenuation).
    pub fn absorbing(sigma_a: Vec3) -> Medium {
        Medium { sigma_a, sigma_s: Vec3::ZERO, emission: Vec3::ZERO, phase: Phase::Isotropic }
    }
}

/// Parse a material's extras (the raw JSON, if any) for `medium`. `what` names the file and material
/// for errors, e.g. "scene.gltf: material 'fog'".
pub fn parse_medium_extras(extras: Option<&str>, what: &str) -> Result<Option<Medium>> {
    let Some(raw) = extras else { return Ok(None) };
    let v: serde_json::Value =
        serde_json::from_str(raw).map_err(|e| anyhow!("{what}: extras are not valid JSON: {e}"))?;
    match v.get("medium") {
        None => Ok(None),
        Some(m) => parse_medium(m).map(Some).map_err(|e| anyhow!("{what}: extras.medium: {e}")),
    }
}

/// `extras.medium.density`: the OpenVDB file (relative to the glTF file) and the float grid in it.
#[derive(Clone, Debug, PartialEq)]
pub struct DensitySpec {
    pub uri: String,
    pub grid: String,
}

/// The density grid a material's `extras.medium` names, if any (errors as [`parse_medium_extras`]).
pub fn parse_density_extras(extras: Option<&str>, what: &str) -> Result<Option<DensitySpec>> {
    let Some(raw) = extras else { return Ok(None) };
    let v: serde_json::Value =
        serde_json::from_str(raw).map_err(|e| anyhow!("{what}: extras are not valid JSON: {e}"))?;
    match v.get("medium").and_then(|m| m.get("density")) {
        None => Ok(None),
        Some(d) => parse_density(d).map(Some).map_err(|e| anyhow!("{what}: extras.medium: {e}")),
    }
}

fn parse_density(d: &serde_json::Value) -> Result<DensitySpec> {
    let o = d.as_object().ok_or_else(|| anyhow!("density must be an object {{\"uri\": FILE, \"grid\": NAME}}"))?;
    for key in o.keys() {
        if !["uri", "grid"].contains(&key.as_str()) {
            bail!("density: unknown key '{key}' (known: uri, grid)");
        }
    }
    let uri = o
        .get("uri")
        .and_then(|u| u.as_str())
        .filter(|u| !u.is_empty())
        .ok_or_else(|| anyhow!("density needs a file name \"uri\""))?;
    let grid = match o.get("grid") {
        None => "density",
        Some(g) => g.as_str().ok_or_else(|| anyhow!("density: \"grid\" must be a string"))?,
    };
    Ok(DensitySpec { uri: uri.to_string(), grid: grid.to_string() })
}

fn rgb(m: &serde_json::Map<String, serde_json::Value>, key: &str) -> Result<Vec3> {
    let Some(v) = m.get(key) else { return Ok(Vec3::ZERO) };
    let a = v.as_array().filter(|a| a.len() == 3).ok_or_else(|| anyhow!("{key} must be an array of 3 numbers"))?;
    let mut c = [0f32; 3];
    for (k, x) in a.iter().enumerate() {
        let x = x.as_f64().ok_or_else(|| anyhow!("{key} must be an array of 3 numbers"))?;
        if !x.is_finite() || x < 0.0 || x > f32::MAX as f64 {
            bail!("{key}[{k}] = {x}: coefficients must be finite and non-negative");
        }
        c[k] = x as f32;
    }
    Ok(Vec3::from(c))
}

fn parse_medium(v: &serde_json::Value) -> Result<Medium> {
    let m = v.as_object().ok_or_else(|| anyhow!("must be an object"))?;
    for key in m.keys() {
        if !["sigma_a", "sigma_s", "emission", "phase", "scale", "density"].contains(&key.as_str()) {
            bail!("unknown key '{key}' (known: sigma_a, sigma_s, emission, phase, scale, density)");
        }
    }
    if let Some(d) = m.get("density") {
        parse_density(d)?;
    }
    let scale = match m.get("scale") {
        None => 1.0,
        Some(s) => {
            let s = s.as_f64().ok_or_else(|| anyhow!("scale must be a number"))?;
            if !s.is_finite() || s < 0.0 || s > f32::MAX as f64 {
                bail!("scale = {s} must be finite and non-negative");
            }
            s as f32
        }
    };
    let phase = match m.get("phase") {
        None => Phase::Isotropic,
        Some(p) => {
            let t = p.get("type").and_then(|t| t.as_str()).ok_or_else(|| anyhow!("phase needs a \"type\""))?;
            match t {
                "isotropic" => Phase::Isotropic,
                "rayleigh" => Phase::Rayleigh,
                "hg" => {
                    let g = p
                        .get("g")
                        .and_then(|g| g.as_f64())
                        .ok_or_else(|| anyhow!("phase \"hg\" needs a number \"g\""))?;
                    if g.is_nan() || g.abs() >= 1.0 {
                        bail!("phase hg: g = {g} must satisfy |g| < 1");
                    }
                    Phase::HenyeyGreenstein(g as f32)
                }
                other => bail!("unknown phase type '{other}' (known: isotropic, hg, rayleigh)"),
            }
        }
    };
    let medium = Medium {
        sigma_a: rgb(m, "sigma_a")? * scale,
        sigma_s: rgb(m, "sigma_s")? * scale,
        emission: rgb(m, "emission")? * scale,
        phase,
    };
    if !(medium.sigma_t().is_finite() && medium.emission.is_finite()) {
        bail!("the coefficients times scale overflow");
    }
    Ok(medium)
}

/// The media table's flags (shaders/media/tracking.glsl MEDIUM_FLAG_*).
pub const MEDIUM_FLAG_INTERIOR: u32 = 1;
pub const MEDIUM_FLAG_NULL: u32 = 2;
/// Flags bits from here on: the medium's density grid + 1 (shaders/media/tracking.glsl medium_grid).
pub const MEDIUM_GRID_SHIFT: u32 = 8;
/// Nested interiors the shader tracks (shaders/media/tracking.glsl MEDIUM_STACK_SIZE).
pub const MEDIUM_STACK_SIZE: usize = 4;

impl Material {
    /// Bounds an interior the tracker follows: a medium, or any solid transmissive mesh (its inside is
    /// clear, or absorbing with KHR_materials_volume), so that glass inside a medium is not filled by it.
    pub fn has_interior(&self) -> bool {
        self.medium.is_some() || (self.transmission > 0.0 && !self.thin_walled)
    }
    /// The medium inside: the explicit one, or KHR_materials_volume's absorption, or clear.
    pub fn interior_medium(&self) -> Medium {
        self.medium.unwrap_or(Medium::absorbing(if self.has_volume() { self.attenuation } else { Vec3::ZERO }))
    }
    /// An invisible, index-matched boundary (transmission 1, ior 1, white, untextured, not emissive):
    /// light passes unchanged, so paths cross it without a vertex.
    pub fn is_null_boundary(&self) -> bool {
        self.has_interior()
            && !self.is_emissive()
            && self.transmission >= 1.0
            && self.ior == 1.0
            && self.metallic == 0.0
            && self.base_color == Vec3::ONE
            && self.texture_slots().iter().all(Option::is_none)
    }
}

/// Per material, three texels of the media table (sigma_a + flags, sigma_s + phase, emission + g;
/// the flags name the material's density grid, an index into `scene.density_grids`).
pub fn media_texels(scene: &Scene) -> Vec<[f32; 4]> {
    let mut t = Vec::with_capacity(3 * scene.materials.len());
    for (i, m) in scene.materials.iter().enumerate() {
        let md = m.interior_medium();
        let grid = scene.density_grids.iter().position(|g| g.material as usize == i);
        let flags = if m.has_interior() { MEDIUM_FLAG_INTERIOR } else { 0 }
            | if m.is_null_boundary() { MEDIUM_FLAG_NULL } else { 0 }
            | grid.map_or(0, |g| (g as u32 + 1) << MEDIUM_GRID_SHIFT);
        t.push([md.sigma_a.x, md.sigma_a.y, md.sigma_a.z, f32::from_bits(flags)]);
        t.push([md.sigma_s.x, md.sigma_s.y, md.sigma_s.z, f32::from_bits(md.phase.code())]);
        t.push([md.emission.x, md.emission.y, md.emission.z, md.phase.g()]);
    }
    t
}

/// The interiors that contain `p`, outermost first (at most [`MEDIUM_STACK_SIZE`], the innermost
/// kept): per material with an interior, the parity of the crossings of a ray from `p` with its
/// triangles (closed meshes), ordered by the volume of their bounds, largest first.
pub fn interiors_containing(scene: &Scene, p: Vec3) -> Vec<u32> {
    // A direction unlikely to run along an edge of authored geometry.
    let d = Vec3::new(0.37139068, 0.557_086, 0.742_781_4);
    let n = scene.materials.len();
    let mut crossings = vec![0u32; n];
    let mut lo = vec![Vec3::splat(f32::INFINITY); n];
    let mut hi = vec![Vec3::splat(f32::NEG_INFINITY); n];
    let interior: Vec<bool> = scene.materials.iter().map(Material::has_interior).collect();
    for t in &scene.triangles {
        let m = t.material as usize;
        if !interior[m] {
            continue;
        }
        for v in t.p {
            lo[m] = lo[m].min(v);
            hi[m] = hi[m].max(v);
        }
        // Möller–Trumbore, t > 0.
        let (e1, e2) = (t.p[1] - t.p[0], t.p[2] - t.p[0]);
        let pv = d.cross(e2);
        let det = e1.dot(pv);
        if det.abs() < 1e-20 {
            continue;
        }
        let s = p - t.p[0];
        let u = s.dot(pv) / det;
        let q = s.cross(e1);
        let v = d.dot(q) / det;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && e2.dot(q) / det > 0.0 {
            crossings[m] += 1;
        }
    }
    let mut inside: Vec<u32> = (0..n as u32).filter(|&m| crossings[m as usize] % 2 == 1).collect();
    let volume = |m: u32| (hi[m as usize] - lo[m as usize]).max(Vec3::ZERO).element_product();
    inside.sort_by(|&a, &b| volume(b).total_cmp(&volume(a)));
    let skip = inside.len().saturating_sub(MEDIUM_STACK_SIZE);
    inside.split_off(skip)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Option<Medium>> {
        parse_medium_extras(Some(s), "f.gltf: material 'm'")
    }

    #[test]
    fn parses_and_scales() {
        let m = parse(r#"{"medium": {"sigma_a": [1, 2, 3], "sigma_s": [0.5, 0, 0], "phase": {"type": "hg", "g": 0.7}, "scale": 2}}"#)
            .unwrap()
            .unwrap();
        assert_eq!(m.sigma_a, Vec3::new(2.0, 4.0, 6.0));
        assert_eq!(m.sigma_s, Vec3::new(1.0, 0.0, 0.0));
        assert_eq!(m.phase, Phase::HenyeyGreenstein(0.7));
        assert_eq!(parse(r#"{"other": 1}"#).unwrap(), None);
        assert_eq!(parse_medium_extras(None, "x").unwrap(), None);
        let d = parse_density_extras(Some(r#"{"medium": {"density": {"uri": "s.vdb"}}}"#), "x").unwrap();
        assert_eq!(d, Some(DensitySpec { uri: "s.vdb".into(), grid: "density".into() }));
    }

    #[test]
    fn bad_values_are_errors_naming_the_material() {
        for (json, needle) in [
            (r#"{"medium": {"sigma_a": [-1, 0, 0]}}"#, "non-negative"),
            (r#"{"medium": {"sigma_s": [1, 0]}}"#, "3 numbers"),
            (r#"{"medium": {"phase": {"type": "hg", "g": 1.0}}}"#, "|g| < 1"),
            (r#"{"medium": {"phase": {"type": "hg", "g": -1.5}}}"#, "|g| < 1"),
            (r#"{"medium": {"phase": {"type": "mie"}}}"#, "unknown phase type 'mie'"),
            (r#"{"medium": {"scale": -2}}"#, "scale"),
            (r#"{"medium": {"sigma_t": [1, 1, 1]}}"#, "unknown key 'sigma_t'"),
            (r#"{"medium": 3}"#, "object"),
            (r#"{"medium": {"density": "smoke.vdb"}}"#, "density must be an object"),
            (r#"{"medium": {"density": {"grid": "density"}}}"#, "\"uri\""),
            (r#"{"medium": {"density": {"uri": "a.vdb", "grid": 3}}}"#, "must be a string"),
            (r#"{"medium": {"density": {"uri": "a.vdb", "file": "b"}}}"#, "unknown key 'file'"),
        ] {
            let e = parse(json).unwrap_err().to_string();
            assert!(e.contains("f.gltf: material 'm'") && e.contains(needle), "{json}: {e}");
        }
    }
}
