//! The scene on the device: only the buffers the scene's features need, and the feature set that
//! specialises the megakernel.

use std::sync::Arc;
use std::time::Duration;

use anyhow::Result;
use glam::Vec3;

use crate::bvh::SceneBvh;
use crate::env_map::EnvLight;
use crate::gpu_types::{
    GpuEmitter, GpuMaterial, GpuTexture, EMITTER_KIND_TRIANGLE, MATERIAL_FLAG_DOUBLE_SIDED, MATERIAL_FLAG_THIN_WALLED,
};
use crate::inline_scene::InlineScene;
use crate::lights::{build_emitters, punctual_lights};
use crate::scene::Scene;
use crate::scene::TextureRef;
use crate::shaders::{Feature, FeatureSet};
use crate::vk::{Buffer, Context, SceneAccel};
use ash::vk::Format;

/// What lights the scene besides its emissive triangles: a constant background (`--background`) or
/// an environment map (`--env`), never both.
#[derive(Clone, Debug, Default)]
pub struct Lighting {
    pub background: Vec3,
    pub env: Option<EnvLight>,
}

impl From<Vec3> for Lighting {
    fn from(background: Vec3) -> Lighting {
        Lighting { background, env: None }
    }
}

/// The environment map on the device: texels with their cell pmf, and the alias table.
pub struct GpuEnvMap {
    pub texels: Buffer,
    pub alias: Buffer,
    pub width: u32,
    pub height: u32,
}

/// Figures about the scene for summaries and benchmarks.
#[derive(Clone, Debug, Default)]
pub struct SceneStats {
    pub triangles: usize,
    pub emissive_triangles: usize,
    pub materials: usize,
    pub bvh_nodes: usize,
    /// Triangle references in the BVH's leaves: the triangles, plus the extra references spatial
    /// splits gave large triangles.
    pub bvh_references: usize,
    pub bvh_build_time: Duration,
    pub device_bytes: u64,
}

pub struct GpuScene {
    pub features: FeatureSet,
    pub stats: SceneStats,
    pub bvh_nodes: Buffer,
    pub tri_verts: Buffer,
    /// The root node (node 0) as it is uploaded, for the globals' copy.
    pub bvh_root: [[u32; 4]; 5],
    pub tri_normals: Option<Buffer>,
    pub materials: Buffer,
    pub emitters: Option<Buffer>,
    pub emitter_count: u32,
    /// With punctual lights in the emitter table: the lights (GpuPunctualLight).
    pub punctual_lights: Option<Buffer>,
    /// Scene triangles.
    pub triangle_count: u32,
    /// BVH slots: one per triangle reference, more than `triangle_count` where spatial splits gave a
    /// triangle several.
    pub slot_count: u32,
    /// With textures: the texture table, the texels, and TEXCOORD_0 per triangle vertex.
    pub textures: Option<(Option<Buffer>, Buffer, Buffer, Buffer)>,
    /// With the dielectric coat: its albedo tables (src/bsdf_tables/).
    pub coat_albedo: Option<Buffer>,
    /// Light-selection probability of each BVH slot's triangle, for MIS; kept on the host and
    /// uploaded only by integrators that need it.
    pub light_pmf_per_triangle: Vec<f32>,
    /// With the ray-query traversal (the context has ray queries enabled): the driver's acceleration
    /// structure over the same triangles, in BVH order.
    pub accel: Option<SceneAccel>,
    /// The scene data the kernel is compiled with: the triangles with the inline traversal
    /// (`Feature::InlineTriangles`), the materials and light records where those are few.
    pub inline: InlineScene,
    /// With `--env`: the map's buffers.
    pub env_map: Option<GpuEnvMap>,
    /// Globals.env: radiance scale, cos and sin of the rotation, probability of choosing the
    /// environment over the emitter table.
    pub env_params: [f32; 4],
    /// Per emitter (emitter-table order): its LightBounds and its record's `tri` (a triangle in BVH
    /// order, or a kind-tagged punctual light), from which `--light-sampler bvh` builds the light BVH.
    /// None for an infinite (directional) light, which is chosen beside the tree.
    pub light_bounds: Vec<Option<crate::light_bvh::LightBounds>>,
    pub emitter_triangles: Vec<u32>,
    /// Per BVH slot: the emitter-table index of its triangle, u32::MAX where it does not emit.
    pub emitter_of_slot: Vec<u32>,
}

/// The features the scene needs, and the BVH over it (built once, used for upload and tests).
pub fn scene_features(scene: &Scene, emitters: &[GpuEmitter], lighting: &Lighting) -> FeatureSet {
    let mut f = FeatureSet::new();
    if emitters.iter().any(is_triangle_record) {
        f.insert(Feature::EmissiveTriangles);
    }
    if emitters.iter().any(|e| !is_triangle_record(e)) {
        f.insert(Feature::PunctualLights);
    }
    if lighting.env.is_some() {
        f.insert(Feature::EnvMap);
    } else if lighting.background.max_element() > 0.0 {
        f.insert(Feature::Background);
    }
    if scene.has_smooth_vertex_normals() {
        f.insert(Feature::VertexNormals);
    }
    // Only materials a triangle uses count.
    let mut used = vec![false; scene.materials.len()];
    for t in &scene.triangles {
        used[t.material as usize] = true;
    }
    if scene.materials.iter().zip(&used).any(|(m, &u)| u && m.is_specular()) {
        f.insert(Feature::Specular);
    }
    if scene.materials.iter().zip(&used).any(|(m, &u)| u && m.has_rough_reflection()) {
        f.insert(Feature::Microfacet);
    }
    if scene.materials.iter().zip(&used).any(|(m, &u)| u && m.has_rough_transmission()) {
        f.insert(Feature::RoughGlass);
    }
    if scene.materials.iter().zip(&used).any(|(m, &u)| u && m.has_coat()) {
        f.insert(Feature::Coat);
    }
    if scene.materials.iter().zip(&used).any(|(m, &u)| u && m.medium.is_some()) {
        f.insert(Feature::Media); // (absorbing glass then is a medium too: no Volume)
        if scene.density_grids.iter().any(|g| used[g.material as usize]) {
            f.insert(Feature::MediaGrid);
        }
    } else if scene.materials.iter().zip(&used).any(|(m, &u)| u && m.has_volume()) {
        f.insert(Feature::Volume);
    }
    if !scene.tangents.is_empty() && scene.materials.iter().zip(&used).any(|(m, &u)| u && m.normal_texture.is_some()) {
        f.insert(Feature::NormalMap);
    }
    if !scene.uvs.is_empty()
        && scene.materials.iter().zip(&used).any(|(m, &u)| u && m.texture_slots().iter().any(Option::is_some))
    {
        f.insert(Feature::Textures);
    }
    f
}

/// An emitter-table record of an emissive triangle (not a punctual light).
fn is_triangle_record(e: &GpuEmitter) -> bool {
    e.kind() == EMITTER_KIND_TRIANGLE
}

/// The coat albedo tables as a storage buffer.
pub fn coat_albedo_buffer(ctx: &Arc<Context>) -> Result<Buffer> {
    Buffer::texels_with_data(
        ctx,
        "coat albedo tables",
        bytemuck::cast_slice(crate::bsdf_tables::coat_albedo_table()),
        Format::R32_UINT,
    )
}

/// The environment's buffers (with `--env`) and its globals: scale, rotation, selection probability.
fn upload_environment(ctx: &Arc<Context>, scene: &Scene, lighting: &Lighting) -> Result<(Option<GpuEnvMap>, [f32; 4])> {
    let radius = 0.5 * (scene.bounds_max - scene.bounds_min).length() as f64;
    let emitter_power = crate::lights::total_emitted_power(scene);
    let Some(env) = &lighting.env else {
        let power = crate::lights::environment_power(crate::lights::luminance(lighting.background) as f64, radius);
        let p_env = crate::lights::env_selection_probability(power, emitter_power);
        return Ok((None, [1.0, 1.0, 0.0, p_env]));
    };
    let (map, reduced) = env.map.fit_to(ctx.limits.max_texel_buffer_elements);
    if reduced {
        eprintln!(
            "warning: {}: the environment map's {}x{} texels exceed this device's largest texel buffer ({} texels); it is box-filtered to {}x{} for lookup and sampling",
            env.map.path.display(),
            env.map.width,
            env.map.height,
            ctx.limits.max_texel_buffer_elements,
            map.width,
            map.height
        );
    }
    let tables = map.tables();
    let power = crate::lights::environment_power(env.scale as f64 * tables.mean_luminance, radius);
    let p_env = crate::lights::env_selection_probability(power, emitter_power);
    let (s, c) = env.rotate_deg.to_radians().sin_cos();
    let gpu = GpuEnvMap {
        texels: Buffer::texels_with_data(
            ctx,
            "environment texels",
            bytemuck::cast_slice(&tables.texels),
            Format::R32G32B32A32_UINT,
        )?,
        alias: Buffer::texels_with_data(
            ctx,
            "environment alias table",
            bytemuck::cast_slice(&tables.alias),
            Format::R32G32_UINT,
        )?,
        width: map.width,
        height: map.height,
    };
    Ok((Some(gpu), [env.scale, c, s, p_env]))
}

impl GpuScene {
    /// The traversal the scene was uploaded for: "ray-query", "inline" (every triangle compiled into
    /// the kernel) or "cwbvh".
    pub fn traversal_name(&self) -> &'static str {
        if self.accel.is_some() {
            "ray-query"
        } else if self.inline.triangles.is_some() {
            "inline"
        } else {
            "cwbvh"
        }
    }

    /// Every scene buffer on the device with its size in bytes (what `device_bytes` sums).
    pub fn buffer_sizes(&self) -> Vec<(String, u64)> {
        let mut v: Vec<&Buffer> = vec![&self.bvh_nodes, &self.tri_verts, &self.materials];
        v.extend(self.tri_normals.iter());
        v.extend(self.emitters.iter());
        v.extend(self.punctual_lights.iter());
        v.extend(self.coat_albedo.iter());
        if let Some(e) = &self.env_map {
            v.extend([&e.texels, &e.alias]);
        }
        if let Some((tangents, table, texels, uvs)) = &self.textures {
            v.extend(tangents.iter());
            v.extend([table, texels, uvs]);
        }
        v.into_iter().map(|b| (b.name.clone(), b.size)).collect()
    }

    pub fn upload(ctx: &Arc<Context>, scene: &Scene, lighting: impl Into<Lighting>) -> Result<GpuScene> {
        let lighting: Lighting = lighting.into();
        let bvh = SceneBvh::build(&scene.triangles);
        let emitters = build_emitters(scene, &bvh.order);
        let mut features = scene_features(scene, &emitters, &lighting);
        let (env_map, env_params) = upload_environment(ctx, scene, &lighting)?;

        // Triangle i in BVH order: three vec4 (xyz: its vertices here, for the ray-query structure; the
        // edges replace the last two below; w of the first = material index bits, of the second = the
        // slots in its plane, SceneBvh::coplanar_masks; the ray-query traversal, which tests every
        // candidate, does not read them: there only the slot itself).
        let coplanar = if ctx.limits.ray_query {
            vec![1 << 16; bvh.order.len()]
        } else {
            bvh.coplanar_masks(scene.ray_offset_scale())
        };
        let mut verts: Vec<[f32; 4]> = Vec::with_capacity(bvh.order.len() * 3);
        for (slot, &orig) in bvh.order.iter().enumerate() {
            let t = &scene.triangles[orig as usize];
            verts.push([t.p[0].x, t.p[0].y, t.p[0].z, f32::from_bits(t.material)]);
            verts.push([t.p[1].x, t.p[1].y, t.p[1].z, f32::from_bits(coplanar[slot])]);
            verts.push([t.p[2].x, t.p[2].y, t.p[2].z, 0.0]);
        }
        let tri_normals = if features.contains(&Feature::VertexNormals) {
            let mut normals: Vec<[f32; 4]> = Vec::with_capacity(bvh.order.len() * 3);
            for &orig in &bvh.order {
                let t = &scene.triangles[orig as usize];
                // Primitives without NORMAL get their face normal at each vertex.
                let face = t.normal_scaled().normalize_or_zero();
                let n = t.n.unwrap_or([face; 3]);
                for v in n {
                    normals.push([v.x, v.y, v.z, 0.0]);
                }
            }
            Some(Buffer::texels_with_data(
                ctx,
                "triangle normals",
                bytemuck::cast_slice(&normals),
                Format::R32G32B32A32_UINT,
            )?)
        } else {
            None
        };
        let materials: Vec<GpuMaterial> = scene
            .materials
            .iter()
            .map(|m| GpuMaterial {
                base_color: [m.base_color.x, m.base_color.y, m.base_color.z, 1.0],
                emission: [m.emission.x, m.emission.y, m.emission.z, m.transmission],
                params: [
                    m.metallic,
                    m.roughness,
                    f32::from_bits(
                        if m.double_sided { MATERIAL_FLAG_DOUBLE_SIDED } else { 0 }
                            | if m.thin_walled { MATERIAL_FLAG_THIN_WALLED } else { 0 },
                    ),
                    m.ior,
                ],
                tex: {
                    let slot = |k: usize| f32::from_bits(m.texture_slots()[k].map(|t| t.texture).unwrap_or(u32::MAX));
                    [slot(0), slot(1), slot(2), slot(3)]
                },
                volume: [m.attenuation.x, m.attenuation.y, m.attenuation.z, m.normal_scale],
                specular: [m.specular_color.x, m.specular_color.y, m.specular_color.z, m.specular],
                tex_xform: {
                    let mut rows = [[0f32; 4]; 8];
                    for (k, slot) in m.texture_slots().iter().enumerate() {
                        let t = slot.map(|t| t.transform).unwrap_or(TextureRef::IDENTITY);
                        rows[2 * k] = [t[0], t[1], t[2], 0.0];
                        rows[2 * k + 1] = [t[3], t[4], t[5], 0.0];
                    }
                    rows
                },
            })
            .collect();

        let textures = if features.contains(&Feature::Textures) {
            let mut table = Vec::with_capacity(scene.textures.len());
            let mut texels: Vec<u32> = Vec::new();
            for t in &scene.textures {
                let flags = t.srgb as u32 | (t.wrap[0] << 1) | (t.wrap[1] << 3) | ((t.nearest as u32) << 5);
                table.push(GpuTexture { width: t.width, height: t.height, offset: texels.len() as u32, flags });
                texels.extend(t.texels.iter().map(|c| u32::from_le_bytes(*c)));
            }
            let uvs: Vec<[f32; 2]> =
                bvh.order.iter().flat_map(|&o| scene.uvs[o as usize].map(|v| v.to_array())).collect();
            let tangents = if features.contains(&Feature::NormalMap) {
                let t: Vec<[f32; 4]> =
                    bvh.order.iter().flat_map(|&o| scene.tangents[o as usize].map(|v| v.to_array())).collect();
                Some(Buffer::texels_with_data(
                    ctx,
                    "triangle tangents",
                    bytemuck::cast_slice(&t),
                    Format::R32G32B32A32_UINT,
                )?)
            } else {
                None
            };
            Some((
                tangents,
                Buffer::texels_with_data(
                    ctx,
                    "texture table",
                    bytemuck::cast_slice(&table),
                    Format::R32G32B32A32_UINT,
                )?,
                Buffer::texels_with_data(ctx, "texels", bytemuck::cast_slice(&texels), Format::R32_UINT)?,
                Buffer::texels_with_data(ctx, "triangle uvs", bytemuck::cast_slice(&uvs), Format::R32G32_UINT)?,
            ))
        } else {
            None
        };
        let coat_albedo = if features.contains(&Feature::Coat) { Some(coat_albedo_buffer(ctx)?) } else { None };
        let mut bvh_root = [[0u32; 4]; 5];
        let root_bytes = &bvh.node_bytes()[..80.min(bvh.node_bytes().len())];
        for (k, w) in root_bytes.chunks_exact(4).enumerate() {
            bvh_root[k / 4][k % 4] = u32::from_le_bytes([w[0], w[1], w[2], w[3]]);
        }
        let bvh_nodes = Buffer::texels_with_data(ctx, "CWBVH nodes", bvh.node_bytes(), Format::R32G32B32A32_UINT)?;
        // The ray-query traversal, where the context enabled it (`--traversal`): the driver builds its
        // own structure over the same triangles. (The CWBVH is still built: it fixes the triangle order.)
        // A triangle that spatial splits gave several slots is one primitive there, at its first slot:
        // its other slots' copies are inactive (a NaN x coordinate: Vulkan's inactive primitives), so
        // the driver neither stores nor tests them and a query reports the triangle at the slot the
        // light tables use.
        let accel = if ctx.limits.ray_query && !verts.is_empty() {
            features.insert(Feature::RayQuery);
            let once: std::borrow::Cow<[[f32; 4]]> = if bvh.order.len() > scene.triangles.len() {
                let first = bvh.first_slots(scene.triangles.len());
                let mut once = verts.clone();
                for (slot, &tri) in bvh.order.iter().enumerate() {
                    if first[tri as usize] != slot as u32 {
                        once[3 * slot][0] = f32::NAN;
                    }
                }
                once.into()
            } else {
                verts.as_slice().into()
            };
            Some(SceneAccel::build(ctx, &once)?)
        } else {
            None
        };
        // The traversal's triangle test reads each triangle as v0 and its two edges e1 = v0 - v1,
        // e2 = v2 - v0, rounded here as the test rounded them (f32 subtraction, sign-symmetric), so the
        // test and the geometric normal are bit for bit what they were from the vertices.
        for tri in verts.chunks_exact_mut(3) {
            let (v0, v1, v2) = (tri[0], tri[1], tri[2]);
            for c in 0..3 {
                tri[1][c] = v0[c] - v1[c];
                tri[2][c] = v2[c] - v0[c];
            }
        }
        let tri_verts = Buffer::texels_with_data(
            ctx,
            "triangle vertices",
            bytemuck::cast_slice(&verts),
            Format::R32G32B32A32_UINT,
        )?;
        // On devices that prefer it: a tiny scene's triangles compiled into the kernel, every one
        // tested (shaders/bvh/inline.glsl), from the same v0 and edges the CWBVH's triangle test
        // reads; and in any scene the materials and light records where those are few
        // (src/inline_scene.rs).
        let first_slots = (!verts.is_empty() && scene.triangles.len() <= ctx.limits.inline_triangles_max as usize)
            .then(|| bvh.first_slots(scene.triangles.len()));
        let inline = InlineScene::new(&verts, first_slots.as_deref(), &materials, &emitters, ctx.limits.inline_tables);
        if inline.triangles.is_some() {
            features.insert(Feature::InlineTriangles);
        }
        let materials_buf =
            Buffer::texels_with_data(ctx, "materials", bytemuck::cast_slice(&materials), Format::R32G32B32A32_UINT)?;
        let emitters_buf = if emitters.is_empty() {
            None
        } else {
            Some(Buffer::texels_with_data(ctx, "emitters", bytemuck::cast_slice(&emitters), Format::R32G32B32A32_UINT)?)
        };
        let punctual_lights_buf = if features.contains(&Feature::PunctualLights) {
            let lights = punctual_lights(scene);
            Some(Buffer::texels_with_data(
                ctx,
                "punctual lights",
                bytemuck::cast_slice(&lights),
                Format::R32G32B32A32_UINT,
            )?)
        } else {
            None
        };
        let device_bytes = bvh_nodes.size
            + punctual_lights_buf.as_ref().map(|b| b.size).unwrap_or(0)
            + tri_verts.size
            + materials_buf.size
            + tri_normals.as_ref().map(|b| b.size).unwrap_or(0)
            + emitters_buf.as_ref().map(|b| b.size).unwrap_or(0)
            + coat_albedo.as_ref().map(|b| b.size).unwrap_or(0)
            + env_map.as_ref().map(|e| e.texels.size + e.alias.size).unwrap_or(0)
            + textures
                .as_ref()
                .map(|(t, a, b, c)| t.as_ref().map(|t| t.size).unwrap_or(0) + a.size + b.size + c.size)
                .unwrap_or(0)
            + accel.as_ref().map(|a| a.device_bytes).unwrap_or(0);
        // Every slot of an emissive triangle (several where spatial splits gave it several references)
        // names its one emitter record, so a BSDF-sampled hit on any of them is weighed alike.
        let mut emitter_of_triangle = vec![u32::MAX; scene.triangles.len()];
        for (i, e) in emitters.iter().enumerate().filter(|(_, e)| is_triangle_record(e)) {
            emitter_of_triangle[bvh.order[e.tri as usize] as usize] = i as u32;
        }
        let emitter_of_slot: Vec<u32> = bvh.order.iter().map(|&orig| emitter_of_triangle[orig as usize]).collect();
        let light_pmf_per_triangle: Vec<f32> =
            emitter_of_slot.iter().map(|&e| if e == u32::MAX { 0.0 } else { emitters[e as usize].pmf }).collect();
        // None for the lights outside the light BVH's tree (directional).
        let light_bounds = crate::light_bvh::emitter_light_bounds(scene, &bvh.order, &emitters);
        Ok(GpuScene {
            env_map,
            env_params,
            light_bounds,
            emitter_triangles: emitters.iter().map(|e| e.tri).collect(),
            emitter_of_slot,
            textures,
            coat_albedo,
            light_pmf_per_triangle,
            accel,
            inline,
            stats: SceneStats {
                triangles: scene.triangles.len(),
                emissive_triangles: emitters.iter().filter(|e| is_triangle_record(e)).count(),
                materials: scene.materials.len(),
                bvh_nodes: bvh.cwbvh.nodes.len(),
                bvh_references: bvh.order.len(),
                bvh_build_time: bvh.build_time,
                device_bytes,
            },
            features,
            bvh_nodes,
            bvh_root,
            tri_verts,
            tri_normals,
            materials: materials_buf,
            emitter_count: emitters.len() as u32,
            emitters: emitters_buf,
            punctual_lights: punctual_lights_buf,
            triangle_count: scene.triangles.len() as u32,
            slot_count: bvh.order.len() as u32,
        })
    }
}
