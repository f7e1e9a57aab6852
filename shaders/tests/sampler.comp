// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: test entry point: the megakernel's random numbers (sampling/rng.glsl) as a path draws them,
// so tests can check the sampler itself: uniformity, stratification over a pixel's samples, and
// independence between draws, pixels and seeds.
// Invocation i is sample (i % spp) of pixel (i / spp) + pixel_base, keyed by seed, under the sampler
// chosen by SAMPLER_SOBOL (the host compiles both). It makes the draws
//   d0 = rng_next2, d1 = rng_next, d2 = rng_next2, d3 = rng_next, then draws 4 .. 4 + skip - 1 (1D)
//   and d5 = rng_next2 after them
// and writes (d0.x, d0.y, d1, d2.x) and (d2.y, d3, d5.x, d5.y).
#version 460
#extension GL_GOOGLE_include_directive : require
layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

#include "common/bindings.glsl"
#include "sampling/rng.glsl"

layout(std430, set = 0, binding = BINDING_TEST_OUT) writeonly buffer SamplesOut { vec4 samples[]; };

layout(push_constant) uniform SamplerPush {
    uint count;       // invocations
    uint spp;         // samples per pixel
    uint pixel_base;  // first pixel index
    uint seed;
    uint sample_base; // first sample index
    uint skip;        // 1D draws between d3 and d5
} sp;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= sp.count) {
        return;
    }
    Rng rng = rng_init(sp.pixel_base + i / sp.spp, sp.sample_base + i % sp.spp, sp.seed);
    vec2 d0 = rng_next2(rng);
    float d1 = rng_next(rng);
    vec2 d2 = rng_next2(rng);
    float d3 = rng_next(rng);
    for (uint k = 0u; k < min(sp.skip, 256u); ++k) {
        rng_next(rng);
    }
    vec2 d5 = rng_next2(rng);
    samples[2u * i] = vec4(d0, d1, d2.x);
    samples[2u * i + 1u] = vec4(d2.y, d3, d5);
}
