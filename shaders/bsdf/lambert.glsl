// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the Lambertian (ideal diffuse) BRDF, f = albedo / pi, sampled by the cosine-weighted hemisphere.
// Conventions: bsdf/common.glsl. Reflection only: zero when wo or wi is below the surface.
#ifndef BSDF_LAMBERT_GLSL
#define BSDF_LAMBERT_GLSL
#include "sampling/warp.glsl"

vec3 lambert_eval(vec3 albedo, vec3 wo, vec3 wi) {
    if (wo.z <= 0.0 || wi.z <= 0.0) {
        return vec3(0.0);
    }
    return albedo * (INV_PI * wi.z);
}

float lambert_pdf(vec3 wo, vec3 wi) {
    return wo.z > 0.0 ? cosine_hemisphere_pdf(wi.z) : 0.0;
}

// Weight f * cos / pdf = albedo exactly: cosine sampling cancels the cosine and the 1/pi.
vec3 lambert_sample(vec3 albedo, vec3 wo, vec2 u, out vec3 wi, out float pdf) {
    wi = square_to_cosine_hemisphere(u);
    pdf = cosine_hemisphere_pdf(wi.z);
    if (wo.z <= 0.0 || pdf <= 0.0) {
        return vec3(0.0);
    }
    return albedo;
}

#endif
