//! Run-time GLSL compilation with shaderc, an include resolver over the shader tree embedded in the
//! binary, per-scene feature defines, and an on-disk SPIR-V cache keyed by (sources, entry, defines).

use std::collections::BTreeSet;
use std::path::PathBuf;

use anyhow::{anyhow, Result};

use crate::vk::Context;

include!(concat!(env!("OUT_DIR"), "/shader_tree.rs"));

/// Workgroup size of the megakernel, passed to the shader as defines (one source of truth).
pub const WORKGROUP_SIZE: [u32; 2] = [8, 8];

/// A feature the megakernel can be specialised with. Keep in sync with build.rs::FEATURES.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Feature {
    /// Next-event estimation on emissive triangles (the scene has emitters).
    EmissiveTriangles,
    /// A constant environment radiance (`--background`), found by light and BSDF sampling.
    Background,
    /// Interpolated vertex normals (some primitive has NORMAL).
    VertexNormals,
    /// Auxiliary output layers (`--aov`): per-bounce radiance, albedo, normal, depth, second moments.
    Aov,
    /// Delta lobes (roughness 0): mirrors, smooth glass, the smooth dielectric coat.
    Specular,
    /// GGX reflection lobes (roughness > 0): rough metals and the rough dielectric coat.
    Microfacet,
    /// GGX transmission (Walter 2007): transmissive materials at roughness > 0.
    RoughGlass,
    /// glTF's dielectric specular layer over the diffuse (non-metals with specularFactor > 0).
    Coat,
    /// baseColor textures (texel buffers and TEXCOORD_0).
    Textures,
    /// Beer-Lambert absorption inside solid glass (KHR_materials_volume).
    Volume,
    /// Tangent-space normal maps (MikkTSpace tangents per vertex).
    NormalMap,
    /// Traversal by the driver through VK_KHR_ray_query instead of the software CWBVH: a choice per
    /// device, not per scene (`--traversal`; the scene's upload builds the acceleration structure).
    RayQuery,
    /// Traversal without a hierarchy: every triangle tested, its data compiled into the kernel
    /// (shaders/bvh/inline.glsl; the host's triangle list is the `BVH_INLINE_TRIANGLES` define). A
    /// choice per device and scene size (`Limits::inline_triangles_max`, `--traversal`).
    InlineTriangles,
    /// KHR_lights_punctual point, spot and directional lights in the emitter table.
    PunctualLights,
    /// Participating media (material `extras.medium`): free flights, scattering vertices, media along
    /// shadow rays. Replaces `Volume` (its absorbers become media).
    Media,
    /// An importance-sampled environment map (`--env`).
    EnvMap,
    /// Heterogeneous media: density grids (`extras.medium.density`), delta/ratio tracking or marching
    /// (shaders/media/heterogeneous.glsl). With `Media`.
    MediaGrid,
}

impl Feature {
    pub const ALL: [Feature; 17] = [
        Feature::EmissiveTriangles,
        Feature::Background,
        Feature::VertexNormals,
        Feature::Aov,
        Feature::Specular,
        Feature::Microfacet,
        Feature::RoughGlass,
        Feature::Coat,
        Feature::Textures,
        Feature::Volume,
        Feature::NormalMap,
        Feature::RayQuery,
        Feature::InlineTriangles,
        Feature::PunctualLights,
        Feature::Media,
        Feature::EnvMap,
        Feature::MediaGrid,
    ];

    pub fn define(self) -> &'static str {
        match self {
            Feature::EmissiveTriangles => "FEATURE_EMISSIVE_TRIANGLES",
            Feature::Background => "FEATURE_BACKGROUND",
            Feature::VertexNormals => "FEATURE_VERTEX_NORMALS",
            Feature::Aov => "FEATURE_AOV",
            Feature::Specular => "FEATURE_SPECULAR",
            Feature::Microfacet => "FEATURE_MICROFACET",
            Feature::RoughGlass => "FEATURE_ROUGH_GLASS",
            Feature::Coat => "FEATURE_COAT",
            Feature::Textures => "FEATURE_TEXTURES",
            Feature::Volume => "FEATURE_VOLUME",
            Feature::NormalMap => "FEATURE_NORMAL_MAP",
            Feature::RayQuery => "FEATURE_RAY_QUERY",
            Feature::InlineTriangles => "FEATURE_INLINE_TRIANGLES",
            Feature::PunctualLights => "FEATURE_PUNCTUAL_LIGHTS",
            Feature::Media => "FEATURE_MEDIA",
            Feature::EnvMap => "FEATURE_ENV_MAP",
            Feature::MediaGrid => "FEATURE_MEDIA_GRID",
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Feature::EmissiveTriangles => "emissive-triangles",
            Feature::Background => "background",
            Feature::VertexNormals => "vertex-normals",
            Feature::Aov => "aov",
            Feature::Specular => "specular",
            Feature::Microfacet => "microfacet",
            Feature::RoughGlass => "rough-glass",
            Feature::Coat => "coat",
            Feature::Textures => "textures",
            Feature::Volume => "volume",
            Feature::NormalMap => "normal-map",
            Feature::RayQuery => "ray-query",
            Feature::InlineTriangles => "inline-triangles",
            Feature::PunctualLights => "punctual-lights",
            Feature::Media => "media",
            Feature::EnvMap => "env-map",
            Feature::MediaGrid => "media-grid",
        }
    }
}

pub type FeatureSet = BTreeSet<Feature>;

pub fn feature_list(f: &FeatureSet) -> String {
    if f.is_empty() {
        "(none)".into()
    } else {
        f.iter().map(|x| x.name()).collect::<Vec<_>>().join(", ")
    }
}

/// Look a file up in the embedded shader tree.
pub fn source(path: &str) -> Option<&'static str> {
    SHADER_TREE.iter().find(|(p, _)| *p == path).map(|(_, s)| *s)
}

/// Resolve `#include "name"` from `includer`: relative to the includer's folder first, then from the
/// root of `shaders/` (glslc's order with `-I shaders`).
fn resolve(name: &str, includer: &str) -> Option<(String, &'static str)> {
    let dir = includer.rsplit_once('/').map(|(d, _)| d).unwrap_or("");
    let relative = if dir.is_empty() { name.to_string() } else { format!("{dir}/{name}") };
    for candidate in [relative, name.trim_start_matches('/').to_string()] {
        if let Some(s) = source(&candidate) {
            return Some((candidate, s));
        }
    }
    None
}

fn cache_dir() -> Option<PathBuf> {
    if let Ok(d) = std::env::var("ASHLIGHT_CACHE_DIR") {
        return Some(PathBuf::from(d));
    }
    if let Ok(d) = std::env::var("XDG_CACHE_HOME") {
        return Some(PathBuf::from(d).join("ashlight"));
    }
    std::env::var("HOME").ok().map(|h| PathBuf::from(h).join(".cache").join("ashlight"))
}

/// The result of [`compile`]: SPIR-V words and where they came from.
pub struct CompiledShader {
    pub spirv: Vec<u32>,
    pub from_cache: bool,
    pub compile_time: std::time::Duration,
}

/// Compile `entry` (a path under shaders/) with `defines` (NAME, value) to SPIR-V for the device of
/// `ctx`, using the disk cache when the same sources and defines were compiled before. The device's
/// own defines are added here (`Limits::defines`): how its kernels read the scene data, which must
/// match the descriptor types its texel buffers are bound with, and the traversal stack's entries.
pub fn compile(ctx: &Context, entry: &str, defines: &[(String, String)]) -> Result<CompiledShader> {
    compile_with_cache(ctx, entry, defines, true)
}

/// [`compile`], optionally ignoring the cache on read (benchmarks time the real compile).
pub fn compile_with_cache(
    ctx: &Context,
    entry: &str,
    defines: &[(String, String)],
    read_cache: bool,
) -> Result<CompiledShader> {
    let t0 = std::time::Instant::now();
    let mut defines = defines.to_vec();
    defines.extend(ctx.limits.defines());
    let main_src = source(entry).ok_or_else(|| anyhow!("no shader entry point '{entry}' in the embedded tree"))?;

    // Cache key: every embedded source (includes are resolved from the tree, so this covers them),
    // the entry, the defines, the crate version, and this file's text, where the compiler options
    // are set (an edited option must not be served the SPIR-V compiled under the old one).
    let mut hasher = blake3::Hasher::new();
    hasher.update(env!("CARGO_PKG_VERSION").as_bytes());
    hasher.update(include_str!("shaders.rs").as_bytes());
    for (p, s) in SHADER_TREE {
        hasher.update(p.as_bytes());
        hasher.update(&(s.len() as u64).to_le_bytes());
        hasher.update(s.as_bytes());
    }
    hasher.update(entry.as_bytes());
    for (k, v) in &defines {
        hasher.update(format!("\0{k}={v}").as_bytes());
    }
    let key = hasher.finalize().to_hex();
    let cache_path = cache_dir().map(|d| d.join("spirv").join(format!("{}.spv", &key[..32])));
    if let Some(path) = cache_path.as_ref().filter(|_| read_cache) {
        if let Ok(bytes) = std::fs::read(path) {
            if bytes.len() % 4 == 0 && bytes.len() >= 20 && bytes[..4] == 0x0723_0203u32.to_le_bytes() {
                let spirv = bytemuck::pod_collect_to_vec::<u8, u32>(&bytes);
                return Ok(CompiledShader { spirv, from_cache: true, compile_time: t0.elapsed() });
            }
        }
    }

    let compiler = shaderc::Compiler::new().map_err(|e| anyhow!("cannot create the shaderc compiler: {e}"))?;
    let mut options = shaderc::CompileOptions::new().map_err(|e| anyhow!("shaderc options: {e}"))?;
    options.set_target_env(shaderc::TargetEnv::Vulkan, shaderc::EnvVersion::Vulkan1_2 as u32);
    // No spirv-opt passes: the drivers optimise the kernel themselves (Mesa's NIR), and spirv-opt's
    // `Performance` passes made it slower on lavapipe: the default scene ran 6 % (Mesa 22.3) and 10 %
    // (25.0) faster without them, the ConferenceRoom 4 % and 5 %, images bit-identical but for the
    // last bits on textured models under a large environment map (README "Speed"). The GLSL compile
    // is shorter too (0.1 s against 0.3 s for the default scene's kernel).
    options.set_optimization_level(shaderc::OptimizationLevel::Zero);
    options.set_warnings_as_errors();
    for (k, v) in &defines {
        options.add_macro_definition(k, Some(v));
    }
    options.set_include_callback(|name, _kind, includer, _depth| {
        resolve(name, includer)
            .map(|(resolved_name, content)| shaderc::ResolvedInclude { resolved_name, content: content.to_string() })
            .ok_or_else(|| format!("cannot find '{name}' (included from {includer}) in the shader tree"))
    });
    let artifact = compiler
        .compile_into_spirv(main_src, shaderc::ShaderKind::Compute, entry, "main", Some(&options))
        .map_err(|e| anyhow!("GLSL compile of {entry} failed:\n{e}"))?;
    let spirv = artifact.as_binary().to_vec();
    if let Some(path) = &cache_path {
        // Best effort: a read-only cache directory only costs a recompile next time.
        if let Some(dir) = path.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        let tmp = path.with_extension(format!("tmp{}", std::process::id()));
        if std::fs::write(&tmp, bytemuck::cast_slice::<u32, u8>(&spirv)).is_ok() {
            let _ = std::fs::rename(&tmp, path);
        }
    }
    Ok(CompiledShader { spirv, from_cache: false, compile_time: t0.elapsed() })
}

/// Defines for the megakernel with the given features (the integrator adds its own switches).
pub fn megakernel_defines(features: &FeatureSet) -> Vec<(String, String)> {
    let mut d = vec![
        ("WORKGROUP_SIZE_X".to_string(), WORKGROUP_SIZE[0].to_string()),
        ("WORKGROUP_SIZE_Y".to_string(), WORKGROUP_SIZE[1].to_string()),
    ];
    for f in features {
        d.push((f.define().to_string(), "1".to_string()));
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tree_has_entry_points() {
        assert!(source("pathtrace.comp").is_some());
        assert!(source("tests/bvh_trace.comp").is_some());
    }

    #[test]
    fn include_resolution_prefers_relative_then_root() {
        assert_eq!(resolve("common/types.glsl", "tests/bvh_trace.comp").unwrap().0, "common/types.glsl");
        assert!(resolve("no/such.glsl", "pathtrace.comp").is_none());
    }

    #[test]
    fn feature_defines_match_build_script() {
        let build = include_str!("../build.rs");
        for f in Feature::ALL {
            assert!(build.contains(&format!("\"{}\"", f.define())), "{} missing from build.rs", f.define());
        }
    }
}
