// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the ray type and scale-robust ray origin offsetting.
#ifndef GEOMETRY_RAY_GLSL
#define GEOMETRY_RAY_GLSL

struct Ray {
    vec3 o;
    float tmin;
    vec3 d;  // unit length for camera, extension and shadow rays
    float tmax;
};

// What a traversal (bvh/trace.glsl) returns for a ray.
struct Hit {
    float t;
    uint tri;    // triangle index (BVH order), INVALID_INDEX on a miss
    vec2 bary;   // weights of vertices 1 and 2
};

// Where a ray that hit an index-matched boundary at t goes on: just past t, by 2^-20 of the
// magnitudes that set t's rounding error (the origin's coordinates and t), so neither the same
// triangle (the same t, bit for bit) nor a neighbour sharing the hit edge is found again. The medium
// this skips is ~1e-6 of the distance, where a new, offset origin (offset_ray_origin, whose step near
// the origin scales with the scene) skipped up to scene size / 65536 of the medium on entering it:
// measured, -0.11% on a slab of optical depth 0.3 in a scene 100 wide.
float crossing_tmin(Ray r, float t) {
    vec3 a = abs(r.o);
    return t + max(t, max(a.x, max(a.y, a.z))) * (1.0 / 1048576.0);
}

// Move a surface point off the surface along the normal n (pointing to the side the new ray leaves
// towards), so the new ray does not re-hit the surface it starts on. Wächter & Binder, "A Fast and
// Robust Method for Avoiding Self-Intersection", Ray Tracing Gems (2019), ch. 6: away from the origin
// the point moves by 256 ULPs of each coordinate (relative to its magnitude); near the origin, where
// ULPs vanish, by a fixed 1/65536 along n. That fixed step and the 1/32 threshold assume a scene of
// size ~1, so both are scaled by `scene_scale` (the largest extent of the scene's bounds): a box of
// size 1e-3 would otherwise be offset by 1.5% of its size and leak light at its corners (measured:
// +0.3% image-mean bias on the stability suite's 1e-3 Cornell box; Mitsuba 3 shows the same effect).
// (The naive version, p + 1e-4 * n, fails both for scenes at 1e-3 scale and far from the origin.)
vec3 offset_ray_origin(vec3 p, vec3 n, float scene_scale) {
    float origin = scene_scale / 32.0;
    float float_scale = scene_scale / 65536.0;
    const float int_scale = 256.0;
    ivec3 of_i = ivec3(int_scale * n);
    vec3 p_i = vec3(intBitsToFloat(floatBitsToInt(p.x) + ((p.x < 0.0) ? -of_i.x : of_i.x)),
                    intBitsToFloat(floatBitsToInt(p.y) + ((p.y < 0.0) ? -of_i.y : of_i.y)),
                    intBitsToFloat(floatBitsToInt(p.z) + ((p.z < 0.0) ? -of_i.z : of_i.z)));
    return vec3(abs(p.x) < origin ? p.x + float_scale * n.x : p_i.x,
                abs(p.y) < origin ? p.y + float_scale * n.y : p_i.y,
                abs(p.z) < origin ? p.z + float_scale * n.z : p_i.z);
}

#endif
