// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the environment light: radiance arriving from infinitely far along a world direction, its
// sampling, and its solid-angle pdf. One of
//   FEATURE_ENV_MAP     a lat-long map (src/env_map.rs: orientation, lookup, the sampling distribution)
//   FEATURE_BACKGROUND  a constant radiance (`--background`), sampled uniformly over the sphere
// (the host never sets both; FEATURE_ENV_MAP wins if it did).
//
// Map convention (the Mitsuba peer's default): the map-frame direction m = (x, y, z) reads
// u = 0.5 + atan2(z, x) / 2pi, v = acos(y) / pi; texel (i, r) centred at ((i + 1/2)/W, (r + 1/2)/H);
// bilinear, periodic in u, clamped in v. World to map frame: m = rot_y(-R) d (`--env-rotate R`).
// Sampling: an alias table over the W x H cells (pmf in the texel's w), then a uniform point in the
// cell: p_omega = pmf * W * H / (2 pi^2 sin theta).
#ifndef LIGHTS_ENVIRONMENT_GLSL
#define LIGHTS_ENVIRONMENT_GLSL
#include "common/bindings.glsl"
#include "sampling/rng.glsl"

#if defined(FEATURE_ENV_MAP) || defined(FEATURE_BACKGROUND)
#define HAS_ENVIRONMENT 1
#endif
// The environment is light-sampled (at surfaces and, with media, at medium vertices; shadow rays
// towards it carry the transmittance of the media they cross).
#ifdef HAS_ENVIRONMENT
#define ENV_LIGHT_SAMPLING 1
#else
#define ENV_LIGHT_SAMPLING 0
#endif
#ifdef HAS_ENVIRONMENT

struct EnvSample {
    vec3 wi;    // world direction towards the environment
    vec3 Le;    // radiance arriving from it
    float pdf;  // solid-angle density (0: no sample)
};

#ifdef FEATURE_ENV_MAP
vec3 env_to_map(vec3 d) {
    float c = globals.env.y, s = globals.env.z;  // cos R, sin R
    return vec3(c * d.x - s * d.z, d.y, s * d.x + c * d.z);
}

vec3 env_from_map(vec3 m) {
    float c = globals.env.y, s = globals.env.z;
    return vec3(c * m.x + s * m.z, m.y, -s * m.x + c * m.z);
}

vec2 env_map_uv(vec3 m) {
    float u = 0.5 + atan(m.z, m.x) * (0.5 * INV_PI);
    u -= floor(u);
    // theta = acos(y), computed as atan(sin, cos): llvmpipe's acos is off by up to 5e-5 * pi (a
    // fortieth of a row of a 512-row map), its atan by float rounding (tests/env_map.rs).
    return vec2(u, atan(length(m.xz), m.y) * INV_PI);
}

vec3 env_fetch(int i, int r) {
    int w = int(globals.env_dims.x);
    int h = int(globals.env_dims.y);
    i = i % w;
    i = i < 0 ? i + w : i;
    r = clamp(r, 0, h - 1);
    return env_texel(uint(r * w + i)).rgb;
}

// Bilinear lookup at (u, v), unscaled.
vec3 env_lookup(vec2 uv) {
    float x = uv.x * float(globals.env_dims.x) - 0.5;
    float y = uv.y * float(globals.env_dims.y) - 0.5;
    float x0 = floor(x), y0 = floor(y);
    float fx = x - x0, fy = y - y0;
    int i = int(x0), r = int(y0);
    vec3 top = mix(env_fetch(i, r), env_fetch(i + 1, r), fx);
    vec3 bottom = mix(env_fetch(i, r + 1), env_fetch(i + 1, r + 1), fx);
    return globals.env.x * mix(top, bottom, fy);
}

vec3 env_radiance(vec3 d) {
    return env_lookup(env_map_uv(env_to_map(d)));
}

// The density of env_sample in solid angle at world direction d.
float env_pdf(vec3 d) {
    vec3 m = env_to_map(d);
    vec2 uv = env_map_uv(m);
    uint w = globals.env_dims.x, h = globals.env_dims.y;
    uint i = min(uint(uv.x * float(w)), w - 1u);
    uint r = min(uint(uv.y * float(h)), h - 1u);
    float sin_theta = length(m.xz);  // accurate near the poles, where 1 - y^2 cancels
    float pmf = env_texel(r * w + i).w;
    return sin_theta > 0.0 ? pmf * float(w) * float(h) / (2.0 * PI * PI * sin_theta) : 0.0;
}

// Draws two more numbers from rng (the cell and the alias coin); u_point places the point in the cell.
EnvSample env_sample(inout Rng rng, vec2 u_point) {
    uint w = globals.env_dims.x, h = globals.env_dims.y;
    uint n = w * h;
    uint hi, lo;
    umulExtended(rng_next_uint(rng), n, hi, lo);  // a uniform cell: floor(bits * n / 2^32)
    uint slot = hi;
    uvec2 a = env_alias(slot);
    if (!(rng_next(rng) < uintBitsToFloat(a.x))) {
        slot = a.y;
    }
    uint r = slot / w, i = slot - r * w;
    vec2 uv = vec2((float(i) + u_point.x) / float(w), (float(r) + u_point.y) / float(h));
    float theta = uv.y * PI;
    float phi = 2.0 * PI * (uv.x - 0.5);
    float sin_theta = sin(theta);
    vec3 m = vec3(sin_theta * cos(phi), cos(theta), sin_theta * sin(phi));
    EnvSample s;
    s.wi = env_from_map(m);
    s.Le = env_lookup(uv);
    float pmf = env_texel(slot).w;
    s.pdf = sin_theta > 0.0 ? pmf * float(n) / (2.0 * PI * PI * sin_theta) : 0.0;
    return s;
}
#else
vec3 env_radiance(vec3 d) {
    return globals.background.rgb;
}

float env_pdf(vec3 d) {
    return 0.25 * INV_PI;
}

// Uniform over the sphere; draws nothing more from rng.
EnvSample env_sample(inout Rng rng, vec2 u) {
    float z = 1.0 - 2.0 * u.x;
    float r = sqrt(max(0.0, 1.0 - z * z));
    float phi = 2.0 * PI * u.y;
    return EnvSample(vec3(r * cos(phi), r * sin(phi), z), globals.background.rgb, 0.25 * INV_PI);
}
#endif

// Whether an environment sample can carry light (a positive pdf, some radiance): callers skip its
// shadow ray otherwise. Always true for a constant background, whose host never compiles a black one
// in: there the test would read uniforms alone, which Mesa 22.3's lavapipe specialises the kernel on
// at every dispatch (see opaque_zero in pathtrace.comp).
bool env_sample_carries_light(EnvSample s) {
#ifdef FEATURE_ENV_MAP
    return s.pdf > 0.0 && any(notEqual(s.Le, vec3(0.0)));
#else
    return true;
#endif
}

// Light selection between the environment and the emitter table, kept in this one function (a light
// BVH will replace it): the environment with the probability the host computed from the powers
// (src/lights.rs env_selection_probability), 1 without an emitter table.
float light_select_env_probability() {
#if defined(FEATURE_EMISSIVE_TRIANGLES) || defined(FEATURE_PUNCTUAL_LIGHTS)
    return globals.env.w;
#else
    return 1.0;
#endif
}
#endif

#endif
