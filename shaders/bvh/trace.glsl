// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the scene traversal the device is specialised with, behind one function:
//   bool bvh_trace(Ray r, bool any_hit, uvec2 skip, out Hit hit, out bool capped)
// closest hit along r within [r.tmin, r.tmax] (with any_hit: a hit found); `capped` when a loop
// bound cut the query short. `skip` names the triangle the ray leaves from and those in its plane
// (bvh/cwbvh.glsl; (INVALID_INDEX, 0): none), which the ray cannot hit: a traversal may leave them
// untested (the CWBVH does; a ray query and the inline traversal test them, and the offset origin
// keeps the ray off them as everywhere else).
//   default                   software traversal of obvhs's CWBVH (bvh/cwbvh.glsl)
//   FEATURE_RAY_QUERY         the driver's traversal through VK_KHR_ray_query (bvh/ray_query.glsl), on
//                             devices that have it and where it is chosen (--traversal)
//   FEATURE_INLINE_TRIANGLES  every triangle tested, compiled into the kernel (bvh/inline.glsl): tiny
//                             scenes on CPU devices (src/inline_scene.rs, --traversal)
#ifndef BVH_TRACE_GLSL
#define BVH_TRACE_GLSL
#ifdef FEATURE_RAY_QUERY
#include "bvh/ray_query.glsl"
#elif defined(FEATURE_INLINE_TRIANGLES)
#include "bvh/inline.glsl"
#else
#include "bvh/cwbvh.glsl"
#endif
#endif
