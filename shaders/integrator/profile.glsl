// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: in-kernel stage timing for `ashlight profile` (compiled only with PROFILE_STAGES, which needs
// VK_KHR_shader_clock's subgroup clock). Each stage adds the clock ticks between its start and stop to a
// per-invocation counter; the host sums the counters over all pixels.
//
// On a SIMD driver every lane of a group runs through every stage together (branches are predicated,
// and Mesa 22.3's lavapipe runs a branch even where no lane takes it), so a stage costs its group the
// same time however few of its lanes have work there. Each stage's ticks are therefore counted once per
// group execution, by one elected lane: the sum over pixels is the stage's time summed over groups,
// and the remainder of PROFILE_TOTAL is the loop's own control (and the timers' cost).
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
// More stages, timed like the first five.
#define PROFILE_SAMPLES 10  // starting a sample (its random-number key, camera ray) and accumulating it
#define PROFILE_RNG 11      // the segment's random numbers drawn ahead (RNG_DRAW_AHEAD)
#define PROFILE_EMISSION 12 // emission reached by the segment (with its MIS weight) and the first hit
#define PROFILE_TRACE_CAMERA 13 // the part of PROFILE_TRACE where the elected lane traces a camera ray
#define PROFILE_SECTIONS 14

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
#define PROFILE_STOP(v, section) PROFILE_STOP_IF(true, v, section)
// The same where the elected lane meets cond (a part of a stage, told apart by the elected lane).
#define PROFILE_STOP_IF(cond, v, section)                     \
    if (subgroupElect() && (cond)) {                          \
        profile_ticks[section] += clock2x32ARB().x - v.x;     \
    }
#else
#define PROFILE_COUNT(section)
#define PROFILE_COUNT_IF(cond, section)
#define PROFILE_COUNT_GROUP(section)
#define PROFILE_START(v)
#define PROFILE_STOP(v, section)
#define PROFILE_STOP_IF(cond, v, section)
#endif

#endif
