// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: homogeneous media: transmittance, the emission integral along a segment, and free-flight
// distance sampling with the per-channel extinction handled without bias.
//
// Along a segment of length t in a medium of extinction sigma_t = sigma_a + sigma_s (per RGB channel):
//   T(t) = exp(-sigma_t t)                                       (Beer-Lambert, per channel)
//   emission reaching the start: integral_0^t T(s) j ds = j (1 - T(t)) / sigma_t
// Free flight with spectral MIS (the one-sample balance heuristic over the three channels, what
// pbrt-v4's hero wavelength and Mitsuba's channel sampling reduce to for RGB): pick a channel c
// uniformly, draw t ~ sigma_t[c] exp(-sigma_t[c] t); the distance then has the mixture density
//   pdf(t) = mean_k sigma_t[k] T_k(t)     and passes the surface at t_max with P = mean_k T_k(t_max),
// so a collision weighs the throughput by sigma_s T(t) / pdf(t) and a passage by T(t_max) / P. Both
// are exact for every channel, also where one channel's sigma_t is 0 or far from the others.
#ifndef MEDIA_HOMOGENEOUS_GLSL
#define MEDIA_HOMOGENEOUS_GLSL
#include "common/types.glsl"

vec3 medium_transmittance(vec3 sigma_t, float t) {
    // exp(-0 * inf) would be NaN: a clear channel transmits everything.
    return vec3(sigma_t.r > 0.0 ? exp(-sigma_t.r * t) : 1.0, sigma_t.g > 0.0 ? exp(-sigma_t.g * t) : 1.0,
                sigma_t.b > 0.0 ? exp(-sigma_t.b * t) : 1.0);
}

// integral_0^t T(s) ds per channel: (1 - T(t)) / sigma_t, t where sigma_t = 0 (series for small
// sigma_t t, where 1 - exp cancels).
vec3 medium_emission_integral(vec3 sigma_t, float t) {
    vec3 r;
    for (int k = 0; k < 3; ++k) {
        float x = sigma_t[k] * t;
        r[k] = x < 1e-4 ? t * (1.0 - 0.5 * x) : (1.0 - exp(-x)) / sigma_t[k];
    }
    return r;
}

// Free-flight sampling: returns true for a collision at t < t_max, with weight = sigma_s T(t) / pdf(t)
// (the albedo for a grey medium); false for a passage to t_max, with weight = T(t_max) / P. A zero
// probability (all channels opaque over an infinite segment) gives a zero weight.
bool medium_free_flight(vec3 sigma_t, vec3 sigma_s, float t_max, vec2 u, out float t, out vec3 weight) {
    uint c = min(uint(u.x * 3.0), 2u);
    float s = sigma_t[c];
    t = s > 0.0 ? -log(1.0 - u.y) / s : FLOAT_INF;
    if (t < t_max) {
        vec3 tr = medium_transmittance(sigma_t, t);
        float pdf = dot(sigma_t * tr, vec3(1.0 / 3.0));
        weight = pdf > 0.0 ? sigma_s * tr / pdf : vec3(0.0);
        return true;
    }
    t = t_max;
    vec3 tr = medium_transmittance(sigma_t, t_max);
    float p = dot(tr, vec3(1.0 / 3.0));
    weight = p > 0.0 ? tr / p : vec3(0.0);
    return false;
}

#endif
