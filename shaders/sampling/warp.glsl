// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: warps from the unit square to directions and points, with their densities, and local frames.
#ifndef SAMPLING_WARP_GLSL
#define SAMPLING_WARP_GLSL
#include "common/types.glsl"

// Sample reuse (Mitsuba's DiscreteDistribution::sample_reuse): a uniform u in [0, 1) that chose the
// outcome owning [lo, lo + width) also says where in that interval it fell, which is again uniform in
// [0, 1) and independent of the choice. So one 2D sample both chooses and places, and the two stay
// stratified together. (Each choice spends log2(1 / width) of u's 24 bits.)
float reuse_choice(float u, float lo, float width) {
    float r = (u - lo) / width;
    return r < ONE_MINUS_EPSILON_F ? max(r, 0.0) : ONE_MINUS_EPSILON_F;  // (rounding; NaN at width 0)
}

// Orthonormal basis around unit n (Duff et al., "Building an Orthonormal Basis, Revisited", JCGT 2017).
void onb_from_normal(vec3 n, out vec3 t, out vec3 b) {
    float s = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (s + n.z);
    float c = n.x * n.y * a;
    t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
    b = vec3(c, s + n.y * n.y * a, -n.y);
}

// Concentric map of the square onto the unit disk (Shirley & Chiu 1997), no branches on the seam.
vec2 square_to_uniform_disk_concentric(vec2 u) {
    vec2 o = 2.0 * u - 1.0;
    if (o.x == 0.0 && o.y == 0.0) {
        return vec2(0.0);
    }
    float r, theta;
    if (abs(o.x) > abs(o.y)) {
        r = o.x;
        theta = (PI / 4.0) * (o.y / o.x);
    } else {
        r = o.y;
        theta = (PI / 2.0) - (PI / 4.0) * (o.x / o.y);
    }
    return r * vec2(cos(theta), sin(theta));
}

// Cosine-weighted hemisphere around +z (Malley's method); pdf = cos(theta) / pi.
vec3 square_to_cosine_hemisphere(vec2 u) {
    vec2 d = square_to_uniform_disk_concentric(u);
    float z = sqrt(max(0.0, 1.0 - dot(d, d)));
    return vec3(d, z);
}

float cosine_hemisphere_pdf(float cos_theta) {
    return cos_theta > 0.0 ? cos_theta * INV_PI : 0.0;
}

// Uniform point on a triangle as barycentric weights (b0, b1, b2); pdf = 1 / area.
vec3 square_to_uniform_triangle(vec2 u) {
    float su = sqrt(u.x);
    float b1 = u.y * su;
    float b0 = 1.0 - su;
    return vec3(b0, b1, 1.0 - b0 - b1);
}

#endif
