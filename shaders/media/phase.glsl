// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: phase functions of participating media, each with exact sampling and its pdf.
//
// Convention: cos_theta = dot(d, wi) between the direction the light travelled before the scattering
// event (d, the ray direction) and after it (wi): cos_theta = 1 is straight on. Every phase function
// here is normalised over the sphere and sampled exactly, so the pdf equals the value and the
// sampling weight is 1:
//   PHASE_ISOTROPIC  1 / (4 pi)
//   PHASE_HG         Henyey-Greenstein, (1 - g^2) / (4 pi (1 + g^2 - 2 g cos)^(3/2)), mean cosine g
//   PHASE_RAYLEIGH   3 / (16 pi) (1 + cos^2)
// Tested by tests/media_chi2.rs through shaders/tests/sampling.comp.
#ifndef MEDIA_PHASE_GLSL
#define MEDIA_PHASE_GLSL
#include "common/types.glsl"
#include "sampling/warp.glsl"

#define PHASE_ISOTROPIC 0u
#define PHASE_HG 1u
#define PHASE_RAYLEIGH 2u

float phase_eval(uint type, float g, float cos_theta) {
    if (type == PHASE_HG) {
        float denom = 1.0 + g * g - 2.0 * g * cos_theta;
        return (1.0 - g * g) / (4.0 * PI * denom * sqrt(max(denom, 1e-30)));
    }
    if (type == PHASE_RAYLEIGH) {
        return 3.0 / (16.0 * PI) * (1.0 + cos_theta * cos_theta);
    }
    return 1.0 / (4.0 * PI);
}

// cos_theta by inverting the CDF of each phase function at u.
float phase_sample_cos(uint type, float g, float u) {
    if (type == PHASE_HG && abs(g) > 1e-3) {
        // F(mu) = (1 - g^2) / (2 g) ((1 + g^2 - 2 g mu)^(-1/2) - 1 / (1 + g)), solved for mu.
        float s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
        return clamp((1.0 + g * g - s * s) / (2.0 * g), -1.0, 1.0);
    }
    if (type == PHASE_RAYLEIGH) {
        // F(mu) = (mu^3 + 3 mu + 4) / 8: the depressed cubic mu^3 + 3 mu - z' = 0 with z' = 8u - 4 has
        // the one real root A - 1/A, A = cbrt(z + sqrt(z^2 + 1)), z = 4u - 2 (Cardano).
        float z = 4.0 * u - 2.0;
        float a = pow(z + sqrt(z * z + 1.0), 1.0 / 3.0);  // z + sqrt(z^2 + 1) > 0 for every z
        return clamp(a - 1.0 / a, -1.0, 1.0);
    }
    return 1.0 - 2.0 * u;  // isotropic (and HG with |g| <= 1e-3, within 3e-3 relative of its pdf)
}

// A direction scattered from the travel direction d; pdf = phase_eval (exact sampling).
vec3 phase_sample(uint type, float g, vec3 d, vec2 u, out float pdf) {
    float c = phase_sample_cos(type, g, u.x);
    float s = sqrt(max(0.0, 1.0 - c * c));
    float phi = 2.0 * PI * u.y;
    vec3 t, b;
    onb_from_normal(d, t, b);
    vec3 wi = normalize(s * cos(phi) * t + s * sin(phi) * b + c * d);
    pdf = phase_eval(type, g, c);
    return wi;
}

#endif
