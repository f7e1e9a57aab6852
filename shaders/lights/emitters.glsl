// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: sampling a point on the emissive triangles, by area, with the triangle chosen in proportion to
// its emitted power (an alias table built on the host, O(1) per sample), or with --light-sampler bvh
// by the light BVH (lights/light_bvh.glsl), which also weighs distance and orientation. With punctual
// lights the table holds them too (lights/punctual.glsl); select_emitter picks a record of either kind.
//
// The pdf is with respect to AREA on the emitter: p_A(y) = pmf(triangle) / area(triangle). The caller
// converts it to solid angle at the shading point x: p_w = p_A * |x - y|^2 / cos(theta_y).
// Emitters are one-sided: only their front face (glTF winding) radiates.
#ifndef LIGHTS_EMITTERS_GLSL
#define LIGHTS_EMITTERS_GLSL
#include "common/bindings.glsl"
#include "geometry/triangle.glsl"
#include "sampling/warp.glsl"
#include "materials/textures.glsl"

struct EmitterSample {
    vec3 p;        // point on the emitter
    vec3 n;        // unit geometric normal of the emitter (its emitting side)
    vec3 Le;       // emitted radiance (front side)
    float pdf_area;
};

#ifdef LIGHT_SAMPLER_BVH
#include "lights/light_bvh.glsl"
#endif

#if defined(FEATURE_EMISSIVE_TRIANGLES) || defined(FEATURE_PUNCTUAL_LIGHTS)
// One record of the table for shading point ref_p with normal ref_n (pmf e.pmf): in proportion to power
// (the alias table ignores ref_p and ref_n), or by the light BVH's importance at the point. `u` is
// rescaled to where it fell in the record's share (reuse_choice), for the point on the emitter.
Emitter select_emitter(inout float u, vec3 ref_p, vec3 ref_n) {
#ifdef LIGHT_SAMPLER_BVH
    uint slot;
    float pmf;
    bool found = light_bvh_select(ref_p, ref_n, u, slot, pmf);
    Emitter e = emitter_load(slot);
    e.pmf = found ? pmf : 0.0;  // pdf 0: the caller adds nothing
    return e;
#else
    uint count = globals.params.y;
    // Alias table: a uniform slot, then keep it with probability q or take its alias.
    float scaled = u * float(count);
    uint slot = min(uint(scaled), count - 1u);
    float frac = scaled - float(slot);
    Emitter e = emitter_load(slot);
    bool keep = frac < e.q;
    u = reuse_choice(frac, keep ? 0.0 : e.q, keep ? e.q : 1.0 - e.q);
    if (!keep) {
        e = emitter_load(e.alias);
    }
    return e;
#endif
}
#endif

#ifdef FEATURE_EMISSIVE_TRIANGLES
// A point uniformly on the emissive triangle of record `e`.
EmitterSample sample_triangle_emitter(Emitter e, vec2 u_point) {
#ifdef SCENE_INLINE_EMITTER_TRIANGLES
    // A tiny scene's emissive triangles compiled into the kernel (src/inline_scene.rs:
    // T(slot, material, v0, e1, e2)): selects, where the texel fetches would be per-lane loads.
    vec3 v0 = vec3(0.0), e1 = vec3(0.0), e2 = vec3(0.0);
    uint material = 0u;
#define EMITTER_TRIANGLE_SELECT(slot, m, a, b, c) \
    {                                            \
        bool is = e.tri == (slot);               \
        v0 = is ? (a) : v0;                      \
        e1 = is ? (b) : e1;                      \
        e2 = is ? (c) : e2;                      \
        material = is ? (m) : material;          \
    }
    SCENE_INLINE_EMITTER_TRIANGLES(EMITTER_TRIANGLE_SELECT)
#undef EMITTER_TRIANGLE_SELECT
#else
    vec3 v0 = tri_v0(e.tri);
    vec3 e1 = tri_e1(e.tri);
    vec3 e2 = tri_e2(e.tri);
    uint material = tri_material(e.tri);
#endif
    vec3 b = square_to_uniform_triangle(u_point);
    vec3 ng = tri_normal_scaled(e1, e2);
    float area = 0.5 * length(ng);

    EmitterSample s;
    s.p = tri_point(v0, e1, e2, b.yz);
    s.n = ng / (2.0 * area);
#ifdef FEATURE_TEXTURES
    vec2 uv = b.x * tri_uv(e.tri, 0u) + b.y * tri_uv(e.tri, 1u) + b.z * tri_uv(e.tri, 2u);
#else
    vec2 uv = vec2(0.0);
#endif
    s.Le = material_emission(material, uv);
    s.pdf_area = e.pmf / area;
    return s;
}

// A triangle chosen for ref_p with u.x, a point uniformly on it with u.x rescaled and u.y (for scenes
// whose table holds triangles only): the integrator's sequence of steps, for the sampling tests.
EmitterSample sample_emitter(vec2 u, vec3 ref_p, vec3 ref_n) {
    Emitter e = select_emitter(u.x, ref_p, ref_n);
    return sample_triangle_emitter(e, u);
}

#ifdef USE_MIS
// The solid-angle density with which sample_emitter(.., ref_p, ref_n) would have produced the point at
// distance `dist` along unit direction `d` on triangle `tri`: pmf / area * dist^2 / |cos theta_y|.
float emitter_pdf_solid_angle(uint tri, vec3 d, float dist, vec3 ref_p, vec3 ref_n) {
    vec3 ng = tri_geometric_normal_scaled(tri);
    float area = 0.5 * length(ng);
    float cos_y = abs(dot(ng, d)) / (2.0 * area);
#ifdef LIGHT_SAMPLER_BVH
    float pmf = light_bvh_pmf(ref_p, ref_n, tri_light_trail(tri));
#else
    float pmf = tri_light_pmf(tri);
#endif
    return cos_y > 0.0 ? pmf / area * dist * dist / cos_y : 0.0;
}
#endif
#endif

#endif
