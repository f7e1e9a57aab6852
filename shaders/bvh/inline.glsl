// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: traversal without a hierarchy, for scenes of a few dozen triangles: every triangle is tested,
// its data compiled into the kernel as constants.
//
// On a SIMD driver that runs every branch for the whole group (Mesa 22.3's lavapipe), a CWBVH query
// costs its loops' bodies as often as the group's slowest lane needs them, and each triangle test
// reads its three texels at per-lane indices (README "Speed"). Here a query is straight-line code: one
// Möller–Trumbore test per triangle with the triangle's v0 and edges as immediates, no loads, no loop,
// no divergence. Its cost grows with the triangle count, so the host chooses it only up to a bound
// (src/vk/context.rs `Limits::inline_triangles_max`; `--traversal`).
//
// BVH_INLINE_TRIANGLES(T) is an X-macro the host generates (src/inline_scene.rs):
// T(slot, v0, e1, e2) for each scene triangle at the first BVH slot that holds it (spatial splits give
// a triangle several slots, all with the same data), v0 and the edges as exact float bits. The tests
// run in slot order and a hit replaces the best one only when strictly nearer, as in the CWBVH's
// triangle loop, and with intersect_triangle's arithmetic (bvh_inline_test), so hits have the CWBVH's
// t and barycentrics to the bit; only where two triangles are hit at exactly the same t may the reported
// triangle differ (tests/bvh_twin.rs). `skip` is not used: a traversal may test the triangles it names
// (bvh/trace.glsl), and here leaving them out would cost more than testing them.
#ifndef BVH_INLINE_GLSL
#define BVH_INLINE_GLSL
#ifndef BVH_INLINE_TRIANGLES
#error "FEATURE_INLINE_TRIANGLES needs the triangle list BVH_INLINE_TRIANGLES(T) (src/inline_scene.rs)"
#endif
#include "geometry/triangle.glsl"

// intersect_triangle's arithmetic, to the bit, with its tests folded into the one that takes a hit:
// intersect_triangle returns t where tmin <= t <= tmax (and +inf elsewhere), and a hit is taken where
// t < tmax, so here a hit is taken where tmin <= t < tmax. Its `det != 0` is left out: at det = +-0,
// inv_det is +-inf and t is +-inf or NaN, which that range rejects anyway.
// With any_hit (a constant at each call site) the query's tmax stays the ray's: any triangle in range
// is a hit, and the tests no longer wait on each other's results.
void bvh_inline_test(uint slot, vec3 v0, vec3 e1, vec3 e2, bool any_hit, inout Ray rr, inout float t_hit,
                     inout uint tri, inout vec2 bary) {
    vec3 n = cross(e1, e2);
    vec3 c = v0 - rr.o;
    vec3 rc = cross(rr.d, c);
    float inv_det = 1.0 / dot(n, rr.d);
    float u = dot(rc, e2) * inv_det;
    float v = dot(rc, e1) * inv_det;
    float w = 1.0 - u - v;
    float t = dot(n, c) * inv_det;
    bool inside = ((floatBitsToUint(u) | floatBitsToUint(v) | floatBitsToUint(w)) & 0x80000000u) == 0u;
    bool nearer = inside && t >= rr.tmin && t < rr.tmax;
    rr.tmax = nearer && !any_hit ? t : rr.tmax;
    t_hit = nearer ? t : t_hit;
    tri = nearer ? slot : tri;
    bary = nearer ? vec2(u, v) : bary;
}

// With any_hit, the hit returned is the last one in slot order (every triangle is tested anyway; an
// early exit would be a branch, which that driver runs regardless). Nothing caps it: there is no loop.
bool bvh_trace(Ray r, bool any_hit, uvec2 skip, out Hit hit, out bool capped) {
    capped = false;
    Ray rr = r;
    float t_hit = r.tmax;
    uint tri = INVALID_INDEX;
    vec2 bary = vec2(0.0);
#define BVH_INLINE_TEST(slot, v0, e1, e2) bvh_inline_test(slot, v0, e1, e2, any_hit, rr, t_hit, tri, bary);
    BVH_INLINE_TRIANGLES(BVH_INLINE_TEST)
#undef BVH_INLINE_TEST
    hit.t = t_hit;
    hit.tri = tri;
    hit.bary = bary;
    return tri != INVALID_INDEX;
}

#endif
