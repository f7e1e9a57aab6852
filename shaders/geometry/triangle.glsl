// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: ray/triangle intersection and triangle attribute fetches.
#ifndef GEOMETRY_TRIANGLE_GLSL
#define GEOMETRY_TRIANGLE_GLSL
#include "geometry/buffers.glsl"
#include "geometry/ray.glsl"

// Möller–Trumbore, two-sided, in the exact form of obvhs's Triangle::intersect (its CPU twin), so GPU
// and CPU traversal agree to the bit pattern of the sign tests. The triangle comes as its first vertex
// and the edges e1 = v0 - v1, e2 = v2 - v0 that the test starts from (stored so, read by tri_v0,
// tri_e1 and tri_e2 below; the host rounds them as the test did). Returns t in [r.tmin, r.tmax] or +inf; `bary` receives the weights of
// v1 and v2 (the weight of v0 is 1 - bary.x - bary.y).
float intersect_triangle(vec3 v0, vec3 e1, vec3 e2, Ray r, out vec2 bary) {
    vec3 n = cross(e1, e2);
    vec3 c = v0 - r.o;
    vec3 rc = cross(r.d, c);
    float det = dot(n, r.d);
    float inv_det = 1.0 / det;
    float u = dot(rc, e2) * inv_det;
    float v = dot(rc, e1) * inv_det;
    float w = 1.0 - u - v;
    bary = vec2(u, v);
    // A negative zero counts as outside, as in obvhs (sign bits or-ed together).
    bool inside = ((floatBitsToUint(u) | floatBitsToUint(v) | floatBitsToUint(w)) & 0x80000000u) == 0u;
    if (det != 0.0 && inside) {
        float t = dot(n, c) * inv_det;
        if (t >= r.tmin && t <= r.tmax) {
            return t;
        }
    }
    return FLOAT_INF;
}

// Triangle `tri` (BVH order) is three texels (src/gpu_scene.rs): xyz = its first vertex v0, the edge
// e1 = v0 - v1 and the edge e2 = v2 - v0 (float bits); w of the first = the material index, of the
// second = the slots in its plane.
vec3 tri_v0(uint tri) { return uintBitsToFloat(tri_vert_texel(texel_index3(tri)).xyz); }
vec3 tri_e1(uint tri) { return uintBitsToFloat(tri_vert_texel(texel_index3(tri) + 1u).xyz); }
vec3 tri_e2(uint tri) { return uintBitsToFloat(tri_vert_texel(texel_index3(tri) + 2u).xyz); }
uint tri_material(uint tri) { return tri_vert_texel(texel_index3(tri)).w; }
// The slots in the triangle's plane (src/bvh.rs coplanar_masks: bit j is slot tri + j - 16).
uint tri_coplanar_mask(uint tri) { return tri_vert_texel(texel_index3(tri) + 1u).w; }

// The point with weights (1 - b.x - b.y, b.x, b.y) of the vertices: v0 + b.x (v1 - v0) + b.y (v2 - v0).
vec3 tri_point(vec3 v0, vec3 e1, vec3 e2, vec2 b) { return v0 - b.x * e1 + b.y * e2; }

// Unnormalised geometric normal by the glTF winding (counter-clockwise front faces); |n| = 2 * area.
// cross(v1 - v0, v2 - v0), bit for bit: v1 - v0 is -e1 exactly (rounding is sign-symmetric).
vec3 tri_normal_scaled(vec3 e1, vec3 e2) { return cross(-e1, e2); }
vec3 tri_geometric_normal_scaled(uint tri) { return tri_normal_scaled(tri_e1(tri), tri_e2(tri)); }

#endif
