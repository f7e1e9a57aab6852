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
//   - A material is a mixture of lobes chosen with fixed probabilities (glTF's mix of metal, dielectric
//     transmission and diffuse): mirror p_metal, smooth glass p_glass, Lambert the rest. Delta lobes
//     only exist at roughness 0 (rough lobes come with the microfacet BSDFs). bsdf_eval and bsdf_pdf
//     cover the non-delta part (weighted by its probability); bsdf_sample reports whether it drew a
//     delta lobe. Delta code compiles only with FEATURE_SPECULAR.
#ifndef BSDF_COMMON_GLSL
#define BSDF_COMMON_GLSL
#include "common/types.glsl"
#include "bsdf/lambert.glsl"
#include "bsdf/specular.glsl"
#include "bsdf/microfacet.glsl"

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

struct Lobes {
    float metal;       // perfect mirror (roughness 0)
    float glass;       // smooth dielectric (roughness 0)
    float rough_metal; // GGX conductor (roughness > 0)
    float diffuse;     // Lambert
};

Lobes material_lobes(Material m) {
    Lobes l = Lobes(0.0, 0.0, 0.0, 1.0);
#ifdef FEATURE_SPECULAR
    if (m.params.y == 0.0) {
        l.metal = m.params.x;
        l.glass = (1.0 - m.params.x) * m.emission.w;
        l.diffuse = max(0.0, 1.0 - l.metal - l.glass);
    }
#endif
#ifdef FEATURE_MICROFACET
    if (m.params.y > 0.0) {
        l.rough_metal = m.params.x;
        l.diffuse = 1.0 - l.rough_metal;
    }
#endif
    return l;
}

vec3 bsdf_eval(Material m, vec3 wo, vec3 wi) {
    Lobes l = material_lobes(m);
    vec3 f = l.diffuse * lambert_eval(m.base_color.rgb, wo, wi);
#ifdef FEATURE_MICROFACET
    if (l.rough_metal > 0.0) {
        f += l.rough_metal * ggx_eval(m.base_color.rgb, m.params.y * m.params.y, wo, wi);
    }
#endif
    return f;
}

float bsdf_pdf(Material m, vec3 wo, vec3 wi) {
    Lobes l = material_lobes(m);
    float p = l.diffuse * lambert_pdf(wo, wi);
#ifdef FEATURE_MICROFACET
    if (l.rough_metal > 0.0) {
        p += l.rough_metal * ggx_pdf(m.params.y * m.params.y, wo, wi);
    }
#endif
    return p;
}

// u.x picks the lobe, u.yz samples it. `entering`: the hit was on the front face.
vec3 bsdf_sample(Material m, vec3 wo, vec3 u, bool entering, out vec3 wi, out float pdf, out bool delta) {
    Lobes l = material_lobes(m);
    delta = false;
#ifdef FEATURE_SPECULAR
    if (u.x < l.metal) {
        delta = true;
        pdf = l.metal;
        return mirror_sample(m.base_color.rgb, wo, wi);  // (f / p_metal) * p_metal
    }
    if (u.x < l.metal + l.glass) {
        delta = true;
        pdf = l.glass;
        bool thin = (floatBitsToUint(m.params.z) & MATERIAL_FLAG_THIN_WALLED) != 0u;
        return dielectric_sample(m.base_color.rgb, m.params.w, thin, entering, wo, u.y, wi);
    }
#endif
#ifdef FEATURE_MICROFACET
    if (l.rough_metal > 0.0 && (u.x < l.rough_metal || l.diffuse <= 0.0)) {
        // One-sample MIS over the non-delta lobes: weight f_total cos / pdf_total, so the estimate
        // stays unbiased whichever lobe proposed the direction.
        float p_lobe;
        ggx_sample(m.base_color.rgb, m.params.y * m.params.y, wo, u.yz, wi, p_lobe);
        pdf = bsdf_pdf(m, wo, wi);
        return pdf > 0.0 ? bsdf_eval(m, wo, wi) / pdf : vec3(0.0);
    }
    if (l.rough_metal > 0.0) {
        float p_lobe;
        lambert_sample(m.base_color.rgb, wo, u.yz, wi, p_lobe);
        pdf = bsdf_pdf(m, wo, wi);
        return pdf > 0.0 ? bsdf_eval(m, wo, wi) / pdf : vec3(0.0);
    }
#endif
    vec3 w = lambert_sample(m.base_color.rgb, wo, u.yz, wi, pdf);
    pdf *= l.diffuse;  // the lobe's selection probability cancels in the weight
    return w;
}

#endif
