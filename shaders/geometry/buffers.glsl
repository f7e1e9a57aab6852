// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the geometry buffers that ray traversal reads (CWBVH nodes and triangle vertices), shared by the
// megakernel and the BVH test entry point.
//
// All read-only scene data are texel buffers of 32-bit unsigned texels, read through common/texels.glsl
// (float data through uintBitsToFloat, so every bit pattern arrives exactly): CPU drivers vectorise a
// texel read at per-lane indices into a gather, while a storage-buffer load at a per-lane offset is a
// loop over the lanes (Mesa's gallivm); and one texel buffer addresses up to maxTexelBufferElements
// texels (2^27 on lavapipe: 2 GiB of RGBA32), past the 128 MiB of a storage binding.
#ifndef GEOMETRY_BUFFERS_GLSL
#define GEOMETRY_BUFFERS_GLSL
#include "common/types.glsl"
#include "common/texels.glsl"

// obvhs CwBvhNode, 80 bytes = 5 RGBA32UI texels, uploaded byte for byte.
TEXELS_RGBA32UI(BINDING_BVH_NODES) bvh_nodes;
// Triangle i (BVH order): texels 3i, 3i+1, 3i+2, xyz = v0, e1 = v0 - v1, e2 = v2 - v0 (float bits); texel
// 3i, w = the material index; 3i+1, w = the slots in its plane (geometry/triangle.glsl).
TEXELS_RGBA32UI(BINDING_TRI_VERTS) tri_verts;

uvec4 bvh_node_texel(uint i) { return texel_load(bvh_nodes, i); }
uvec4 tri_vert_texel(uint i) { return texel_load(tri_verts, i); }

#endif
