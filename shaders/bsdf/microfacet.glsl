// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the GGX (Trowbridge-Reitz) microfacet conductor of glTF's metallic-roughness model: alpha =
// roughness^2, Smith height-correlated masking-shadowing, Schlick Fresnel with F0 = baseColor, sampled
// by the distribution of visible normals (Heitz, "Sampling the GGX Distribution of Visible Normals",
// JCGT 7(4), 2018). Conventions: bsdf/common.glsl (eval includes the cosine).
// Single scattering only: energy lost to multiple scattering between microfacets is not returned
// (tests/sampling_chi2.rs prints the albedo this leaves at each roughness).
#ifndef BSDF_MICROFACET_GLSL
#define BSDF_MICROFACET_GLSL
#include "common/types.glsl"

// Below this alpha, D's denominator underflows in float near the normal and D overflows (textured
// roughness can reach 1/255); such lobes are evaluated and sampled at this alpha (pbrt-v4 treats
// alpha < 1e-3 as effectively smooth for the same reason).
#define GGX_MIN_ALPHA 1e-3

float ggx_d(vec3 h, float a2) {
    float c2 = h.z * h.z;
    float d = c2 * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

// Smith's Lambda for GGX.
float ggx_lambda(vec3 w, float a2) {
    float c2 = w.z * w.z;
    float t2 = max(0.0, 1.0 - c2) / max(c2, 1e-12);
    return 0.5 * (-1.0 + sqrt(1.0 + a2 * t2));
}

vec3 schlick(vec3 f0, float c) {
    float m = clamp(1.0 - c, 0.0, 1.0);
    float m2 = m * m;
    return f0 + (1.0 - f0) * (m2 * m2 * m);
}

vec3 ggx_eval(vec3 f0, float alpha, vec3 wo, vec3 wi) {
    alpha = max(alpha, GGX_MIN_ALPHA);
    if (wo.z <= 0.0 || wi.z <= 0.0) {
        return vec3(0.0);
    }
    vec3 h = normalize(wo + wi);
    float a2 = alpha * alpha;
    float g2 = 1.0 / (1.0 + ggx_lambda(wo, a2) + ggx_lambda(wi, a2));
    return schlick(f0, dot(wo, h)) * (ggx_d(h, a2) * g2 / (4.0 * wo.z));
}

// Solid-angle density of VNDF sampling: G1(wo) D(h) / (4 cos_o).
float ggx_pdf(float alpha, vec3 wo, vec3 wi) {
    alpha = max(alpha, GGX_MIN_ALPHA);
    if (wo.z <= 0.0 || wi.z <= 0.0) {
        return 0.0;
    }
    vec3 h = normalize(wo + wi);
    float a2 = alpha * alpha;
    return ggx_d(h, a2) / ((1.0 + ggx_lambda(wo, a2)) * 4.0 * wo.z);
}

// A visible normal for wo (wo.z > 0): Heitz 2018, listing 1 (stretch the view direction, sample the
// projected hemisphere, unstretch). Its density is G1(wo) max(0, wo.h) D(h) / wo.z.
vec3 ggx_sample_visible_normal(float alpha, vec3 wo, vec2 u) {
    vec3 vh = normalize(vec3(alpha * wo.x, alpha * wo.y, wo.z));
    float lensq = vh.x * vh.x + vh.y * vh.y;
    vec3 t1 = lensq > 0.0 ? vec3(-vh.y, vh.x, 0.0) * inversesqrt(lensq) : vec3(1.0, 0.0, 0.0);
    vec3 t2 = cross(vh, t1);
    float r = sqrt(u.x);
    float phi = 2.0 * PI * u.y;
    float p1 = r * cos(phi);
    float p2 = r * sin(phi);
    float s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * sqrt(max(0.0, 1.0 - p1 * p1)) + s * p2;
    vec3 nh = p1 * t1 + p2 * t2 + sqrt(max(0.0, 1.0 - p1 * p1 - p2 * p2)) * vh;
    return normalize(vec3(alpha * nh.x, alpha * nh.y, max(1e-7, nh.z)));
}

vec3 ggx_sample(vec3 f0, float alpha, vec3 wo, vec2 u, out vec3 wi, out float pdf) {
    alpha = max(alpha, GGX_MIN_ALPHA);
    pdf = 0.0;
    wi = vec3(0.0);
    if (wo.z <= 0.0) {
        return vec3(0.0);
    }
    vec3 h = ggx_sample_visible_normal(alpha, wo, u);
    wi = reflect(-wo, h);
    if (wi.z <= 0.0) {
        return vec3(0.0);  // reflected below the surface: the sample carries nothing
    }
    float a2 = alpha * alpha;
    float lo = ggx_lambda(wo, a2);
    pdf = ggx_d(h, a2) / ((1.0 + lo) * 4.0 * wo.z);
    // f cos / pdf = F G2 / G1(wo)
    return schlick(f0, dot(wo, h)) * ((1.0 + lo) / (1.0 + lo + ggx_lambda(wi, a2)));
}

#endif
