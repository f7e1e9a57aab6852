//! GPU struct layouts: one `#[repr(C)]` Pod struct per GLSL struct in `shaders/common/types.glsl`.
//! Keep in sync with that file. Every struct is made of 16-byte vectors, so std430 and repr(C) agree;
//! `Pod` rejects hidden padding and the asserts below pin the sizes.

use bytemuck::{Pod, Zeroable};

/// Binding numbers of set 0 (shaders/common/types.glsl BINDING_*).
pub mod binding {
    pub const GLOBALS: u32 = 0;
    pub const BVH_NODES: u32 = 1;
    pub const TRI_VERTS: u32 = 2;
    pub const TRI_NORMALS: u32 = 3;
    pub const MATERIALS: u32 = 4;
    pub const EMITTERS: u32 = 5;
    pub const ACCUM: u32 = 6;
    pub const STATS: u32 = 7;
    pub const AOV: u32 = 10;
    pub const TRI_LIGHT_PMF: u32 = 11;
    pub const TEXTURES: u32 = 12;
    pub const TEXELS: u32 = 13;
    pub const TRI_UVS: u32 = 14;
    pub const TRI_TANGENTS: u32 = 15;
    pub const COAT_ALBEDO: u32 = 16;
    pub const PROFILE: u32 = 17;
    /// The top-level acceleration structure (ray-query traversal only).
    pub const TLAS: u32 = 31;
    pub const PUNCTUAL_LIGHTS: u32 = 18;
    pub const MEDIA: u32 = 19;
    pub const ENV_TEXELS: u32 = 20;
    pub const ENV_ALIAS: u32 = 21;
    pub const LIGHT_BVH_NODES: u32 = 22;
    pub const TRI_LIGHT_TRAIL: u32 = 23;
    /// Density grids (FEATURE_MEDIA_GRID): headers and values (shaders/media/grid.glsl).
    pub const GRID_HEADERS: u32 = 24;
    pub const GRID_VALUES: u32 = 25;
    pub const TEST_IN: u32 = 8;
    pub const TEST_OUT: u32 = 9;
}

/// Device counters (shaders/common/types.glsl STAT_*).
pub mod stat {
    pub const CAMERA_RAYS: usize = 0;
    pub const EXTENSION_RAYS: usize = 1;
    pub const SHADOW_RAYS: usize = 2;
    pub const TRAVERSAL_CAPPED: usize = 3;
    pub const NONFINITE_SAMPLES: usize = 4;
    /// Medium stack overflows and media loops at their bound (FEATURE_MEDIA).
    pub const MEDIA_CAPPED: usize = 5;
    pub const LOOPS_CUT: usize = 6;
    pub const COUNT: usize = 8;
}

/// The sections of `ashlight profile`'s per-pixel counters (shaders/integrator/profile.glsl PROFILE_*):
/// clock ticks of the timed stages (counted once per SIMD group execution), and traversal counts.
pub mod profile_section {
    /// Closest-hit traversal: camera and extension rays.
    pub const TRACE: usize = 0;
    /// Any-hit traversal: shadow rays.
    pub const SHADOW: usize = 1;
    /// Next-event estimation, its shadow ray included.
    pub const NEE: usize = 2;
    pub const SURFACE: usize = 3;
    pub const BSDF: usize = 4;
    /// The whole sample loop of the invocation.
    pub const TOTAL: usize = 5;
    /// Counts: node visits per lane, node-loop iterations per group, and the same for triangles.
    pub const NODE_VISITS: usize = 6;
    pub const NODE_ITERATIONS: usize = 7;
    pub const TRI_TESTS: usize = 8;
    pub const TRI_ITERATIONS: usize = 9;
    pub const SAMPLES: usize = 10;
    pub const RNG: usize = 11;
    pub const EMISSION: usize = 12;
    /// The part of TRACE where the elected lane traces a camera ray.
    pub const TRACE_CAMERA: usize = 13;
}

/// Stages timed by `ashlight profile` (shaders/integrator/profile.glsl PROFILE_*), in that order; the
/// timed stages count their ticks once per SIMD group execution.
pub const PROFILE_SECTIONS: usize = 14;
pub const PROFILE_STAGE_NAMES: [&str; PROFILE_SECTIONS] = [
    "closest-hit traversal (camera + extension rays)",
    "any-hit traversal (shadow rays)",
    "next-event estimation (with its shadow ray)",
    "surface: hit point, normals, material, frame",
    "BSDF sampling, roulette, next ray",
    "whole sample loop",
    "node visits (per lane)",
    "traversal iterations (per SIMD group)",
    "triangle tests (per lane)",
    "triangle-loop iterations (per SIMD group)",
    "sample start (random-number key, camera ray) and accumulation",
    "random numbers drawn ahead of the traversal",
    "emission reached (with its MIS weight), first-hit record",
    "of which camera rays",
];

/// Auxiliary layers (shaders/common/types.glsl AOV_*): vec4 running sums per pixel.
pub const AOV_BOUNCE_BINS: usize = 5;
pub const AOV_ALBEDO: usize = 5;
pub const AOV_NORMAL: usize = 6;
pub const AOV_SECOND_MOMENT: usize = 7;
pub const AOV_STRIDE: usize = 8;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct Globals {
    pub cam_origin: [f32; 4],
    pub cam_right: [f32; 4],
    pub cam_up: [f32; 4],
    pub cam_forward: [f32; 4],
    pub background: [f32; 4],
    /// width, height, max_depth, rr_depth
    pub dims: [u32; 4],
    /// seed, emitter count, triangle count, the workgroup-to-tile strides (x | y << 16:
    /// `integrator::tile_strides`)
    pub params: [u32; 4],
    /// x: largest extent of the scene bounds (scales ray offsets), yzw unused
    pub scene: [f32; 4],
    /// A copy of the CWBVH root node (node 0), which every ray visits, read at uniform offsets.
    pub bvh_root: [[u32; 4]; 5],
    /// Environment: radiance scale, cos and sin of the rotation about +Y, probability of choosing it
    /// over the emitter table (shaders/lights/environment.glsl).
    pub env: [f32; 4],
    /// Environment map width, height; 1 if hidden from camera rays; unused.
    pub env_dims: [u32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuMaterial {
    pub base_color: [f32; 4],
    /// rgb emitted radiance, w transmission factor
    pub emission: [f32; 4],
    /// metallic, roughness, flags (u32 bits), index of refraction
    pub params: [f32; 4],
    /// Texture index per slot (u32 bits; u32::MAX: none): x baseColor, y metallicRoughness, z emissive,
    /// w normal
    pub tex: [f32; 4],
    /// KHR_texture_transform rows per slot k: u' = dot(tex_xform[2k].xyz, (u, v, 1)),
    /// v' = dot(tex_xform[2k + 1].xyz, (u, v, 1))
    pub tex_xform: [[f32; 4]; 8],
    /// rgb: absorption coefficient inside (KHR_materials_volume), w: normal map scale
    pub volume: [f32; 4],
    /// KHR_materials_specular: rgb specularColorFactor, w specularFactor (0: Lambertian base)
    pub specular: [f32; 4],
}

/// One texture of the texel buffer (shaders/materials/textures.glsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuTexture {
    pub width: u32,
    pub height: u32,
    /// first texel in the texel buffer
    pub offset: u32,
    /// bit 0 sRGB, bits 1-2 wrap s, bits 3-4 wrap t (0 repeat, 1 clamp, 2 mirror), bit 5 nearest
    pub flags: u32,
}

pub const MATERIAL_FLAG_DOUBLE_SIDED: u32 = 1;
pub const MATERIAL_FLAG_THIN_WALLED: u32 = 2;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuEmitter {
    pub q: f32,
    pub alias: u32,
    pub tri: u32,
    pub pmf: f32,
}

/// With punctual lights, GpuEmitter::tri's top two bits are the record's kind (shaders/common/types.glsl
/// EMITTER_KIND_*) and the rest its index: a triangle (BVH order; < MAX_TRIANGLES = 2^26) or a
/// punctual light (GpuPunctualLight buffer). Triangle records have kind 0, so they read as before.
pub const EMITTER_KIND_SHIFT: u32 = 30;

impl GpuEmitter {
    /// The record's kind (EMITTER_KIND_*).
    pub fn kind(&self) -> u32 {
        self.tri >> EMITTER_KIND_SHIFT
    }

    /// Its triangle (BVH order) or punctual light (index in `Scene::lights`).
    pub fn index(&self) -> u32 {
        self.tri & ((1 << EMITTER_KIND_SHIFT) - 1)
    }
}
pub const EMITTER_KIND_TRIANGLE: u32 = 0;
pub const EMITTER_KIND_POINT: u32 = 1;
pub const EMITTER_KIND_SPOT: u32 = 2;
pub const EMITTER_KIND_DIRECTIONAL: u32 = 3;

/// One KHR_lights_punctual light (shaders/common/types.glsl PunctualLight).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPunctualLight {
    /// xyz world position, w 1 / range (0: no range)
    pub position_inv_range: [f32; 4],
    /// xyz unit direction the light travels, w spot angle scale 1 / (cos_inner - cos_outer)
    /// (f32::MAX for inner == outer: a hard edge)
    pub direction_angle_scale: [f32; 4],
    /// rgb colour x intensity (W/sr, or W/m^2 for a directional light), w spot cos(outerConeAngle)
    pub intensity_cos_outer: [f32; 4],
}

/// One node of the light BVH (src/light_bvh.rs, shaders/lights/light_bvh.glsl): its LightBounds and
/// links, four RGBA32UI texels.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuLightBvhNode {
    /// xyz bounds min, w power phi
    pub min_phi: [f32; 4],
    /// xyz bounds max, w cos theta_o
    pub max_cos_o: [f32; 4],
    /// xyz cone axis, w cos theta_e
    pub w_cos_e: [f32; 4],
    /// x: second child (interior) or emitter slot (leaf); y: bit 0 leaf, bit 1 two-sided
    pub child: [u32; 4],
}

/// Push constants of pathtrace.comp.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct PathPush {
    pub sample_base: u32,
    pub sample_count: u32,
}

/// One ray of the BVH test entry point (shaders/tests/bvh_trace.comp).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct TestRay {
    /// xyz origin, w tmin
    pub o: [f32; 4],
    /// xyz direction, w tmax
    pub d: [f32; 4],
    /// xy: `bvh_trace`'s skip, the triangles the traversal may leave out: x the BVH slot the ray
    /// leaves from (u32::MAX for none), y the slots near it in its plane (bit j = slot x + j - 16,
    /// `SceneBvh::coplanar_masks`; 0 for none); zw padding
    pub skip: [u32; 4],
}

impl TestRay {
    /// A ray from `o` along `d` over [tmin, tmax], skipping no triangle.
    pub fn new(o: [f32; 3], tmin: f32, d: [f32; 3], tmax: f32) -> TestRay {
        TestRay { o: [o[0], o[1], o[2], tmin], d: [d[0], d[1], d[2], tmax], skip: [u32::MAX, 0, 0, 0] }
    }
}

const _: () = {
    assert!(std::mem::size_of::<Globals>() == 240);
    assert!(std::mem::size_of::<GpuMaterial>() == 224);
    assert!(std::mem::size_of::<GpuTexture>() == 16);
    assert!(std::mem::size_of::<GpuEmitter>() == 16);
    assert!(std::mem::size_of::<GpuLightBvhNode>() == 64);
    assert!(std::mem::size_of::<GpuPunctualLight>() == 48);
    assert!(std::mem::size_of::<PathPush>() == 8);
    assert!(std::mem::size_of::<TestRay>() == 48);
    // obvhs's CWBVH node is uploaded byte for byte as 5 uvec4.
    assert!(std::mem::size_of::<obvhs::cwbvh::node::CwBvhNode>() == 80);
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::medium::{self, Phase};

    /// `#define NAME VALUE` lines of a GLSL file whose NAME starts with one of `prefixes`.
    fn glsl_defines(src: &str, prefixes: &[&str]) -> Vec<(String, u64)> {
        src.lines()
            .filter_map(|l| {
                let mut w = l.trim().strip_prefix("#define ")?.split_whitespace();
                let name = w.next()?;
                let value = w.next()?.trim_end_matches('u').parse().ok()?;
                prefixes.iter().any(|p| name.starts_with(p)).then(|| (name.to_string(), value))
            })
            .collect()
    }

    /// The constants defined twice, in GLSL and on the host, agree; and every such GLSL define has its
    /// twin (a new binding, counter, layer, profile section, material flag, emitter kind, medium flag
    /// or phase function added on one side only fails here).
    #[test]
    fn glsl_constants_match_their_rust_twins() {
        use profile_section as ps;
        let rust: Vec<(String, u64)> = [
            ("BINDING_GLOBALS", binding::GLOBALS as usize),
            ("BINDING_BVH_NODES", binding::BVH_NODES as usize),
            ("BINDING_TRI_VERTS", binding::TRI_VERTS as usize),
            ("BINDING_TRI_NORMALS", binding::TRI_NORMALS as usize),
            ("BINDING_MATERIALS", binding::MATERIALS as usize),
            ("BINDING_EMITTERS", binding::EMITTERS as usize),
            ("BINDING_ACCUM", binding::ACCUM as usize),
            ("BINDING_STATS", binding::STATS as usize),
            ("BINDING_AOV", binding::AOV as usize),
            ("BINDING_TRI_LIGHT_PMF", binding::TRI_LIGHT_PMF as usize),
            ("BINDING_TEXTURES", binding::TEXTURES as usize),
            ("BINDING_TEXELS", binding::TEXELS as usize),
            ("BINDING_TRI_UVS", binding::TRI_UVS as usize),
            ("BINDING_TRI_TANGENTS", binding::TRI_TANGENTS as usize),
            ("BINDING_COAT_ALBEDO", binding::COAT_ALBEDO as usize),
            ("BINDING_PROFILE", binding::PROFILE as usize),
            ("BINDING_TLAS", binding::TLAS as usize),
            ("BINDING_PUNCTUAL_LIGHTS", binding::PUNCTUAL_LIGHTS as usize),
            ("BINDING_MEDIA", binding::MEDIA as usize),
            ("BINDING_ENV_TEXELS", binding::ENV_TEXELS as usize),
            ("BINDING_ENV_ALIAS", binding::ENV_ALIAS as usize),
            ("BINDING_LIGHT_BVH_NODES", binding::LIGHT_BVH_NODES as usize),
            ("BINDING_TRI_LIGHT_TRAIL", binding::TRI_LIGHT_TRAIL as usize),
            ("BINDING_GRID_HEADERS", binding::GRID_HEADERS as usize),
            ("BINDING_GRID_VALUES", binding::GRID_VALUES as usize),
            ("BINDING_TEST_IN", binding::TEST_IN as usize),
            ("BINDING_TEST_OUT", binding::TEST_OUT as usize),
            ("STAT_CAMERA_RAYS", stat::CAMERA_RAYS),
            ("STAT_EXTENSION_RAYS", stat::EXTENSION_RAYS),
            ("STAT_SHADOW_RAYS", stat::SHADOW_RAYS),
            ("STAT_TRAVERSAL_CAPPED", stat::TRAVERSAL_CAPPED),
            ("STAT_NONFINITE_SAMPLES", stat::NONFINITE_SAMPLES),
            ("STAT_MEDIA_CAPPED", stat::MEDIA_CAPPED),
            ("STAT_LOOPS_CUT", stat::LOOPS_CUT),
            ("STAT_COUNT", stat::COUNT),
            ("AOV_BOUNCE_BINS", AOV_BOUNCE_BINS),
            ("AOV_ALBEDO", AOV_ALBEDO),
            ("AOV_NORMAL", AOV_NORMAL),
            ("AOV_SECOND_MOMENT", AOV_SECOND_MOMENT),
            ("AOV_STRIDE", AOV_STRIDE),
            ("PROFILE_TRACE", ps::TRACE),
            ("PROFILE_SHADOW", ps::SHADOW),
            ("PROFILE_NEE", ps::NEE),
            ("PROFILE_SURFACE", ps::SURFACE),
            ("PROFILE_BSDF", ps::BSDF),
            ("PROFILE_TOTAL", ps::TOTAL),
            ("PROFILE_NODE_VISITS", ps::NODE_VISITS),
            ("PROFILE_NODE_ITERATIONS", ps::NODE_ITERATIONS),
            ("PROFILE_TRI_TESTS", ps::TRI_TESTS),
            ("PROFILE_TRI_ITERATIONS", ps::TRI_ITERATIONS),
            ("PROFILE_SAMPLES", ps::SAMPLES),
            ("PROFILE_RNG", ps::RNG),
            ("PROFILE_EMISSION", ps::EMISSION),
            ("PROFILE_TRACE_CAMERA", ps::TRACE_CAMERA),
            ("PROFILE_SECTIONS", PROFILE_SECTIONS),
            ("MATERIAL_TEXELS", std::mem::size_of::<GpuMaterial>() / 16),
            ("MATERIAL_FLAG_DOUBLE_SIDED", MATERIAL_FLAG_DOUBLE_SIDED as usize),
            ("MATERIAL_FLAG_THIN_WALLED", MATERIAL_FLAG_THIN_WALLED as usize),
            ("EMITTER_KIND_SHIFT", EMITTER_KIND_SHIFT as usize),
            ("EMITTER_KIND_TRIANGLE", EMITTER_KIND_TRIANGLE as usize),
            ("EMITTER_KIND_POINT", EMITTER_KIND_POINT as usize),
            ("EMITTER_KIND_SPOT", EMITTER_KIND_SPOT as usize),
            ("EMITTER_KIND_DIRECTIONAL", EMITTER_KIND_DIRECTIONAL as usize),
            ("MEDIUM_FLAG_INTERIOR", medium::MEDIUM_FLAG_INTERIOR as usize),
            ("MEDIUM_FLAG_NULL", medium::MEDIUM_FLAG_NULL as usize),
            ("PHASE_ISOTROPIC", Phase::Isotropic.code() as usize),
            ("PHASE_HG", Phase::HenyeyGreenstein(0.5).code() as usize),
            ("PHASE_RAYLEIGH", Phase::Rayleigh.code() as usize),
        ]
        .into_iter()
        .map(|(n, v)| (n.to_string(), v as u64))
        .collect();
        let mut glsl = glsl_defines(
            include_str!("../shaders/common/types.glsl"),
            &["BINDING_", "STAT_", "AOV_", "MATERIAL_", "EMITTER_KIND_"],
        );
        glsl.extend(glsl_defines(include_str!("../shaders/integrator/profile.glsl"), &["PROFILE_"]));
        glsl.extend(glsl_defines(include_str!("../shaders/media/tracking.glsl"), &["MEDIUM_FLAG_"]));
        glsl.extend(glsl_defines(include_str!("../shaders/media/phase.glsl"), &["PHASE_"]));
        assert!(glsl.len() > 50, "the GLSL defines were not found ({} parsed)", glsl.len());
        for (name, value) in &glsl {
            match rust.iter().find(|(n, _)| n == name) {
                Some((_, v)) => assert_eq!(v, value, "{name}: GLSL {value}, Rust {v}"),
                None => panic!("{name} (GLSL {value}) has no Rust twin in gpu_types.rs"),
            }
        }
        for (name, _) in &rust {
            assert!(glsl.iter().any(|(n, _)| n == name), "{name} is not defined in the GLSL");
        }
        // The stage names follow the sections' order.
        assert_eq!(PROFILE_STAGE_NAMES[ps::TRACE_CAMERA], "of which camera rays");
    }
}
