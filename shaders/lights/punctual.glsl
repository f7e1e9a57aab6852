// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: KHR_lights_punctual lights (point, spot, directional) as entries of the emitter table.
//
// A punctual light is a delta distribution: at a shading point x it lights from exactly one direction,
// so it is reached by light sampling only (a BSDF-sampled ray never hits it; with MIS its weight is 1).
// Units follow the Mitsuba peer's convention (1 cd = 1 W/sr, 1 lux = 1 W/m^2):
//   point        L-equivalent  I / d^2 * range window
//   spot         I / d^2 * range window * cone falloff (the glTF spec's reference formula:
//                saturate((cos_theta - cos_outer) / (cos_inner - cos_outer))^2)
//   directional  E (irradiance on a surface facing the light)
// The range window is the spec's recommendation, clamp(1 - (d / range)^4, 0, 1) (inv_range 0: none).
// Each kind has its own function: the light-BVH and environment code handle them apart.
#ifndef LIGHTS_PUNCTUAL_GLSL
#define LIGHTS_PUNCTUAL_GLSL
#include "common/bindings.glsl"

#ifdef FEATURE_PUNCTUAL_LIGHTS
// Light arriving at x from a punctual light: unit direction towards the light, the distance to it
// (FLOAT_INF for a directional light) and the incident "radiance times solid angle" (W/m^2).
struct PunctualSample {
    vec3 wi;
    float dist;
    vec3 Li;
};

float punctual_range_window(PunctualLight l, float dist) {
    float r = dist * l.inv_range;
    float r2 = r * r;
    return clamp(1.0 - r2 * r2, 0.0, 1.0);
}

PunctualSample point_light_sample(PunctualLight l, vec3 x) {
    vec3 to_light = l.position - x;
    float dist2 = dot(to_light, to_light);
    PunctualSample s;
    s.dist = sqrt(dist2);
    s.wi = to_light / s.dist;
    s.Li = dist2 > 0.0 ? l.intensity * (punctual_range_window(l, s.dist) / dist2) : vec3(0.0);
    return s;
}

// glTF's smooth cone falloff: 1 inside the inner cone, 0 outside the outer, squared linear ramp in
// cos(theta) between them (KHR_lights_punctual README, "Inner and Outer Cone Angles"), without its
// sample code's 1e-3 floor on cos_inner - cos_outer (a hard edge when they are equal; src/lights.rs).
float spot_falloff(PunctualLight l, vec3 wi) {
    float cd = dot(l.direction, -wi);
    float a = clamp((cd - l.cos_outer) * l.angle_scale, 0.0, 1.0);
    return a * a;
}

PunctualSample spot_light_sample(PunctualLight l, vec3 x) {
    PunctualSample s = point_light_sample(l, x);
    s.Li *= spot_falloff(l, s.wi);
    return s;
}

PunctualSample directional_light_sample(PunctualLight l) {
    PunctualSample s;
    s.wi = -l.direction;
    s.dist = FLOAT_INF;
    s.Li = l.intensity;
    return s;
}

// The light of emitter-table record `e` (a punctual kind) at x.
PunctualSample punctual_sample(Emitter e, vec3 x) {
    uint kind = emitter_kind(e);
    PunctualLight l = punctual_light_load(emitter_index(e));
    if (kind == EMITTER_KIND_POINT) {
        return point_light_sample(l, x);
    } else if (kind == EMITTER_KIND_SPOT) {
        return spot_light_sample(l, x);
    }
    return directional_light_sample(l);
}
#endif

#endif
