//! The scene as the renderer sees it: world-space triangles with materials, a camera, warnings.
//! Built from glTF by [`gltf_loader`]; independent of Vulkan.

pub mod camera;
pub mod density_grid;
pub mod gltf_loader;
pub mod medium;
pub mod volume_scatter;

use glam::{Vec2, Vec3, Vec4};

pub use camera::{CameraFrame, PerspectiveCamera};
pub use gltf_loader::{load_gltf, load_gltf_bytes, LoadOptions};
pub use medium::{Medium, Phase};

/// One world-space triangle. Winding is counter-clockwise seen from the front (glTF's convention),
/// also after negative-determinant transforms (the loader reverses the winding there).
#[derive(Clone, Copy, Debug)]
pub struct Triangle {
    pub p: [Vec3; 3],
    /// Unit vertex normals, when the primitive has NORMAL.
    pub n: Option<[Vec3; 3]>,
    pub material: u32,
}

impl Triangle {
    /// Unnormalised geometric normal (v1 - v0) x (v2 - v0), of length twice the area.
    pub fn normal_scaled(&self) -> Vec3 {
        (self.p[1] - self.p[0]).cross(self.p[2] - self.p[0])
    }
    /// Whether a vertex normal lies more than 1e-4 rad from the line of the face normal (either
    /// side: the kernel turns shading normals to the geometric side). Degenerate triangles, never
    /// hit, and triangles without NORMAL have none.
    pub fn has_smooth_normals(&self) -> bool {
        // cos(1e-4)^2 = 1 - 1e-8, compared on squares (no square roots).
        const COS2_MIN: f64 = 1.0 - 1e-8;
        let Some(n) = self.n else { return false };
        let [a, b, c] = self.p.map(|p| p.as_dvec3());
        let f = (b - a).cross(c - a);
        let f2 = f.length_squared();
        f2 > 0.0
            && n.iter().any(|v| {
                let v = v.as_dvec3();
                let d = v.dot(f);
                d * d < COS2_MIN * v.length_squared() * f2
            })
    }
    pub fn area(&self) -> f32 {
        0.5 * self.normal_scaled().length()
    }
}

/// An 8-bit RGBA image as glTF stores it (row 0 at the top, uv (0, 0) its top-left corner), with its
/// sampler.
#[derive(Clone, Debug)]
pub struct Texture {
    pub name: String,
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[u8; 4]>,
    /// Colour data in sRGB encoding (baseColor, emissive) rather than linear (metallicRoughness).
    pub srgb: bool,
    /// glTF wrap modes per axis: 0 repeat, 1 clamp to edge, 2 mirrored repeat.
    pub wrap: [u32; 2],
    /// Magnification filter NEAREST (else bilinear).
    pub nearest: bool,
}

/// A material's use of a texture, with its KHR_texture_transform as a 2x3 matrix (rows):
/// u' = m[0] u + m[1] v + m[2], v' = m[3] u + m[4] v + m[5].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureRef {
    pub texture: u32,
    pub transform: [f32; 6],
}

impl TextureRef {
    pub const IDENTITY: [f32; 6] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
}

#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    /// Linear RGB baseColorFactor: diffuse albedo, metal F0, transmission tint.
    pub base_color: Vec3,
    /// glTF metallicFactor and roughnessFactor (alpha = roughness^2).
    pub metallic: f32,
    pub roughness: f32,
    /// emissiveFactor * KHR_materials_emissive_strength: radiance from the front face.
    pub emission: Vec3,
    pub double_sided: bool,
    /// KHR_materials_transmission factor (0: opaque).
    pub transmission: f32,
    /// KHR_materials_ior (1.5 when absent).
    pub ior: f32,
    /// Transmission without KHR_materials_volume (or thickness 0) is thin-walled, per the glTF spec.
    pub thin_walled: bool,
    /// baseColorTexture (multiplies base_color), through TEXCOORD_0.
    pub base_color_texture: Option<TextureRef>,
    /// metallicRoughnessTexture: blue multiplies metallic, green roughness (linear data).
    pub metallic_roughness_texture: Option<TextureRef>,
    /// emissiveTexture (multiplies the emission).
    pub emissive_texture: Option<TextureRef>,
    /// KHR_materials_volume absorption coefficient per unit length inside a solid transmissive mesh,
    /// sigma = -ln(attenuationColor) / attenuationDistance (0: none).
    pub attenuation: Vec3,
    /// normalTexture (tangent space, through TEXCOORD_0) and its scale.
    pub normal_texture: Option<TextureRef>,
    pub normal_scale: f32,
    /// KHR_materials_specular specularFactor: the weight of the dielectric specular layer (F0 0.04 GGX,
    /// or from the ior) over the diffuse of the non-metal (1 when absent; 0: a Lambertian base).
    pub specular: f32,
    /// KHR_materials_specular specularColorFactor: scales F0 of that layer.
    pub specular_color: Vec3,
    /// The participating medium inside (material `extras.medium`, src/scene/medium.rs, or
    /// `KHR_materials_volume_scatter`, src/scene/volume_scatter.rs).
    pub medium: Option<Medium>,
}

impl Material {
    /// A one-sided Lambertian material of albedo `base_color`: metallic 0, roughness 1, and no
    /// dielectric specular layer (KHR_materials_specular specularFactor 0), nothing else.
    pub fn lambertian(name: &str, base_color: Vec3) -> Material {
        Material {
            name: name.into(),
            base_color,
            metallic: 0.0,
            roughness: 1.0,
            emission: Vec3::ZERO,
            double_sided: false,
            transmission: 0.0,
            ior: 1.5,
            thin_walled: false,
            base_color_texture: None,
            metallic_roughness_texture: None,
            emissive_texture: None,
            attenuation: Vec3::ZERO,
            normal_texture: None,
            normal_scale: 1.0,
            specular: 0.0,
            specular_color: Vec3::ONE,
            medium: None,
        }
    }
    pub fn default_material() -> Material {
        // The glTF default material: baseColor 1, metallic 1, roughness 1.
        Material { metallic: 1.0, specular: 1.0, ..Material::lambertian("(glTF default material)", Vec3::ONE) }
    }
    /// The material's textures in the shader's slot order: baseColor, metallicRoughness, emissive.
    pub fn texture_slots(&self) -> [Option<TextureRef>; 4] {
        [self.base_color_texture, self.metallic_roughness_texture, self.emissive_texture, self.normal_texture]
    }
    /// The metallic factor can fall below 1 somewhere (the factor, or a metallicRoughness texture).
    fn has_nonmetal_part(&self) -> bool {
        self.metallic < 1.0 || self.metallic_roughness_texture.is_some()
    }
    /// Has glTF's dielectric specular layer over the diffuse (non-metal, not fully transmissive,
    /// specularFactor > 0).
    pub fn has_coat(&self) -> bool {
        self.has_nonmetal_part()
            && self.transmission < 1.0
            && self.specular > 0.0
            && self.specular_color.max_element() > 0.0
    }
    /// Has a GGX reflection lobe: a rough metal or a rough coat.
    pub fn has_rough_reflection(&self) -> bool {
        self.roughness > 0.0 && (self.metallic > 0.0 || self.has_coat())
    }
    /// Has a rough (GGX, Walter 2007) transmission lobe.
    pub fn has_rough_transmission(&self) -> bool {
        self.roughness > 0.0 && self.transmission > 0.0 && self.has_nonmetal_part()
    }
    /// Has a delta lobe: a mirror, smooth glass or a smooth coat (roughness 0), or glass of ior 1 at any
    /// roughness (index-matched: light goes straight through).
    pub fn is_specular(&self) -> bool {
        (self.roughness == 0.0 && (self.metallic > 0.0 || self.transmission > 0.0 || self.has_coat()))
            || (self.transmission > 0.0 && self.ior == 1.0)
    }
    /// Absorbs inside (KHR_materials_volume on a solid transmissive mesh).
    pub fn has_volume(&self) -> bool {
        self.transmission > 0.0 && !self.thin_walled && self.attenuation.max_element() > 0.0
    }
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}

/// The kind of a KHR_lights_punctual light, with a spot's cone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    Point,
    /// glTF's smooth falloff between the cosines of innerConeAngle and outerConeAngle.
    Spot {
        cos_inner: f32,
        cos_outer: f32,
    },
    Directional,
}

/// A KHR_lights_punctual light in world space. Units as the Mitsuba peer: 1 cd = 1 W/sr (point, spot),
/// 1 lux = 1 W/m^2 (directional); the node's scale changes neither intensity nor range (glTF spec).
#[derive(Clone, Debug, PartialEq)]
pub struct PunctualLight {
    pub kind: LightKind,
    /// The node's world translation (point, spot).
    pub position: Vec3,
    /// Unit direction the light travels: the node's world -Z (spot axis, directional light).
    pub direction: Vec3,
    /// colour x intensity: W/sr (point, spot on its axis) or W/m^2 (directional).
    pub intensity: Vec3,
    /// glTF `range` (None: infinite); light fades to 0 at it as the spec recommends.
    pub range: Option<f32>,
    /// e.g. "light 2 'Lamp' (node 5)", for messages.
    pub source: String,
}

#[derive(Clone, Debug)]
pub struct Scene {
    /// Where the scene came from (file path or "default Cornell box"), used in messages.
    pub name: String,
    pub triangles: Vec<Triangle>,
    pub materials: Vec<Material>,
    /// The glTF camera chosen, or None to frame the bounds automatically.
    pub camera: Option<PerspectiveCamera>,
    /// One line per unsupported feature the scene uses.
    pub warnings: Vec<String>,
    /// TEXCOORD_0 per triangle vertex, parallel to `triangles` (empty when no material is textured).
    pub uvs: Vec<[Vec2; 3]>,
    /// Tangents (xyz, w = bitangent sign) per triangle vertex, parallel to `triangles`, from TANGENT or
    /// generated with MikkTSpace (empty unless a material uses a normal map).
    pub tangents: Vec<[Vec4; 3]>,
    pub textures: Vec<Texture>,
    /// KHR_lights_punctual lights of the node tree, in depth-first order.
    pub lights: Vec<PunctualLight>,
    pub bounds_min: Vec3,
    pub bounds_max: Vec3,
    /// Density grids of heterogeneous media: the material whose medium each one multiplies
    /// (src/scene/density_grid.rs). Empty in scenes without them.
    pub density_grids: Vec<MaterialGrid>,
}

/// A material's density grid (`extras.medium.density`), placed in the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialGrid {
    pub material: u32,
    pub grid: density_grid::DensityGrid,
}

/// The axis-aligned bounds (min, max) of the triangles' vertices (infinite, inverted for none).
pub fn triangle_bounds<'a>(triangles: impl IntoIterator<Item = &'a Triangle>) -> (Vec3, Vec3) {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for t in triangles {
        for p in t.p {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    (lo, hi)
}

impl Scene {
    /// A scene of `triangles` alone (no textures, UVs, tangents, lights or warnings), bounded by them:
    /// what tests and generators build in code.
    pub fn from_triangles(
        name: &str,
        triangles: Vec<Triangle>,
        materials: Vec<Material>,
        camera: Option<PerspectiveCamera>,
    ) -> Scene {
        let (bounds_min, bounds_max) = triangle_bounds(&triangles);
        Scene {
            name: name.to_string(),
            triangles,
            materials,
            camera,
            warnings: vec![],
            uvs: vec![],
            tangents: vec![],
            textures: vec![],
            lights: vec![],
            bounds_min,
            bounds_max,
            density_grids: vec![],
        }
    }

    /// Whether any triangle's vertex normals bend its shading away from its face
    /// (`Triangle::has_smooth_normals`). Flat-shaded meshes that carry NORMAL (the Cornell box, most
    /// CAD exports) shade the same without them, up to rounding, so the megakernel leaves
    /// interpolated normals out for them.
    pub fn has_smooth_vertex_normals(&self) -> bool {
        self.triangles.iter().any(Triangle::has_smooth_normals)
    }

    /// The largest extent of the scene's bounds (at least the smallest positive f32): the scale of
    /// the kernel's ray-origin offsets (`Globals::scene`, shaders/geometry/ray.glsl).
    pub fn ray_offset_scale(&self) -> f32 {
        (self.bounds_max - self.bounds_min).max_element().max(f32::MIN_POSITIVE)
    }

    /// The radius of the bounding sphere of the triangles' bounds (pbrt-v3's scene radius, which a
    /// directional light's power is taken over).
    pub fn bounding_radius(&self) -> f32 {
        0.5 * (self.bounds_max - self.bounds_min).length()
    }

    pub fn emissive_triangle_count(&self) -> usize {
        self.triangles.iter().filter(|t| self.materials[t.material as usize].is_emissive() && t.area() > 0.0).count()
    }

    /// A hash of what the renderer sees of the scene (triangles, normals, materials, textures, UVs,
    /// tangents, the camera), as 16 hex digits: equal for the same content in another file or format,
    /// different when any of it changes. Shard records carry it so `merge` refuses other scenes.
    pub fn content_hash(&self) -> String {
        let mut h = blake3::Hasher::new();
        let mut buf: Vec<u8> = Vec::with_capacity(1 << 16);
        for t in &self.triangles {
            buf.extend_from_slice(bytemuck::cast_slice(&t.p));
            match &t.n {
                Some(n) => buf.extend_from_slice(bytemuck::cast_slice(n)),
                None => buf.push(0),
            }
            buf.extend_from_slice(&t.material.to_le_bytes());
            if buf.len() >= 1 << 16 {
                h.update(&buf);
                buf.clear();
            }
        }
        h.update(&buf);
        h.update(bytemuck::cast_slice(&self.uvs));
        h.update(bytemuck::cast_slice(&self.tangents));
        for t in &self.textures {
            h.update(format!("{} {} {} {:?} {}", t.width, t.height, t.srgb, t.wrap, t.nearest).as_bytes());
            h.update(bytemuck::cast_slice(&t.texels));
        }
        // Debug formatting of f32 round-trips, so this covers every material field exactly.
        // (Without the medium field where there is none: scenes without media keep the hash they had.)
        h.update(
            format!(
                "{:?}",
                self.materials
                    .iter()
                    .map(|m| Material { name: String::new(), medium: None, ..m.clone() })
                    .collect::<Vec<_>>()
            )
            .replace(", medium: None", "")
            .as_bytes(),
        );
        // Only scenes with punctual lights hash them (the hash of every other scene is unchanged).
        if !self.lights.is_empty() {
            let lights: Vec<_> =
                self.lights.iter().map(|l| PunctualLight { source: String::new(), ..l.clone() }).collect();
            h.update(format!("{lights:?}").as_bytes());
        }
        for m in self.materials.iter().filter_map(|m| m.medium.as_ref()) {
            h.update(format!("{m:?}").as_bytes());
        }
        // Only scenes with density grids hash them.
        for g in &self.density_grids {
            h.update(
                format!("{} {} {:?} {:?}", g.material, g.grid.dims, g.grid.grid_from_world, g.grid.name).as_bytes(),
            );
            h.update(bytemuck::cast_slice(&g.grid.data));
        }
        if let Some(c) = &self.camera {
            h.update(format!("{:?} {:?} {:?} {:?}", c.eye, c.forward, c.up, c.yfov).as_bytes());
        }
        h.finalize().to_hex()[..16].to_string()
    }

    /// The camera for a film of `width` x `height`, and a line saying where it came from.
    pub fn camera_frame(&self, width: u32, height: u32) -> (CameraFrame, String) {
        match &self.camera {
            Some(c) => (c.frame(width, height), c.source.clone()),
            None => camera::frame_bounds(self.bounds_min, self.bounds_max, width, height),
        }
    }
}

/// The default scene: the Cornell box of the shared Mitsuba reference, authored in assets/cornell.
pub const DEFAULT_SCENE_GLTF: &[u8] = include_bytes!("../../assets/cornell/cornell.gltf");
pub const DEFAULT_SCENE_NAME: &str = "default scene (assets/cornell/cornell.gltf)";

pub fn default_scene(opts: &LoadOptions) -> anyhow::Result<Scene> {
    load_gltf_bytes(DEFAULT_SCENE_GLTF, DEFAULT_SCENE_NAME, None, opts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_normals_that_bend_the_shading_count_as_smooth() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y]; // face normal +Z
        let tri = |n: Option<[Vec3; 3]>| Triangle { p, n, material: 0 };
        assert!(!tri(None).has_smooth_normals());
        assert!(!tri(Some([Vec3::Z; 3])).has_smooth_normals());
        // Flipped (authored for the other side) is still flat; 5e-5 rad off is rounding.
        assert!(!tri(Some([-Vec3::Z, Vec3::Z, Vec3::new(5e-5, 0.0, 1.0).normalize()])).has_smooth_normals());
        assert!(tri(Some([Vec3::Z, Vec3::Z, Vec3::new(2e-4, 0.0, 1.0).normalize()])).has_smooth_normals());
        assert!(tri(Some([Vec3::new(0.3, 0.0, 1.0).normalize(); 3])).has_smooth_normals());
        // Degenerate: never hit.
        let line = Triangle { p: [Vec3::ZERO, Vec3::X, 2.0 * Vec3::X], n: Some([Vec3::Y; 3]), material: 0 };
        assert!(!line.has_smooth_normals());
    }
}
