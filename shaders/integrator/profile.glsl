// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: in-kernel stage timing for `ashlight profile` (compiled only with PROFILE_STAGES, which needs
// VK_KHR_shader_clock's subgroup clock). Each stage adds the clock ticks between its start and stop to a
// per-invocation counter; the host sums the counters over all pixels.
//
// On a SIMD driver every lane of a group runs through every stage together (branches are predicated),
// and a lane only counts the stages it is active in. So the sum over lanes of a stage is the group time
// spent there weighted by its active lanes; the remainder of PROFILE_TOTAL is the time lanes spent
// waiting, masked off, for the rest of their group (divergence), plus camera rays and accumulation.
#ifndef INTEGRATOR_PROFILE_GLSL
#define INTEGRATOR_PROFILE_GLSL
#include "common/types.glsl"

#define PROFILE_TRACE 0     // closest-hit traversal: camera and extension rays
#define PROFILE_SHADOW 1    // any-hit traversal: shadow rays
#define PROFILE_NEE 2       // next-event estimation, its shadow ray included
#define PROFILE_SURFACE 3   // hit point, normals, material and textures, shading frame, lobes
#define PROFILE_BSDF 4      // BSDF sampling, roulette, the next ray
#define PROFILE_TOTAL 5     // the whole sample loop of the invocation
// Counts, not ticks: how full the SIMD groups are in traversal. Per lane: the node visits and triangle
// tests it needed; per group (counted by one elected lane): the iterations the group ran.
#define PROFILE_NODE_VISITS 6
#define PROFILE_NODE_ITERATIONS 7
#define PROFILE_TRI_TESTS 8
#define PROFILE_TRI_ITERATIONS 9
#define PROFILE_SECTIONS 10

#ifdef PROFILE_STAGES
layout(std430, set = 0, binding = BINDING_PROFILE) buffer Profile { uint profile[]; };
uint profile_ticks[PROFILE_SECTIONS];  // constant indices only: registers
void profile_init() {
    for (uint i = 0u; i < uint(PROFILE_SECTIONS); ++i) {
        profile_ticks[i] = 0u;
    }
}
void profile_store(uint pixel_index) {
    for (uint i = 0u; i < uint(PROFILE_SECTIONS); ++i) {
        profile[pixel_index * uint(PROFILE_SECTIONS) + i] = profile_ticks[i];
    }
}
#define PROFILE_COUNT(section) profile_ticks[section] += 1u
#define PROFILE_COUNT_IF(cond, section) if (cond) { profile_ticks[section] += 1u; }
#define PROFILE_COUNT_GROUP(section) if (subgroupElect()) { profile_ticks[section] += 1u; }
#define PROFILE_START(v) uvec2 v = clock2x32ARB()
#define PROFILE_STOP(v, section) profile_ticks[section] += clock2x32ARB().x - v.x
#else
#define PROFILE_COUNT(section)
#define PROFILE_COUNT_IF(cond, section)
#define PROFILE_COUNT_GROUP(section)
#define PROFILE_START(v)
#define PROFILE_STOP(v, section)
#endif

#endif
