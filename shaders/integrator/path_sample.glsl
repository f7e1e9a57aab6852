// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: what one camera sample carries out of the path loop (its radiance, and with FEATURE_AOV the
// per-bounce split and first-hit data), and the per-pixel running sums it is added to.
// Without FEATURE_AOV everything here but the radiance compiles away.
#ifndef INTEGRATOR_PATH_SAMPLE_GLSL
#define INTEGRATOR_PATH_SAMPLE_GLSL
#include "common/bindings.glsl"
#include "scene/surface.glsl"
#include "materials/textures.glsl"

struct PathSample {
    vec3 L;  // the sample's radiance estimate
#ifdef FEATURE_AOV
    vec3 bounce[AOV_BOUNCE_BINS];  // L split by number of bounces (last bin: that many or more)
    vec3 albedo;
    vec3 normal;
    float depth;
    bool hit;
#endif
};

PathSample path_sample_init() {
    PathSample ps;
    ps.L = vec3(0.0);
#ifdef FEATURE_AOV
    for (uint i = 0u; i < uint(AOV_BOUNCE_BINS); ++i) {
        ps.bounce[i] = vec3(0.0);
    }
    ps.albedo = vec3(0.0);
    ps.normal = vec3(0.0);
    ps.depth = 0.0;
    ps.hit = false;
#endif
    return ps;
}

// Add a radiance contribution that reached the camera after `bounces` scattering events.
void add_contribution(inout PathSample ps, vec3 c, uint bounces) {
    ps.L += c;
#ifdef FEATURE_AOV
    ps.bounce[min(bounces, uint(AOV_BOUNCE_BINS) - 1u)] += c;
#endif
}

void record_first_hit(inout PathSample ps, SurfaceInteraction si, float t) {
#ifdef FEATURE_AOV
    ps.albedo = resolve_material(si).base_color.rgb;
    ps.normal = si.ns;
    ps.depth = t;
    ps.hit = true;
#endif
}

struct PixelSums {
#ifdef FEATURE_AOV
    vec4 v[AOV_STRIDE];
#else
    uint unused;
#endif
};

PixelSums load_pixel_sums(uint pixel_index) {
    PixelSums s;
#ifdef FEATURE_AOV
    for (uint i = 0u; i < uint(AOV_STRIDE); ++i) {
        s.v[i] = aov[pixel_index * uint(AOV_STRIDE) + i];
    }
#else
    s.unused = 0u;
#endif
    return s;
}

void accumulate_pixel_sums(inout PixelSums s, PathSample ps) {
#ifdef FEATURE_AOV
    for (uint i = 0u; i < uint(AOV_BOUNCE_BINS); ++i) {
        s.v[i].rgb += ps.bounce[i];
    }
    if (ps.hit) {
        s.v[AOV_ALBEDO] += vec4(ps.albedo, ps.depth);
        s.v[AOV_NORMAL] += vec4(ps.normal, 1.0);
    }
    s.v[AOV_SECOND_MOMENT].rgb += ps.L * ps.L;
#endif
}

void store_pixel_sums(uint pixel_index, PixelSums s) {
#ifdef FEATURE_AOV
    for (uint i = 0u; i < uint(AOV_STRIDE); ++i) {
        aov[pixel_index * uint(AOV_STRIDE) + i] = s.v[i];
    }
#endif
}

#endif
