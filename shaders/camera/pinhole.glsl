// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: pinhole camera rays with a box pixel filter.
//
//        up (cam_up = up * tan(fov_y/2))
//         ^
//         |   film point (u, v) in [0,1]^2, u right, v DOWN (row 0 = top row)
//         +----> right (cam_right = right * tan(fov_x/2))
//        /
//   forward (cam_forward): the view direction (glTF: the camera's local -z)
//
//   d = normalize((2u - 1) * cam_right + (1 - 2v) * cam_up + cam_forward)
// Pixel (i, j) averages u in [i/W, (i+1)/W), v in [j/H, (j+1)/H): a box filter, by uniform jitter.
#ifndef CAMERA_PINHOLE_GLSL
#define CAMERA_PINHOLE_GLSL
#include "geometry/ray.glsl"

Ray camera_ray(Globals g, uvec2 pixel, vec2 jitter) {
    vec2 film = (vec2(pixel) + jitter) / vec2(g.dims.xy);
    vec3 d = (2.0 * film.x - 1.0) * g.cam_right.xyz + (1.0 - 2.0 * film.y) * g.cam_up.xyz + g.cam_forward.xyz;
    return Ray(g.cam_origin.xyz, 0.0, normalize(d), FLOAT_INF);
}

#endif
