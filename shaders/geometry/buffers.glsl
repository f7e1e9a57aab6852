// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the geometry buffers that ray traversal reads (CWBVH nodes and triangle vertices), shared by the
// megakernel and the BVH test entry point.
//
// All read-only scene data are uniform texel buffers of 32-bit unsigned texels, read with texelFetch
// (float data through uintBitsToFloat, so every bit pattern arrives exactly): CPU drivers vectorise a
// texel fetch at per-lane indices into a gather, while a storage-buffer load at a per-lane offset is a
// loop over the lanes (Mesa's gallivm); and one texel buffer addresses up to maxTexelBufferElements
// texels (2^27 on lavapipe: 2 GiB of RGBA32), past the 128 MiB of a storage binding.
#ifndef GEOMETRY_BUFFERS_GLSL
#define GEOMETRY_BUFFERS_GLSL
#include "common/types.glsl"

// obvhs CwBvhNode, 80 bytes = 5 RGBA32UI texels, uploaded byte for byte.
layout(set = 0, binding = BINDING_BVH_NODES) uniform utextureBuffer bvh_nodes;
// Triangle i (BVH order): texel 3i+k, xyz = vertex k (float bits); texel 3i, w = the material index.
layout(set = 0, binding = BINDING_TRI_VERTS) uniform utextureBuffer tri_verts;

uvec4 bvh_node_texel(uint i) { return texelFetch(bvh_nodes, int(i)); }
uvec4 tri_vert_texel(uint i) { return texelFetch(tri_verts, int(i)); }

#endif
