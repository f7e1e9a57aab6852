// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: microbenchmark of the ways a kernel can read memory (`ashlight profile`): each invocation runs
// a chain of `iterations` dependent loads (the next index depends on the loaded value, as in BVH
// traversal) from a 1024-entry table of uvec4 (16 KiB, within every device's shared-memory limit), through
//   LOAD_KIND 0  no load (the index arithmetic alone: the baseline subtracted from the others)
//             1  storage buffer          2  uniform buffer          3  uniform texel buffer
//             4  shared memory           5  local array (dynamically indexed: scratch on CPU drivers)
//             6  none, but 8 texel loads inside a branch no lane takes (does the driver skip it?)
//             7  storage texel buffer (readonly, imageLoad)
// at uniform indices (INDEX_DIVERGENT 0: the index depends only on the workgroup, so the compiler
// knows every lane reads the same entry) or divergent ones (INDEX_DIVERGENT 1: each lane its own).
#version 460
#extension GL_GOOGLE_include_directive : require
layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

#ifndef LOAD_KIND
#define LOAD_KIND 0
#endif
#ifndef INDEX_DIVERGENT
#define INDEX_DIVERGENT 1
#endif
#define TABLE 1024u
#define LOCAL_TABLE 64u

layout(std430, set = 0, binding = 0) readonly buffer Ssbo { uvec4 ssbo[]; };
layout(std140, set = 0, binding = 1) uniform Ubo { uvec4 ubo[TABLE]; };
layout(set = 0, binding = 2) uniform utextureBuffer texels;
layout(std430, set = 0, binding = 3) writeonly buffer Out { uint result[]; };
layout(set = 0, binding = 4, rgba32ui) uniform restrict readonly uimageBuffer texels_storage;
layout(push_constant) uniform Push {
    uint iterations;
} push;

#if LOAD_KIND == 4
shared uvec4 table_shared[TABLE];
#endif

void main() {
    uint lane = gl_GlobalInvocationID.x;
#if LOAD_KIND == 4
    for (uint i = gl_LocalInvocationIndex; i < TABLE; i += 64u) {
        table_shared[i] = ssbo[i];
    }
    barrier();
#endif
#if LOAD_KIND == 5
    uvec4 table_local[LOCAL_TABLE];
    for (uint i = 0u; i < LOCAL_TABLE; ++i) {
        table_local[i] = ssbo[i];
    }
#endif
#if INDEX_DIVERGENT
    uint idx = lane * 2654435761u;
#else
    uint idx = gl_WorkGroupID.x * 2654435761u;
#endif
    uvec4 acc = uvec4(0u);
    for (uint i = 0u; i < push.iterations; ++i) {
        uint k = (idx >> 7) & (TABLE - 1u);
#if LOAD_KIND == 1
        uvec4 v = ssbo[k];
#elif LOAD_KIND == 2
        uvec4 v = ubo[k];
#elif LOAD_KIND == 3
        uvec4 v = texelFetch(texels, int(k));
#elif LOAD_KIND == 7
        uvec4 v = imageLoad(texels_storage, int(k));
#elif LOAD_KIND == 4
        uvec4 v = table_shared[k];
#elif LOAD_KIND == 5
        uvec4 v = table_local[k & (LOCAL_TABLE - 1u)];
#elif LOAD_KIND == 6
        // Branch never taken at run time, around work worth 8 texel loads: does the driver skip it?
        uvec4 v = uvec4(k, k + 1u, k + 2u, k + 3u);
        if (v.w == 0xffffffffu) {
            for (uint j = 0u; j < 8u; ++j) {
                v += texelFetch(texels, int((k + j * 17u) & (TABLE - 1u)));
            }
        }
#else
        uvec4 v = uvec4(k, k + 1u, k + 2u, k + 3u);
#endif
        acc += v;
        // The next index depends on the value read, as in pointer chasing.
        idx = idx * 1664525u + 1013904223u + (v.x & 1u);
    }
    result[lane] = acc.x ^ acc.y ^ acc.z ^ acc.w;
}
