// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: test entry point for the light BVH (lights/light_bvh.glsl, the megakernel's own file) at a
// fixed shading point (push constants p, n), so tests can compare it with the host's pmf.
//   mode 0: selection, one per invocation from the invocation's random number:
//           (emitter slot bits or INVALID_INDEX, selection pmf, light_bvh_pmf of that slot's trail,
//           the number rescaled to where it fell in the slot's share: reuse_choice)
//   mode 1: invocation e < count: (light_bvh_pmf of emitter e's trail, 0, 0, 0)
// TEST_IN holds the bit trail of every emitter (the megakernel reads them per triangle instead).
#version 460
#extension GL_GOOGLE_include_directive : require
layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

#define LIGHT_SAMPLER_BVH 1
#include "common/bindings.glsl"
#include "sampling/rng.glsl"
#include "lights/light_bvh.glsl"

layout(std430, set = 0, binding = BINDING_TEST_IN) readonly buffer TrailsIn { uint trails[]; };
layout(std430, set = 0, binding = BINDING_TEST_OUT) writeonly buffer SamplesOut { vec4 samples[]; };

layout(push_constant) uniform TestPush {
    uint count;
    uint mode;
    uint seed;
    uint unused;
    vec4 p;
    vec4 n;
} test_push;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= test_push.count) {
        return;
    }
    vec3 p = test_push.p.xyz;
    vec3 n = test_push.n.xyz;
    if (test_push.mode == 0u) {
        Rng rng = rng_init(i, 0u, test_push.seed);
        uint slot;
        float pmf;
        float u = rng_next(rng);
        bool found = light_bvh_select(p, n, u, slot, pmf);
        float trail_pmf = found ? light_bvh_pmf(p, n, trails[slot]) : 0.0;
        samples[i] = vec4(uintBitsToFloat(found ? slot : INVALID_INDEX), pmf, trail_pmf, u);
    } else {
        samples[i] = vec4(light_bvh_pmf(p, n, trails[i]), 0.0, 0.0, 0.0);
    }
}
