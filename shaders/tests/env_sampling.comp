// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: test entry point for the environment light (lights/environment.glsl, the megakernel's file):
//   mode 0: env_sample, one per invocation: out[2i] = (wi.xyz, pdf), out[2i + 1] = (env_pdf(wi), Le.rgb)
//   mode 1: at the directions in[i].xyz: out[2i] = (env_radiance(d).rgb, env_pdf(d)),
//           out[2i + 1] = (u, v of the map frame, 0, 0)
#version 460
#extension GL_GOOGLE_include_directive : require
layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

#define FEATURE_ENV_MAP 1
#include "common/bindings.glsl"
#include "sampling/rng.glsl"
#include "lights/environment.glsl"

layout(std430, set = 0, binding = BINDING_TEST_IN) readonly buffer DirsIn { vec4 dirs[]; };
layout(std430, set = 0, binding = BINDING_TEST_OUT) writeonly buffer SamplesOut { vec4 samples[]; };

layout(push_constant) uniform TestPush {
    uint count;
    uint mode;
    uint seed;
} test_push;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= test_push.count) {
        return;
    }
    if (test_push.mode == 0u) {
        Rng rng = rng_init(i, 0u, test_push.seed);
        vec2 u = rng_next2(rng);
        EnvSample s = env_sample(rng, u);
        samples[2u * i] = vec4(s.wi, s.pdf);
        samples[2u * i + 1u] = vec4(env_pdf(s.wi), s.Le);
    } else {
        vec3 d = dirs[i].xyz;
        samples[2u * i] = vec4(env_radiance(d), env_pdf(d));
        samples[2u * i + 1u] = vec4(env_map_uv(env_to_map(d)), 0.0, 0.0);
    }
}
