// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the geometry buffers that ray traversal reads (CWBVH nodes and triangle vertices), shared by the
// megakernel and the BVH test entry point.
#ifndef GEOMETRY_BUFFERS_GLSL
#define GEOMETRY_BUFFERS_GLSL
#include "common/types.glsl"

// obvhs CwBvhNode, 80 bytes = 5 uvec4, uploaded byte for byte.
layout(std430, set = 0, binding = BINDING_BVH_NODES) readonly buffer BvhNodes { uvec4 bvh_nodes[]; };
// Triangle i (BVH order): tri_verts[3i+k].xyz is vertex k; tri_verts[3i].w holds the material index bits.
layout(std430, set = 0, binding = BINDING_TRI_VERTS) readonly buffer TriVerts { vec4 tri_verts[]; };

#endif
