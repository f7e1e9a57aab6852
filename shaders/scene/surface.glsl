// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the surface interaction at a ray hit: position, normals, material, sidedness.
#ifndef SCENE_SURFACE_GLSL
#define SCENE_SURFACE_GLSL
#include "common/bindings.glsl"
#include "bvh/trace.glsl"

struct SurfaceInteraction {
    vec3 p;          // hit position, interpolated from the vertices (more precise than o + t d)
    vec3 ng;         // unit geometric normal on the side the BSDF is evaluated (see `front`)
    vec3 ns;         // unit shading normal, same side as ng
    vec3 wo;         // unit direction towards the previous vertex
    uint material;
    uint tri;
    uint coplanar;   // the slots a ray leaving it cannot hit (tri_coplanar_mask; bvh_trace's skip)
    bool front;      // the ray hit the front face (glTF winding)
    bool scatters;   // a BSDF is defined on the hit side: front faces, or either side when doubleSided
#ifdef FEATURE_TEXTURES
    vec2 uv;         // TEXCOORD_0, interpolated
#endif
#ifdef FEATURE_NORMAL_MAP
    vec4 tangent;    // interpolated tangent (xyz, front side), w: bitangent sign
#endif
};

SurfaceInteraction surface_interaction(Ray ray, Hit hit) {
    SurfaceInteraction si;
    vec3 v0 = tri_v0(hit.tri);
    vec3 e1 = tri_e1(hit.tri);
    vec3 e2 = tri_e2(hit.tri);
    float b0 = 1.0 - hit.bary.x - hit.bary.y;
    si.p = tri_point(v0, e1, e2, hit.bary);
    si.ng = normalize(tri_normal_scaled(e1, e2));
#ifdef FEATURE_VERTEX_NORMALS
    vec3 n = b0 * tri_normal(hit.tri, 0u) + hit.bary.x * tri_normal(hit.tri, 1u) + hit.bary.y * tri_normal(hit.tri, 2u);
    float len2 = dot(n, n);
    si.ns = len2 > 0.0 ? n * inversesqrt(len2) : si.ng;
    // Vertex normals are authored for the front side; keep them in the geometric normal's hemisphere.
    if (dot(si.ns, si.ng) < 0.0) {
        si.ns = -si.ns;
    }
#else
    si.ns = si.ng;
#endif
    si.wo = -ray.d;
#ifdef FEATURE_NORMAL_MAP
    vec4 t0 = tri_tangent(hit.tri, 0u);
    si.tangent = b0 * t0 + hit.bary.x * tri_tangent(hit.tri, 1u) + hit.bary.y * tri_tangent(hit.tri, 2u);
    si.tangent.w = t0.w < 0.0 ? -1.0 : 1.0;
#endif
#ifdef FEATURE_TEXTURES
    si.uv = b0 * tri_uv(hit.tri, 0u) + hit.bary.x * tri_uv(hit.tri, 1u) + hit.bary.y * tri_uv(hit.tri, 2u);
#endif
    si.material = tri_material(hit.tri);
    si.tri = hit.tri;
    si.coplanar = tri_coplanar_mask(hit.tri);
    si.front = dot(si.ng, si.wo) > 0.0;
    bool double_sided = (material_flags(si.material) & MATERIAL_FLAG_DOUBLE_SIDED) != 0u;
    // Transmissive materials scatter from both sides (rays inside the glass hit back faces).
    bool transmissive = false;
#if defined(FEATURE_SPECULAR) || defined(FEATURE_ROUGH_GLASS)
    transmissive = material_transmission(si.material) > 0.0;
#endif
    si.scatters = si.front || double_sided || transmissive;
    if (!si.front) {
        si.ng = -si.ng;
        si.ns = -si.ns;
    }
    return si;
}

// A ray origin just off the surface at p, on the side of n (see geometry/ray.glsl).
vec3 spawn_origin(vec3 p, vec3 n) {
    return offset_ray_origin(p, n, globals.scene.x);
}

#endif
