// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: scene traversal by the driver (VK_KHR_ray_query) over the acceleration structure the host
// builds from the same triangles in the same (BVH) order (src/vk/accel.rs): the committed primitive
// index is the triangle index every other buffer uses, and its barycentrics are the weights of
// vertices 1 and 2, as the CWBVH traversal returns them.
//
// All geometry is opaque, so a query commits its candidates itself and rayQueryProceedEXT returns
// false after one call; the loop is bounded all the same (lavapipe has no watchdog).
#ifndef BVH_RAY_QUERY_GLSL
#define BVH_RAY_QUERY_GLSL
#extension GL_EXT_ray_query : require
#include "geometry/triangle.glsl"

layout(set = 0, binding = BINDING_TLAS) uniform accelerationStructureEXT scene_tlas;

#define RAY_QUERY_MAX_PROCEEDS 4u

// `skip` is not used: the driver tests every candidate (bvh/trace.glsl).
bool bvh_trace(Ray r, bool any_hit, uvec2 skip, out Hit hit, out bool capped) {
    hit.t = r.tmax;
    hit.tri = INVALID_INDEX;
    hit.bary = vec2(0.0);
    capped = false;
    rayQueryEXT q;
    uint flags = gl_RayFlagsOpaqueEXT | (any_hit ? gl_RayFlagsTerminateOnFirstHitEXT : 0u);
    rayQueryInitializeEXT(q, scene_tlas, flags, 0xffu, r.o, r.tmin, r.d, r.tmax);
    uint proceeds = 0u;
    while (rayQueryProceedEXT(q)) {
        if (++proceeds == RAY_QUERY_MAX_PROCEEDS) {
            capped = true;  // a candidate to confirm: none should exist with opaque geometry
            rayQueryTerminateEXT(q);
            break;
        }
    }
    if (rayQueryGetIntersectionTypeEXT(q, true) != gl_RayQueryCommittedIntersectionTriangleEXT) {
        return false;
    }
    hit.t = rayQueryGetIntersectionTEXT(q, true);
    hit.tri = uint(rayQueryGetIntersectionPrimitiveIndexEXT(q, true));
    hit.bary = rayQueryGetIntersectionBarycentricsEXT(q, true);
    return true;
}

#endif
