// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the one BSDF interface, and its conventions, written once.
//
// Conventions (as Mitsuba 3's bsdf.h):
//   - Directions are in the local shading frame: the shading normal is +z; wo points towards the viewer
//     (the previous vertex), wi towards the next vertex / the light. Both are unit vectors.
//   - bsdf_eval(m, wo, wi) returns f(wo, wi) * cos(theta_i): the cosine factor is INCLUDED.
//   - bsdf_pdf(m, wo, wi) is the solid-angle density bsdf_sample would pick wi with.
//   - bsdf_sample(m, wo, u, out wi, out pdf) returns the sample weight f * cos(theta_i) / pdf (zero
//     when the sample is rejected); it is the factor the path throughput beta is multiplied by.
//   - Surfaces are one-sided unless the material is doubleSided: the caller flips the frame for the
//     back face of a doubleSided material, and never calls a BSDF from the back of a one-sided one.
// Materials dispatch on their type here (only Lambert exists so far; later lobes add cases).
#ifndef BSDF_COMMON_GLSL
#define BSDF_COMMON_GLSL
#include "common/types.glsl"
#include "bsdf/lambert.glsl"

struct Frame {
    vec3 t;
    vec3 b;
    vec3 n;
};

Frame frame_from_normal(vec3 n) {
    Frame f;
    f.n = n;
    onb_from_normal(n, f.t, f.b);
    return f;
}

vec3 to_local(Frame f, vec3 v) { return vec3(dot(v, f.t), dot(v, f.b), dot(v, f.n)); }
vec3 to_world(Frame f, vec3 v) { return v.x * f.t + v.y * f.b + v.z * f.n; }

vec3 bsdf_eval(Material m, vec3 wo, vec3 wi) { return lambert_eval(m.base_color.rgb, wo, wi); }
float bsdf_pdf(Material m, vec3 wo, vec3 wi) { return lambert_pdf(wo, wi); }
vec3 bsdf_sample(Material m, vec3 wo, vec2 u, out vec3 wi, out float pdf) {
    return lambert_sample(m.base_color.rgb, wo, u, wi, pdf);
}

#endif
