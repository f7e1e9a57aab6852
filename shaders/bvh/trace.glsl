// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the scene traversal the device is specialised with, behind one function:
//   bool bvh_trace(Ray r, bool any_hit, uint skip_tri, out Hit hit, out bool capped)
// closest hit along r within [r.tmin, r.tmax] (with any_hit: the first hit found); `capped` when a
// loop bound cut the query short. `skip_tri` is the triangle the ray leaves from (INVALID_INDEX:
// none), which it cannot hit: a traversal may leave it untested (the CWBVH does; a ray query tests
// it, and the offset origin keeps the ray off it as everywhere else).
//   default              software traversal of obvhs's CWBVH (bvh/cwbvh.glsl)
//   FEATURE_RAY_QUERY    the driver's traversal through VK_KHR_ray_query (bvh/ray_query.glsl), on
//                        devices that have it and where it is chosen (src/integrator.rs, --traversal)
#ifndef BVH_TRACE_GLSL
#define BVH_TRACE_GLSL
#ifdef FEATURE_RAY_QUERY
#include "bvh/ray_query.glsl"
#else
#include "bvh/cwbvh.glsl"
#endif
#endif
