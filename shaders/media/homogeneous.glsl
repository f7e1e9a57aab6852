// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: homogeneous media: transmittance, the emission integral along a segment, and free-flight
// distance sampling with the per-channel extinction handled without bias.
//
// Along a segment of length t in a medium of extinction sigma_t = sigma_a + sigma_s (per RGB channel):
//   T(t) = exp(-sigma_t t)                                       (Beer-Lambert, per channel)
//   emission reaching the start: integral_0^t T(s) j ds = j (1 - T(t)) / sigma_t
// Free flight with spectral MIS over the three channels, at the level of whole paths as pbrt-v4 does
// with its hero wavelength: each path picks a hero channel c uniformly and draws every distance from
// sigma_t[c], t ~ sigma_t[c] exp(-sigma_t[c] t) (a collision) or a passage to t_max with T_c(t_max).
// The path is weighed by the balance heuristic over the three channels' sampling strategies,
// F / mean_k P_k, with F the path's contribution and P_k its density had channel k been the hero.
// The integrator keeps B = F / P_c and R_k = P_k / P_c as running products, scaled so that
// mean(R) = 1 (then B itself is the weight: media_spectral_mis). Per segment the factors are
//   collision: f = sigma_s T(t),  p_k = sigma_t[k] T_k(t);    passage: f = T(t_max),  p_k = T_k(t_max).
// Over one segment this is the mixture density mean_k p_k, exact for every channel, also where one
// channel's sigma_t is 0 or far from the others; over many, the ratios do not multiply up.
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

// Free-flight sampling from the hero channel c at u: returns true for a collision at t < t_max, false
// for a passage to t_max; f_over_p = f / p_c and ratio = p / p_c (see above). An event of probability
// zero (underflow) gives f_over_p = 0.
bool medium_free_flight(vec3 sigma_t, vec3 sigma_s, float t_max, uint c, float u, out float t, out vec3 f_over_p,
                        out vec3 ratio) {
    float s = sigma_t[c];
    t = s > 0.0 ? -log(1.0 - u) / s : FLOAT_INF;
    bool collided = t < t_max;
    t = collided ? t : t_max;
    vec3 tr = medium_transmittance(sigma_t, t);
    vec3 f = collided ? sigma_s * tr : tr;
    vec3 p = collided ? sigma_t * tr : tr;
    float pc = p[c];
    f_over_p = pc > 0.0 ? f / pc : vec3(0.0);
    ratio = pc > 0.0 ? p / pc : vec3(1.0);
    return collided;
}

// One segment's factors into the path's (beta, r): beta = B / mean(R), r = R / mean(R).
void media_spectral_mis(inout vec3 beta, inout vec3 r, vec3 f_over_p, vec3 ratio) {
    r *= ratio;
    float m = dot(r, vec3(1.0 / 3.0));
    beta = m > 0.0 ? beta * f_over_p / m : vec3(0.0);
    r = m > 0.0 ? r / m : vec3(1.0);
}

#endif
