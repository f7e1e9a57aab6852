// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: test entry point: traces a buffer of rays through the CWBVH (closest hit or any hit) and writes
// (t, triangle, capped) per ray, so tests can compare the GLSL traversal with obvhs's CPU traversal.
#version 460
#extension GL_GOOGLE_include_directive : require
layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

// The same root copy in the globals as the megakernel reads (bvh/cwbvh.glsl, bvh_root_texel).
#include "common/types.glsl"
layout(std140, set = 0, binding = BINDING_GLOBALS) uniform GlobalsBuf { Globals globals; };
#define BVH_ROOT_IN_GLOBALS 1
#include "bvh/trace.glsl"

struct TestRay {
    vec4 o;  // xyz origin, w tmin
    vec4 d;  // xyz direction, w tmax
    uvec4 skip;  // xy: bvh_trace's skip (the triangle the ray leaves from, the slots in its plane)
};
layout(std430, set = 0, binding = BINDING_TEST_IN) readonly buffer RaysIn { TestRay rays[]; };
layout(std430, set = 0, binding = BINDING_TEST_OUT) writeonly buffer HitsOut { uvec4 hits[]; };

layout(push_constant) uniform Push {
    uint ray_count;
    uint any_hit;
} push;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= push.ray_count) {
        return;
    }
    TestRay tr = rays[i];
    Ray r = Ray(tr.o.xyz, tr.o.w, tr.d.xyz, tr.d.w);
    Hit hit;
    bool capped;
    bool found = bvh_trace(r, push.any_hit != 0u, tr.skip.xy, hit, capped);
    hits[i] = uvec4(floatBitsToUint(found ? hit.t : FLOAT_INF), found ? hit.tri : INVALID_INDEX,
                    capped ? 1u : 0u, 0u);
}
