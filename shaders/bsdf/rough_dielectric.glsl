// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the rough dielectric of KHR_materials_transmission at roughness > 0: GGX microfacet reflection
// and transmission (Walter, Marschner, Li, Torrance, "Microfacet Models for Refraction through Rough
// Surfaces", EGSR 2007) with exact Fresnel at the microfacet, Smith height-correlated G2, and visible-
// normal sampling; thin-walled (no KHR_materials_volume) as two rough interfaces summed incoherently.
// Conventions: bsdf/common.glsl (eval includes |cos theta_i|; wo.z > 0, the caller flips the frame).
// `eta` is n_transmitted / n_incident for light crossing from wo's side (ior entering, 1/ior leaving).
// Radiance transport: transmission carries 1 / eta^2, as the smooth dielectric (bsdf/specular.glsl).
// The transmitted part is tinted by `tint` (glTF: baseColor) at each crossing.
//
//   reflection   f cos = F D G2 / (4 cos_o),                         h = normalize(wo + wi)
//   transmission f cos = (1 - F) D G2 |wi.h| |wo.h| / (cos_o (wi.h + wo.h / eta)^2 eta^2),
//                                                                     h = normalize(wo + eta wi)
//   pdf: the visible-normal density G1(wo) (wo.h) D(h) / cos_o times the Jacobian of h -> wi
//        (1 / (4 wo.h) reflecting, |wi.h| / (wi.h + wo.h / eta)^2 refracting) times the choice
//        probability F or 1 - F.
// Thin-walled: R = 2F / (1 + F) per microfacet (F at the real ior); the transmitted direction is the
// reflected one mirrored through the surface plane (no net bending), so both halves share one lobe.
#ifndef BSDF_ROUGH_DIELECTRIC_GLSL
#define BSDF_ROUGH_DIELECTRIC_GLSL
#include "common/types.glsl"
#include "bsdf/microfacet.glsl"
#include "bsdf/specular.glsl"

// The microfacet normal between wo and wi (on +z), or vec3(0) for a pair no microfacet connects.
vec3 rough_dielectric_half(float eta, bool thin, vec3 wo, vec3 wi) {
    bool reflect_pair = wi.z > 0.0;
    vec3 h;
    if (reflect_pair || thin) {
        h = wo + vec3(wi.xy, abs(wi.z));
    } else {
        h = wo + eta * wi;
    }
    float l2 = dot(h, h);
    if (!(l2 > 0.0)) {
        return vec3(0.0);
    }
    h *= inversesqrt(l2);
    if (h.z < 0.0) {
        h = -h;
    }
    vec3 wi_side = thin ? vec3(wi.xy, abs(wi.z)) : wi;
    // Microfacets seen from behind by either direction contribute nothing.
    if (dot(h, wo) <= 0.0 || dot(h, wi_side) * wi_side.z <= 0.0) {
        return vec3(0.0);
    }
    return h;
}

// Fresnel reflectance at microfacet h (thin-walled: of the two-interface slab); cos_t receives the
// refracted cosine about h.
float rough_dielectric_fresnel(float eta, float ior, bool thin, vec3 wo, vec3 h, out float cos_t) {
    float F = fresnel_dielectric(dot(wo, h), thin ? ior : eta, cos_t);
    if (thin) {
        F = F < 1.0 ? 2.0 * F / (1.0 + F) : 1.0;
    }
    return F;
}

vec3 rough_dielectric_eval(vec3 tint, float alpha, float eta, float ior, bool thin, vec3 wo, vec3 wi) {
    alpha = max(alpha, GGX_MIN_ALPHA);
    if (wo.z <= 0.0 || wi.z == 0.0) {
        return vec3(0.0);
    }
    vec3 h = rough_dielectric_half(eta, thin, wo, wi);
    if (h.z <= 0.0) {
        return vec3(0.0);
    }
    float a2 = alpha * alpha;
    float cos_t;
    float F = rough_dielectric_fresnel(eta, ior, thin, wo, h, cos_t);
    float dg = ggx_d(h, a2) / (1.0 + ggx_lambda(wo, a2) + ggx_lambda(wi, a2));
    if (wi.z > 0.0) {
        return vec3(F * dg / (4.0 * wo.z));
    }
    if (thin) {
        return tint * ((1.0 - F) * dg / (4.0 * wo.z));
    }
    float hi = dot(wi, h), ho = dot(wo, h);
    float denom = hi + ho / eta;
    return tint * ((1.0 - F) * dg * abs(hi * ho) / (wo.z * denom * denom * eta * eta));
}

float rough_dielectric_pdf(float alpha, float eta, float ior, bool thin, vec3 wo, vec3 wi) {
    alpha = max(alpha, GGX_MIN_ALPHA);
    if (wo.z <= 0.0 || wi.z == 0.0) {
        return 0.0;
    }
    vec3 h = rough_dielectric_half(eta, thin, wo, wi);
    if (h.z <= 0.0) {
        return 0.0;
    }
    float a2 = alpha * alpha;
    float cos_t;
    float F = rough_dielectric_fresnel(eta, ior, thin, wo, h, cos_t);
    float ho = dot(wo, h);
    float visible = ggx_d(h, a2) * ho / ((1.0 + ggx_lambda(wo, a2)) * wo.z);
    if (wi.z > 0.0) {
        return F * visible / (4.0 * ho);
    }
    if (thin) {
        return (1.0 - F) * visible / (4.0 * ho);
    }
    float hi = dot(wi, h);
    float denom = hi + ho / eta;
    return (1.0 - F) * visible * abs(hi) / (denom * denom);
}

// Propose wi: a visible normal, then reflection with probability F, else refraction through it.
// Returns false when the proposal leaves the lobe (reflected below or refracted above the surface).
// The caller weighs the proposal by eval / pdf (bsdf/common.glsl).
bool rough_dielectric_sample(float alpha, float eta, float ior, bool thin, vec3 wo, vec2 u_h, float u_choice,
                             out vec3 wi) {
    alpha = max(alpha, GGX_MIN_ALPHA);
    wi = vec3(0.0);
    if (wo.z <= 0.0) {
        return false;
    }
    vec3 h = ggx_sample_visible_normal(alpha, wo, u_h);
    float cos_t;
    float F = rough_dielectric_fresnel(eta, ior, thin, wo, h, cos_t);
    if (u_choice < F || thin) {
        wi = reflect(-wo, h);
        if (wi.z <= 0.0) {
            return false;
        }
        if (!(u_choice < F)) {
            wi.z = -wi.z;  // thin-walled transmission: the reflected direction mirrored through the plane
        }
        return true;
    }
    float ho = dot(wo, h);
    wi = normalize(-wo / eta + (ho / eta - cos_t) * h);
    return wi.z < 0.0;
}

#endif
