// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the megakernel's descriptor set, and one accessor per read-only buffer. Buffers of features the
// scene does not use are not declared (and not bound): the host builds the descriptor set layout from
// the same feature set. Read-only scene data are texel buffers of 32-bit unsigned texels (see
// geometry/buffers.glsl for why, common/texels.glsl for how they are read); the per-render globals
// are a uniform buffer; what the kernel writes (accumulation, counters, layers) are storage buffers.
#ifndef COMMON_BINDINGS_GLSL
#define COMMON_BINDINGS_GLSL
#include "common/types.glsl"
#include "common/texels.glsl"

#ifdef GLOBALS_PRIVATE_COPY
// The megakernel reads its globals from a private copy that main() makes before any branch or loop:
// Mesa's gallivm loads a uniform-buffer value with one scalar load only where invocation 0 is known
// to be active, i.e. outside all control flow; inside the path loop every read would be a gather
// over the SIMD lanes with a bounds check per lane (lp_bld_nir_soa.c, emit_load_ubo).
layout(std140, set = 0, binding = BINDING_GLOBALS) uniform GlobalsBuf { Globals globals_ubo; };
Globals globals;
#else
layout(std140, set = 0, binding = BINDING_GLOBALS) uniform GlobalsBuf { Globals globals; };
#endif
#define BVH_ROOT_IN_GLOBALS 1
#include "geometry/buffers.glsl"
#ifdef FEATURE_VERTEX_NORMALS
// Shading normal per triangle vertex (xyz), 3 per triangle (BVH order).
TEXELS_RGBA32UI(BINDING_TRI_NORMALS) tri_normals;
vec3 tri_normal(uint tri, uint k) { return uintBitsToFloat(texel_load(tri_normals, texel_index3(tri) + k).xyz); }
#endif
// MATERIAL_TEXELS RGBA32UI texels per material, in the order of struct Material.
TEXELS_RGBA32UI(BINDING_MATERIALS) material_texels;
#ifdef SCENE_INLINE_MATERIALS
// A tiny scene's materials compiled into the kernel (src/inline_scene.rs: M(material, texel, bits) per
// texel): a select per material, where a texel fetch at a per-lane index is eight scalar loads and a
// transpose on lavapipe. Every call site's texel number is a constant, so only its own texel's selects
// remain.
vec4 material_texel(uint m, uint k) {
    uvec4 r = uvec4(0u);
#define MATERIAL_TEXEL_SELECT(i, kk, bits) r = (k == (kk)) && (m == (i)) ? (bits) : r;
    SCENE_INLINE_MATERIALS(MATERIAL_TEXEL_SELECT)
#undef MATERIAL_TEXEL_SELECT
    return uintBitsToFloat(r);
}
#else
vec4 material_texel(uint m, uint k) { return uintBitsToFloat(texel_load(material_texels, MATERIAL_TEXELS * m + k)); }
#endif
Material material_load(uint m) {
    Material r;
    r.base_color = material_texel(m, 0u);
    r.emission = material_texel(m, 1u);
    r.params = material_texel(m, 2u);
    r.tex = material_texel(m, 3u);
    for (uint k = 0u; k < 8u; ++k) {
        r.tex_xform[k] = material_texel(m, 4u + k);
    }
    r.volume = material_texel(m, 12u);
    r.specular = material_texel(m, 13u);
    return r;
}
vec3 material_emission_factor(uint m) { return material_texel(m, 1u).rgb; }
uint material_flags(uint m) { return floatBitsToUint(material_texel(m, 2u).z); }
float material_transmission(uint m) { return material_texel(m, 1u).w; }
vec3 material_absorption(uint m) { return material_texel(m, 12u).rgb; }
#if defined(FEATURE_EMISSIVE_TRIANGLES) || defined(FEATURE_PUNCTUAL_LIGHTS)
// The alias table over emissive triangles and punctual lights (struct Emitter), one RGBA32UI texel each.
TEXELS_RGBA32UI(BINDING_EMITTERS) emitter_texels;
Emitter emitter_load(uint slot) {
#ifdef SCENE_INLINE_EMITTERS
    // A tiny scene's records compiled into the kernel (src/inline_scene.rs: E(record, bits)).
    uvec4 t = uvec4(0u);
#define EMITTER_SELECT(i, bits) t = slot == (i) ? (bits) : t;
    SCENE_INLINE_EMITTERS(EMITTER_SELECT)
#undef EMITTER_SELECT
#else
    uvec4 t = texel_load(emitter_texels, slot);
#endif
    return Emitter(uintBitsToFloat(t.x), t.y, t.z, uintBitsToFloat(t.w));
}
#endif
#ifdef FEATURE_PUNCTUAL_LIGHTS
TEXELS_RGBA32UI(BINDING_PUNCTUAL_LIGHTS) punctual_light_texels;
PunctualLight punctual_light_load(uint i) {
    vec4 a = uintBitsToFloat(texel_load(punctual_light_texels, 3u * i));
    vec4 b = uintBitsToFloat(texel_load(punctual_light_texels, 3u * i + 1u));
    vec4 c = uintBitsToFloat(texel_load(punctual_light_texels, 3u * i + 2u));
    return PunctualLight(a.xyz, a.w, b.xyz, b.w, c.xyz, c.w);
}
#endif
#ifdef FEATURE_EMISSIVE_TRIANGLES
#if defined(INTEGRATOR_STRATEGY) && INTEGRATOR_STRATEGY == 2
// MIS needs the light-sampling pdf of any emitter a BSDF-sampled ray hits: the selection probability
// per triangle (BVH order; 0 for triangles that do not emit).
#define USE_MIS 1
#ifndef LIGHT_SAMPLER_BVH  // the light BVH re-walks a per-triangle bit trail instead (lights/light_bvh.glsl)
TEXELS_R32UI(BINDING_TRI_LIGHT_PMF) tri_light_pmf_texels;
float tri_light_pmf(uint tri) { return uintBitsToFloat(texel_load(tri_light_pmf_texels, tri).x); }
#endif
#endif
#endif
#ifdef FEATURE_ENV_MAP
// The environment map (src/env_map.rs): per texel (rgb radiance, pmf of its sampling cell), row-major
// from the top row, and the alias table over the cells (q bits, alias cell).
TEXELS_RGBA32UI(BINDING_ENV_TEXELS) env_texels;
TEXELS_RG32UI(BINDING_ENV_ALIAS) env_alias_texels;
vec4 env_texel(uint i) { return uintBitsToFloat(texel_load(env_texels, i)); }
uvec2 env_alias(uint i) { return texel_load(env_alias_texels, i).xy; }
#endif
#if !defined(USE_MIS) && defined(INTEGRATOR_STRATEGY) && INTEGRATOR_STRATEGY == 2 && (defined(FEATURE_ENV_MAP) || defined(FEATURE_BACKGROUND))
#define USE_MIS 1  // BSDF-sampled rays that escape are weighed against environment sampling
#endif
layout(std430, set = 0, binding = BINDING_ACCUM) buffer Accum { vec4 accum[]; };
layout(std430, set = 0, binding = BINDING_STATS) buffer Stats { uint stats[]; };
#ifdef FEATURE_TEXTURES
// (width, height, first texel, flags) per texture; texels are RGBA8 packed in one R32UI texel each
// (lavapipe has no descriptor indexing, so all textures share one texel buffer).
TEXELS_RGBA32UI(BINDING_TEXTURES) texture_table;
TEXELS_R32UI(BINDING_TEXELS) texture_texels;
uvec4 texture_info(uint t) { return texel_load(texture_table, t); }
uint texture_texel(uint i) { return texel_load(texture_texels, i).x; }
// TEXCOORD_0 per triangle vertex, 3 per triangle (BVH order).
TEXELS_RG32UI(BINDING_TRI_UVS) tri_uv_texels;
vec2 tri_uv(uint tri, uint k) { return uintBitsToFloat(texel_load(tri_uv_texels, texel_index3(tri) + k).xy); }
#ifdef FEATURE_NORMAL_MAP
// Tangent per triangle vertex (xyz, w: bitangent sign), 3 per triangle (BVH order).
TEXELS_RGBA32UI(BINDING_TRI_TANGENTS) tri_tangent_texels;
vec4 tri_tangent(uint tri, uint k) { return uintBitsToFloat(texel_load(tri_tangent_texels, texel_index3(tri) + k)); }
#endif
#endif
#ifdef FEATURE_COAT
// The GGX coat's directional albedo tables (src/bsdf_tables/, shaders/bsdf/coat_albedo.glsl).
TEXELS_R32UI(BINDING_COAT_ALBEDO) coat_albedo_texels;
float coat_albedo(int i) { return uintBitsToFloat(texel_load(coat_albedo_texels, i).x); }
#endif
#ifdef FEATURE_AOV
layout(std430, set = 0, binding = BINDING_AOV) buffer Aov { vec4 aov[]; };
#endif

#endif
