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

// Move a surface point off the surface along the normal n (pointing to the side the new ray leaves
// towards), by a few ULPs of the position's magnitude, so the new ray does not re-hit the surface it
// starts on at any scene scale. Wächter & Binder, "A Fast and Robust Method for Avoiding
// Self-Intersection", Ray Tracing Gems (2019), ch. 6.
// (The naive version, p + 1e-4 * n, fails both for scenes at 1e-3 scale and far from the origin.)
vec3 offset_ray_origin(vec3 p, vec3 n) {
    const float origin = 1.0 / 32.0;
    const float float_scale = 1.0 / 65536.0;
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
