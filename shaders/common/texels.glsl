// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: how kernels declare and read the read-only scene data, 32-bit texels through a buffer view. The
// host binds every such buffer one way for a device (src/vk/context.rs, TexelAccess) and compiles the
// kernels with the matching define; both ways read the same bits.
//   TEXELS_AS_STORAGE_IMAGES  readonly storage texel buffers, read with imageLoad (CPU devices: Mesa's
//                             gallivm emits an image load inline, but a texel fetch from any format
//                             other than RGBA8 as a call to a generated sampling function, around
//                             which the caller's live vector registers are spilled; both load the
//                             texels the same way)
//   (not defined)             uniform texel buffers, read with texelFetch (GPUs)
// Declare with the texel format of the buffer's view: TEXELS_RGBA32UI(binding) name; and read with
// texel_load(name, index), which returns a uvec4 (vec4 for TEXELS_R32F) whose unused channels are
// (0, 0, 1) as for any texel read.
#ifndef COMMON_TEXELS_GLSL
#define COMMON_TEXELS_GLSL

#ifdef TEXELS_AS_STORAGE_IMAGES
#define TEXELS_RGBA32UI(b) layout(set = 0, binding = b, rgba32ui) uniform restrict readonly uimageBuffer
#define TEXELS_RG32UI(b) layout(set = 0, binding = b, rg32ui) uniform restrict readonly uimageBuffer
#define TEXELS_R32UI(b) layout(set = 0, binding = b, r32ui) uniform restrict readonly uimageBuffer
#define TEXELS_R32F(b) layout(set = 0, binding = b, r32f) uniform restrict readonly imageBuffer
#define texel_load(buf, i) imageLoad(buf, int(i))
#else
#define TEXELS_RGBA32UI(b) layout(set = 0, binding = b) uniform utextureBuffer
#define TEXELS_RG32UI(b) layout(set = 0, binding = b) uniform utextureBuffer
#define TEXELS_R32UI(b) layout(set = 0, binding = b) uniform utextureBuffer
#define TEXELS_R32F(b) layout(set = 0, binding = b) uniform textureBuffer
#define texel_load(buf, i) texelFetch(buf, int(i))
#endif

// The first texel of record i of 3 (or 5) texels: 3i (5i) by a shift and an add, through a shift count
// the compiler cannot see (gl_NumWorkGroups.z is 1, so the count is 1 or 2 at run time). A multiply by
// the constant is what LLVM makes of 3u * i, or of (i << 1) + i: vpmulld, whose 10-cycle latency sits
// at the head of every per-lane load chain (the triangle loop's vertex loads, a node visit's).
uint texel_index3(uint i) { return (i << (1u + (gl_NumWorkGroups.z >> 31u))) + i; }
uint texel_index5(uint i) { return (i << (2u + (gl_NumWorkGroups.z >> 31u))) + i; }

#endif
