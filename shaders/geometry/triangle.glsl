// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: ray/triangle intersection and triangle attribute fetches.
#ifndef GEOMETRY_TRIANGLE_GLSL
#define GEOMETRY_TRIANGLE_GLSL
#include "geometry/buffers.glsl"
#include "geometry/ray.glsl"

// Möller–Trumbore, two-sided, in the exact form of obvhs's Triangle::intersect (its CPU twin), so GPU
// and CPU traversal agree to the bit pattern of the sign tests. Returns t in [r.tmin, r.tmax] or +inf;
// `bary` receives the weights of v1 and v2 (the weight of v0 is 1 - bary.x - bary.y).
float intersect_triangle(vec3 v0, vec3 v1, vec3 v2, Ray r, out vec2 bary) {
    vec3 e1 = v0 - v1;
    vec3 e2 = v2 - v0;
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

vec3 tri_vertex(uint tri, uint k) { return uintBitsToFloat(tri_vert_texel(texel_index3(tri) + k).xyz); }
uint tri_material(uint tri) { return tri_vert_texel(texel_index3(tri)).w; }
// The slots in the triangle's plane (src/bvh.rs coplanar_masks: bit j is slot tri + j - 16).
uint tri_coplanar_mask(uint tri) { return tri_vert_texel(texel_index3(tri) + 1u).w; }

// Unnormalised geometric normal by the glTF winding (counter-clockwise front faces); |n| = 2 * area.
vec3 tri_geometric_normal_scaled(uint tri) {
    vec3 v0 = tri_vertex(tri, 0u);
    return cross(tri_vertex(tri, 1u) - v0, tri_vertex(tri, 2u) - v0);
}

#endif
