// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: next-event estimation: direct light from one emitter sample, with a shadow ray.
//
//   L_direct(x, wo) ≈ f(wo, wi) cos(theta_x) Le(y -> x) V(x, y) cos(theta_y) / (|x - y|^2 p_A(y))
//
// Emission reached by BSDF-sampled rays is NOT added by the caller (every bounce's emitter hit is
// already accounted for here), so light is never counted twice.
#ifndef INTEGRATOR_NEXT_EVENT_GLSL
#define INTEGRATOR_NEXT_EVENT_GLSL
#include "bsdf/common.glsl"
#include "lights/emitters.glsl"
#include "scene/surface.glsl"
#include "integrator/profile.glsl"

// Veach's power heuristic (beta = 2) for the strategy with density a against b; 0 where it is not finite.
float power_heuristic(float a, float b) {
    float a2 = a * a;
    float w = a2 / (a2 + b * b);
    return (isnan(w) || isinf(w)) ? 0.0 : w;
}

#ifdef FEATURE_EMISSIVE_TRIANGLES
vec3 estimate_direct(SurfaceInteraction si, Frame frame, Material m, Lobes lobes, inout Rng rng,
                     inout uint shadow_rays, inout uint capped_rays) {
    float u_select = rng_next(rng);
    vec2 u_point = rng_next2(rng);
    EmitterSample ls = sample_emitter(u_select, u_point, si.p, si.ns);

    vec3 to_light = ls.p - si.p;
    float dist2 = dot(to_light, to_light);
    if (!(dist2 > 0.0) || !(ls.pdf_area > 0.0)) {
        return vec3(0.0);
    }
    float dist = sqrt(dist2);
    vec3 wi = to_light / dist;
    float cos_light = dot(ls.n, -wi);
    // Light below the surface reaches x only through a rough transmission lobe.
    bool below = dot(si.ng, wi) <= 0.0;
    if (cos_light <= 0.0 || (below && !lobes_rough_transmission(lobes))) {
        return vec3(0.0);  // back of a one-sided emitter, or light below an opaque surface
    }
    vec3 wo_local = to_local(frame, si.wo);
    vec3 wi_local = to_local(frame, wi);
    if (below != (wi_local.z < 0.0)) {
        return vec3(0.0);  // the shading and geometric normals disagree about the side: no light
    }
    vec3 f_cos = bsdf_eval(m, wo_local, wi_local, si.front);
    if (all(equal(f_cos, vec3(0.0)))) {
        return vec3(0.0);
    }

    // Shadow ray between the two offset end points, so neither surface occludes itself.
    vec3 o = spawn_origin(si.p, below ? -si.ng : si.ng);
    vec3 target = spawn_origin(ls.p, ls.n);
    vec3 seg = target - o;
    float seg_len = length(seg);
    Ray shadow = Ray(o, 0.0, seg / seg_len, seg_len);
    Hit blocker;
    bool capped;
    shadow_rays += 1u;
    PROFILE_START(t_shadow);
    bool occluded = bvh_trace(shadow, true, blocker, capped);
    PROFILE_STOP(t_shadow, PROFILE_SHADOW);
    if (capped) {
        capped_rays += 1u;
    }
    if (occluded || capped) {
        return vec3(0.0);
    }
    float pdf_solid_angle = ls.pdf_area * dist2 / cos_light;
#ifdef USE_MIS
    // Multiple importance sampling: weigh by the power heuristic against the chance that BSDF
    // sampling would have found this direction.
    float w = power_heuristic(pdf_solid_angle, bsdf_pdf_lobes(m, lobes, wo_local, wi_local, si.front));
#else
    float w = 1.0;
#endif
    return f_cos * ls.Le * (w / pdf_solid_angle);
}
#endif

#endif
