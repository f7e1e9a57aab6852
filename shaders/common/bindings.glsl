// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the megakernel's descriptor set. Buffers of features the scene does not use are not declared
// (and not bound): the host builds the descriptor set layout from the same feature set.
#ifndef COMMON_BINDINGS_GLSL
#define COMMON_BINDINGS_GLSL
#include "common/types.glsl"

layout(std430, set = 0, binding = BINDING_GLOBALS) readonly buffer GlobalsBuf { Globals globals; };
#include "geometry/buffers.glsl"
#ifdef FEATURE_VERTEX_NORMALS
layout(std430, set = 0, binding = BINDING_TRI_NORMALS) readonly buffer TriNormals { vec4 tri_normals[]; };
#endif
layout(std430, set = 0, binding = BINDING_MATERIALS) readonly buffer Materials { Material materials[]; };
#ifdef FEATURE_EMISSIVE_TRIANGLES
layout(std430, set = 0, binding = BINDING_EMITTERS) readonly buffer Emitters { Emitter emitters[]; };
#if defined(INTEGRATOR_STRATEGY) && INTEGRATOR_STRATEGY == 2
// MIS needs the light-sampling pdf of any emitter a BSDF-sampled ray hits: the selection probability
// per triangle (BVH order; 0 for triangles that do not emit).
#define USE_MIS 1
layout(std430, set = 0, binding = BINDING_TRI_LIGHT_PMF) readonly buffer TriLightPmf { float tri_light_pmf[]; };
#endif
#endif
layout(std430, set = 0, binding = BINDING_ACCUM) buffer Accum { vec4 accum[]; };
layout(std430, set = 0, binding = BINDING_STATS) buffer Stats { uint stats[]; };
#ifdef FEATURE_TEXTURES
// (width, height, first texel, flags) per texture; texels are RGBA8 packed in one uint each
// (lavapipe has no descriptor indexing, so all textures share one storage buffer).
layout(std430, set = 0, binding = BINDING_TEXTURES) readonly buffer Textures { uvec4 textures[]; };
layout(std430, set = 0, binding = BINDING_TEXELS) readonly buffer Texels { uint texels[]; };
// TEXCOORD_0 per triangle vertex, 3 per triangle (BVH order).
layout(std430, set = 0, binding = BINDING_TRI_UVS) readonly buffer TriUvs { vec2 tri_uvs[]; };
#ifdef FEATURE_NORMAL_MAP
// Tangent per triangle vertex (xyz, w: bitangent sign), 3 per triangle (BVH order).
layout(std430, set = 0, binding = BINDING_TRI_TANGENTS) readonly buffer TriTangents { vec4 tri_tangents[]; };
#endif
#endif
#ifdef FEATURE_COAT
// The GGX coat's directional albedo tables (src/bsdf_tables/, shaders/bsdf/coat_albedo.glsl).
layout(std430, set = 0, binding = BINDING_COAT_ALBEDO) readonly buffer CoatAlbedo { float coat_albedo[]; };
#endif
#ifdef FEATURE_AOV
layout(std430, set = 0, binding = BINDING_AOV) buffer Aov { vec4 aov[]; };
#endif

#endif
