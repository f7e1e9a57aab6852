// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: which medium a path is in, and transmittance along shadow rays through media (FEATURE_MEDIA).
//
// Media table (src/scene/medium.rs, src/gpu_scene.rs): texel 0 = (initial stack depth, 0, 0, 0),
// texel 1 = the initial stack (the media the camera is inside, outermost first, found on the host by
// counting boundary crossings), then three texels per material m at 2 + 3m:
//   +0 sigma_a.rgb, w flags (MEDIUM_FLAG_*)   +1 sigma_s.rgb, w phase type   +2 emission.rgb, w g
// Every solid transmissive material has an interior entry (a clear one for plain glass, so that glass
// inside fog is clear inside).
//
// Tracking: a stack of the interiors the path is in, innermost on top. Crossing a boundary of a
// material with an interior pushes it when the ray enters (hits a front face: closed meshes' front
// faces point outwards) and removes its topmost entry when the ray leaves (a back face). The current
// medium is the top: in overlapping media the one entered last wins. Reflections do not change the
// stack. An index-matched boundary (MEDIUM_FLAG_NULL: transmission 1, ior 1, white, no texture) is no
// path vertex at all: paths and shadow rays cross it and only the stack changes. A full stack
// (MEDIUM_STACK_SIZE nested interiors) ignores further entries; it is counted in STAT_MEDIA_CAPPED with
// the loops below that hit their bounds.
#ifndef MEDIA_TRACKING_GLSL
#define MEDIA_TRACKING_GLSL
#include "common/bindings.glsl"
#include "bvh/trace.glsl"
#include "geometry/triangle.glsl"
#include "scene/surface.glsl"
#include "media/homogeneous.glsl"
#include "media/phase.glsl"

#define MEDIUM_FLAG_INTERIOR 1u
#define MEDIUM_FLAG_NULL 2u
#define MEDIUM_STACK_SIZE 4
#define MEDIA_MAX_SHADOW_SEGMENTS 8u  // surfaces a shadow ray may cross (index-matched boundaries)
#define MEDIA_MAX_NULL_CROSSINGS 16u  // index-matched boundaries a path may cross between vertices

TEXELS_RGBA32UI(BINDING_MEDIA) media_texels;
vec4 medium_texel(uint m, uint k) { return uintBitsToFloat(texel_load(media_texels, 2u + 3u * m + k)); }
uint medium_flags(uint m) { return floatBitsToUint(medium_texel(m, 0u).w); }
bool medium_has_interior(uint m) { return (medium_flags(m) & MEDIUM_FLAG_INTERIOR) != 0u; }
bool medium_is_null_boundary(uint m) { return (medium_flags(m) & MEDIUM_FLAG_NULL) != 0u; }

struct Medium {
    vec3 sigma_a;
    vec3 sigma_s;
    vec3 emission;
    uint phase;
    float g;
};
Medium medium_load(uint m) {
    vec4 a = medium_texel(m, 0u), s = medium_texel(m, 1u), e = medium_texel(m, 2u);
    return Medium(a.rgb, s.rgb, e.rgb, floatBitsToUint(s.w), e.w);
}

#ifdef FEATURE_MEDIA_GRID
// The density grid of material m's medium (flags bits 8 and up: grid index + 1), INVALID_INDEX if none.
uint medium_grid(uint m) { return (medium_flags(m) >> 8u) - 1u; }
#endif

struct MediumStack {
    uint m[MEDIUM_STACK_SIZE];
    uint n;
};
// Overflows of the stack and loops that hit their bound, for STAT_MEDIA_CAPPED.
uint media_capped = 0u;
#ifdef FEATURE_MEDIA_GRID
#include "media/heterogeneous.glsl"
#endif
// The interiors the current path is in (pathtrace.comp updates it; next-event estimation reads it).
MediumStack path_media;

MediumStack medium_stack_initial() {
    MediumStack s;
    uvec4 head = texel_load(media_texels, 0);
    uvec4 entries = texel_load(media_texels, 1);
    s.n = min(head.x, uint(MEDIUM_STACK_SIZE));
    for (int k = 0; k < MEDIUM_STACK_SIZE; ++k) {
        s.m[k] = entries[k];
    }
    return s;
}

uint medium_current(MediumStack s) { return s.n == 0u ? INVALID_INDEX : s.m[s.n - 1u]; }

// The ray crosses a boundary of `material`, entering (front face) or leaving.
void medium_cross(inout MediumStack s, uint material, bool entering) {
    if (!medium_has_interior(material)) {
        return;
    }
    if (entering) {
        if (s.n < uint(MEDIUM_STACK_SIZE)) {
            s.m[s.n] = material;
            s.n += 1u;
        } else {
            media_capped += 1u;
        }
        return;
    }
    for (int k = MEDIUM_STACK_SIZE - 1; k >= 0; --k) {
        if (uint(k) < s.n && s.m[k] == material) {
            for (int j = k; j < MEDIUM_STACK_SIZE - 1; ++j) {
                s.m[j] = s.m[j + 1];
            }
            s.n -= 1u;
            return;
        }
    }
    // Leaving an interior the path is not in (an open mesh, or a start point on the boundary): no change.
}

// Transmittance from o to target through every medium and index-matched boundary in between; 0 if any
// other surface blocks the way. A bounded loop of segments, one closest-hit ray each. `skip`: the
// triangles a ray from o cannot hit (bvh_trace's skip: the surface o was offset from and those in its
// plane; none from a medium vertex); each later segment skips the boundary it goes on past, which the
// straight ray has crossed once and cannot meet again.
vec3 media_transmittance(vec3 o, vec3 target, MediumStack stack, uvec2 skip, inout uint shadow_rays,
                         inout uint capped_rays) {
    vec3 tr = vec3(1.0);
    vec3 seg = target - o;
    float len = length(seg);
    if (!(len > 0.0)) {
        return tr;
    }
    // One ray from o to the target, continued past each index-matched boundary (ray.tmin).
    Ray r = Ray(o, 0.0, seg / len, len);
    for (uint k = 0u; k < MEDIA_MAX_SHADOW_SEGMENTS; ++k) {
        if (!(r.tmin < len)) {
            return tr;
        }
        Hit h;
        bool capped;
        shadow_rays += 1u;
        bool hit = bvh_trace(r, false, skip, h, capped);
        if (capped) {
            capped_rays += 1u;
            return vec3(0.0);
        }
        uint med = medium_current(stack);
        if (med != INVALID_INDEX) {
            Medium md = medium_load(med);
            float seg_len = (hit ? h.t : len) - r.tmin;
#ifdef FEATURE_MEDIA_GRID
            uint grid = medium_grid(med);
            if (grid != INVALID_INDEX) {
                tr *= grid_transmittance(md, grid, r.o + r.tmin * r.d, r.d, seg_len);
            } else
#endif
            tr *= medium_transmittance(md.sigma_a + md.sigma_s, seg_len);
        }
        if (!hit) {
            return tr;
        }
        uint mat = tri_material(h.tri);
        if (!medium_is_null_boundary(mat) || all(equal(tr, vec3(0.0)))) {
            return vec3(0.0);
        }
        SurfaceInteraction si = surface_interaction(r, h);
        medium_cross(stack, mat, si.front);
        r.tmin = crossing_tmin(r, h.t);  // on the far side
        skip = uvec2(si.tri, si.coplanar);
    }
    media_capped += 1u;
    return vec3(0.0);
}

#endif
