// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: density grids of heterogeneous media (FEATURE_MEDIA_GRID): the trilinear density lookup and the
// majorant DDA (pbrt-v4's DDAMajorantIterator) over the coarse majorant grid.
//
// Host side: src/scene/density_grid.rs (layout), src/integrator.rs (upload). Per grid g, GRID_HEADER_TEXELS
// texels of the header buffer from g * GRID_HEADER_TEXELS:
//   +0..+2  rows of the affine map from scene points to array coordinates (float bits)
//   +3      (nx, ny, nz, offset of the dense array in the value buffer)
//   +4      (mx, my, mz, offset of the majorant grid in the value buffer)
//   +5      (voxels per majorant cell, float bits; 0, 0, 0)
// The value buffer is R32F: the dense arrays (x fastest) and majorant grids of every grid. Array element
// g holds the density at array coordinates g (the active voxels plus a zero border); between elements
// it is trilinear, outside [0, n - 1] it is 0. Majorant cell c bounds the density over array coordinates
// [c C, (c + 1) C] (C voxels per cell).
#ifndef MEDIA_GRID_GLSL
#define MEDIA_GRID_GLSL
#include "common/types.glsl"
#include "common/texels.glsl"

#define GRID_HEADER_TEXELS 6u
#define GRID_MAX_DDA_CELLS 128u  // majorant cells a segment may cross (3 x 32 at most on a cubic grid + slack)

TEXELS_RGBA32UI(BINDING_GRID_HEADERS) grid_header_texels;
TEXELS_R32F(BINDING_GRID_VALUES) grid_value_texels;

struct GridInfo {
    vec4 r0, r1, r2;
    uvec3 dims;
    uint data;
    uvec3 mdims;
    uint maj;
    float cell;
};

GridInfo grid_load(uint g) {
    int b = int(g * GRID_HEADER_TEXELS);
    GridInfo r;
    r.r0 = uintBitsToFloat(texel_load(grid_header_texels, b));
    r.r1 = uintBitsToFloat(texel_load(grid_header_texels, b + 1));
    r.r2 = uintBitsToFloat(texel_load(grid_header_texels, b + 2));
    uvec4 d = texel_load(grid_header_texels, b + 3);
    uvec4 m = texel_load(grid_header_texels, b + 4);
    r.dims = d.xyz;
    r.data = d.w;
    r.mdims = m.xyz;
    r.maj = m.w;
    r.cell = uintBitsToFloat(texel_load(grid_header_texels, b + 5).x);
    return r;
}

vec3 grid_point(GridInfo g, vec3 p) {
    vec4 h = vec4(p, 1.0);
    return vec3(dot(g.r0, h), dot(g.r1, h), dot(g.r2, h));
}
vec3 grid_dir(GridInfo g, vec3 d) {
    vec4 h = vec4(d, 0.0);
    return vec3(dot(g.r0, h), dot(g.r1, h), dot(g.r2, h));
}

float grid_voxel(GridInfo g, uvec3 i) {
    return texel_load(grid_value_texels, g.data + (i.z * g.dims.y + i.y) * g.dims.x + i.x).r;
}

// The density at array coordinates q (trilinear; 0 outside the padded box).
float grid_density(GridInfo g, vec3 q) {
    vec3 n = vec3(g.dims) - 1.0;
    if (any(lessThan(q, vec3(0.0))) || any(greaterThan(q, n)) || any(isnan(q))) {
        return 0.0;
    }
    vec3 i = clamp(floor(q), vec3(0.0), n - 1.0);  // n >= 2: the border makes every axis >= 3 elements
    vec3 f = q - i;
    uvec3 b = uvec3(i);
    float c00 = mix(grid_voxel(g, b), grid_voxel(g, b + uvec3(1, 0, 0)), f.x);
    float c10 = mix(grid_voxel(g, b + uvec3(0, 1, 0)), grid_voxel(g, b + uvec3(1, 1, 0)), f.x);
    float c01 = mix(grid_voxel(g, b + uvec3(0, 0, 1)), grid_voxel(g, b + uvec3(1, 0, 1)), f.x);
    float c11 = mix(grid_voxel(g, b + uvec3(0, 1, 1)), grid_voxel(g, b + uvec3(1, 1, 1)), f.x);
    return mix(mix(c00, c10, f.y), mix(c01, c11, f.y), f.z);
}

// ---- The majorant DDA: the segments of a ray within one majorant cell each, in order ----
struct Dda {
    float t_min, t_max;  // the part of the ray still to visit
    ivec3 cell;
    vec3 next_t;   // ray parameter of the next cell boundary per axis
    vec3 delta_t;  // ray parameter per cell per axis
    ivec3 step;
    ivec3 limit;   // the cell index that ends the walk per axis
};

// The ray o + t d, t in [0, t_max], clipped to the grid's box; false if it misses it.
bool dda_init(GridInfo g, vec3 o, vec3 d, float t_max, out Dda it) {
    vec3 qo = grid_point(g, o);
    vec3 qd = grid_dir(g, d);
    vec3 n = vec3(g.dims) - 1.0;
    float t0 = 0.0, t1 = t_max;
    for (int a = 0; a < 3; ++a) {
        if (qd[a] == 0.0) {
            if (qo[a] < 0.0 || qo[a] > n[a]) {
                t1 = -1.0;
            }
        } else {
            float ta = (0.0 - qo[a]) / qd[a], tb = (n[a] - qo[a]) / qd[a];
            t0 = max(t0, min(ta, tb));
            t1 = min(t1, max(ta, tb));
        }
    }
    it.t_min = t0;
    it.t_max = t1;
    if (!(t0 < t1)) {
        return false;
    }
    vec3 oc = qo / g.cell, dc = qd / g.cell;
    vec3 p = oc + dc * t0;
    ivec3 m = ivec3(g.mdims);
    it.cell = clamp(ivec3(floor(p)), ivec3(0), m - 1);
    for (int a = 0; a < 3; ++a) {
        if (dc[a] == 0.0) {
            it.next_t[a] = FLOAT_INF;
            it.delta_t[a] = FLOAT_INF;
            it.step[a] = 0;
            it.limit[a] = -2;
        } else if (dc[a] > 0.0) {
            it.next_t[a] = t0 + (float(it.cell[a] + 1) - p[a]) / dc[a];
            it.delta_t[a] = 1.0 / dc[a];
            it.step[a] = 1;
            it.limit[a] = m[a];
        } else {
            it.next_t[a] = t0 + (float(it.cell[a]) - p[a]) / dc[a];
            it.delta_t[a] = -1.0 / dc[a];
            it.step[a] = -1;
            it.limit[a] = -1;
        }
    }
    return true;
}

// The next segment [t0, t1) and its majorant density; false when the walk is done.
bool dda_next(GridInfo g, inout Dda it, out float t0, out float t1, out float maj) {
    if (!(it.t_min < it.t_max)) {
        return false;
    }
    int axis = it.next_t.x < it.next_t.y ? (it.next_t.x < it.next_t.z ? 0 : 2) : (it.next_t.y < it.next_t.z ? 1 : 2);
    t0 = it.t_min;
    t1 = min(it.t_max, it.next_t[axis]);
    ivec3 c = it.cell;
    maj = texel_load(grid_value_texels, g.maj + (uint(c.z) * g.mdims.y + uint(c.y)) * g.mdims.x + uint(c.x)).r;
    it.t_min = t1;
    it.cell[axis] += it.step[axis];
    if (it.cell[axis] == it.limit[axis]) {
        it.t_min = it.t_max;  // left the grid
    }
    it.next_t[axis] += it.delta_t[axis];
    return true;
}

#endif
