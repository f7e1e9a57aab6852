// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the delta (perfectly specular) lobes: a perfect mirror (glTF metal at roughness 0) and a smooth
// dielectric (KHR_materials_transmission at roughness 0), solid or thin-walled.
// Conventions: bsdf/common.glsl. Delta lobes have no eval or pdf (both are Dirac deltas): sampling
// returns the weight f cos / pdf directly, and the caller treats the vertex as specular (no light
// sampling through it, emission after it counted in full).
#ifndef BSDF_SPECULAR_GLSL
#define BSDF_SPECULAR_GLSL
#include "common/types.glsl"

// Mirror with glTF's conductor Fresnel: Schlick's approximation with F0 = baseColor.
vec3 mirror_sample(vec3 f0, vec3 wo, out vec3 wi) {
    wi = vec3(-wo.x, -wo.y, wo.z);
    if (wo.z <= 0.0) {
        return vec3(0.0);
    }
    float m = 1.0 - wo.z;
    float m2 = m * m;
    return f0 + (1.0 - f0) * (m2 * m2 * m);
}

// Unpolarised Fresnel reflectance of a smooth dielectric interface for incident cosine cos_i > 0 and
// relative index eta = n_transmitted / n_incident; cos_t receives the refracted cosine (0 under total
// internal reflection, where the reflectance is 1). pbrt-v4 FrDielectric.
float fresnel_dielectric(float cos_i, float eta, out float cos_t) {
    float sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if (sin2_t >= 1.0) {
        cos_t = 0.0;
        return 1.0;
    }
    cos_t = sqrt(max(0.0, 1.0 - sin2_t));
    float r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    float r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    return 0.5 * (r_parl * r_parl + r_perp * r_perp);
}

// Smooth dielectric, reflection or refraction chosen in proportion to the Fresnel reflectance (so the
// weight is 1 for reflection). `entering`: wo is on the outside (front face). Radiance transport: the
// refracted weight carries (eta_i / eta_t)^2 (pbrt's "radiance" mode), which cancels over a path that
// enters and leaves. Thin-walled (no KHR_materials_volume, per the glTF spec): two interfaces summed
// incoherently, R' = 2R / (1 + R), and the transmitted ray goes on undeflected.
vec3 dielectric_sample(vec3 tint, float ior, bool thin, bool entering, vec3 wo, float u, out vec3 wi) {
    float cos_i = wo.z;
    if (cos_i <= 0.0) {
        wi = vec3(0.0);
        return vec3(0.0);
    }
    float eta = entering ? ior : 1.0 / ior;
    float cos_t;
    float R = fresnel_dielectric(cos_i, thin ? ior : eta, cos_t);
    if (thin) {
        R = R < 1.0 ? 2.0 * R / (1.0 + R) : 1.0;
    }
    if (u < R) {
        wi = vec3(-wo.x, -wo.y, wo.z);
        return vec3(1.0);
    }
    if (thin) {
        wi = -wo;
        return tint;
    }
    // Refraction: wi = -wo / eta + (cos_i / eta - cos_t) n, with n = +z.
    wi = normalize(vec3(-wo.x / eta, -wo.y / eta, -cos_t));
    return tint / (eta * eta);
}

#endif
