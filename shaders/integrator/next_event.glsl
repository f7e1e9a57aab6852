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
#include "lights/punctual.glsl"
#include "lights/environment.glsl"
#include "scene/surface.glsl"
#include "integrator/profile.glsl"
#ifdef FEATURE_MEDIA
#include "media/tracking.glsl"
#endif

// Veach's power heuristic (beta = 2) for the strategy with density a against b; 0 where it is not finite.
float power_heuristic(float a, float b) {
    float a2 = a * a;
    float w = a2 / (a2 + b * b);
    return (isnan(w) || isinf(w)) ? 0.0 : w;
}

// The BSDF side of a light sample arriving from unit direction wi: f cos at x, or false when no light
// can arrive from there (light below an opaque surface reaches x only through a rough transmission
// lobe; shading and geometric normals that disagree about the side pass none; f cos zero).
bool light_sample_bsdf(SurfaceInteraction si, Frame frame, Material m, Lobes lobes, vec3 wi, out bool below,
                       out vec3 wo_local, out vec3 wi_local, out vec3 f_cos) {
    below = dot(si.ng, wi) <= 0.0;
    wo_local = vec3(0.0);
    wi_local = vec3(0.0);
    f_cos = vec3(0.0);
    if (below && !lobes_rough_transmission(lobes)) {
        return false;
    }
    wo_local = to_local(frame, si.wo);
    wi_local = to_local(frame, wi);
    if (below != (wi_local.z < 0.0)) {
        return false;
    }
    f_cos = bsdf_eval(m, wo_local, wi_local, si.front);
    return !all(equal(f_cos, vec3(0.0)));
}

// Where a shadow ray towards an infinitely distant light ends in media scenes: beyond any scene, and
// small enough that the segment's squared length stays finite in float (1e30 overflowed there:
// length() of the segment was inf and its direction 0, so directional lights and the environment
// lit no medium vertex).
#define SHADOW_FAR 1e18

// The shadow ray of a light sample at x, from its offset origin o (on the side `below` says) to
// `target` (finite: a point; infinite: a direction, the light at infinity): 1 if nothing blocks it,
// 0 if something does or a loop bound cut it. With media, the transmittance through every medium
// and index-matched boundary on the way (media/tracking.glsl); light from below the surface starts on
// its other side (in the interior it bounds, or outside it).
vec3 shadow_transmittance(SurfaceInteraction si, bool below, vec3 o, vec3 target, bool infinite,
                          inout uint shadow_rays, inout uint capped_rays) {
#ifdef FEATURE_MEDIA
    MediumStack stack = path_media;
    if (below) {
        medium_cross(stack, si.material, si.front);
    }
    return media_transmittance(o, infinite ? o + target * SHADOW_FAR : target, stack, uvec2(si.tri, si.coplanar),
                               shadow_rays, capped_rays);
#else
    Ray shadow;
    if (infinite) {
        shadow = Ray(o, 0.0, target, FLOAT_INF);
    } else {
        vec3 seg = target - o;
        float seg_len = length(seg);
        shadow = Ray(o, 0.0, seg / seg_len, seg_len);
    }
    Hit blocker;
    bool capped;
    shadow_rays += 1u;
    PROFILE_START(t_shadow);
    bool occluded = bvh_trace(shadow, true, uvec2(si.tri, si.coplanar), blocker, capped);
    PROFILE_STOP(t_shadow, PROFILE_SHADOW);
    if (capped) {
        capped_rays += 1u;
    }
    return (occluded || capped) ? vec3(0.0) : vec3(1.0);
#endif
}

#if ENV_LIGHT_SAMPLING || defined(FEATURE_EMISSIVE_TRIANGLES)
// A light sample of solid-angle density pdf > 0 (of the whole light choice) arriving at x from unit
// direction wi with radiance Le: f cos at x, the shadow ray from x's offset origin to `target` (a
// direction when `infinite`), and the power-heuristic weight against BSDF sampling with USE_MIS.
vec3 direct_light_sample(SurfaceInteraction si, Frame frame, Material m, Lobes lobes, vec3 wi, vec3 target,
                         bool infinite, vec3 Le, float pdf, inout uint shadow_rays, inout uint capped_rays) {
    bool below;
    vec3 wo_local, wi_local, f_cos;
    if (!light_sample_bsdf(si, frame, m, lobes, wi, below, wo_local, wi_local, f_cos)) {
        return vec3(0.0);
    }
    vec3 o = spawn_origin(si.p, below ? -si.ng : si.ng);
    vec3 tr = shadow_transmittance(si, below, o, target, infinite, shadow_rays, capped_rays);
    if (all(equal(tr, vec3(0.0)))) {
        return vec3(0.0);
    }
#ifdef USE_MIS
    float w = power_heuristic(pdf, bsdf_pdf_lobes(m, lobes, wo_local, wi_local, si.front));
#else
    float w = 1.0;
#endif
    return tr * f_cos * Le * (w / pdf);
}
#endif

#if ENV_LIGHT_SAMPLING
// Direct light from one environment direction (chosen with probability p_env among the lights), with a
// shadow ray to infinity.
vec3 estimate_direct_env(SurfaceInteraction si, Frame frame, Material m, Lobes lobes, vec2 u_point, float p_env,
                         inout Rng rng, inout uint shadow_rays, inout uint capped_rays) {
    EnvSample es = env_sample(rng, u_point);
    if (!env_sample_carries_light(es)) {
        return vec3(0.0);
    }
    return direct_light_sample(si, frame, m, lobes, es.wi, es.wi, true, es.Le, es.pdf * p_env, shadow_rays,
                               capped_rays);
}
#endif

#ifdef FEATURE_EMISSIVE_TRIANGLES
// The unit direction wi from x to the point `ls` on an emissive triangle, and the sample's solid-angle
// density (the area density converted, times p_choice, the probability of having chosen the emitter
// table among the lights): false where no light arrives (x on the light, a zero density, the back of
// the one-sided emitter).
bool triangle_light_direction(EmitterSample ls, vec3 x, float p_choice, out vec3 wi, out float pdf) {
    vec3 to_light = ls.p - x;
    float dist2 = dot(to_light, to_light);
    wi = vec3(0.0);
    pdf = 0.0;
    if (!(dist2 > 0.0) || !(ls.pdf_area > 0.0)) {
        return false;
    }
    wi = to_light / sqrt(dist2);
    float cos_light = dot(ls.n, -wi);
    if (cos_light <= 0.0) {
        return false;  // back of a one-sided emitter
    }
    pdf = ls.pdf_area * dist2 / cos_light * p_choice;
    return true;
}

// Direct light from the point `ls` on an emissive triangle; the emitter table was chosen with
// probability p_table among the lights (1 without a sampled environment).
vec3 direct_from_triangle(SurfaceInteraction si, Frame frame, Material m, Lobes lobes, EmitterSample ls,
                          float p_table, inout uint shadow_rays, inout uint capped_rays) {
    vec3 wi;
    float pdf;
    if (!triangle_light_direction(ls, si.p, p_table, wi, pdf)) {
        return vec3(0.0);
    }
    // The shadow ray ends at the light's offset point, so neither surface occludes itself.
    return direct_light_sample(si, frame, m, lobes, wi, spawn_origin(ls.p, ls.n), false, ls.Le, pdf, shadow_rays,
                               capped_rays);
}
#endif

#ifdef FEATURE_PUNCTUAL_LIGHTS
// Direct light from the punctual light of record `e` (chosen with probability e.pmf): one shadow ray,
// to the light's position (point, spot) or to infinity (directional). A delta light: no MIS weight.
vec3 direct_from_punctual(SurfaceInteraction si, Frame frame, Material m, Lobes lobes, Emitter e,
                          float p_table, inout uint shadow_rays, inout uint capped_rays) {
    PunctualSample ls = punctual_sample(e, si.p);
    if (!(max(ls.Li.r, max(ls.Li.g, ls.Li.b)) > 0.0) || !(e.pmf > 0.0)) {
        return vec3(0.0);  // outside the cone or the range, or at the light itself
    }
    bool below;
    vec3 wo_local, wi_local, f_cos;
    if (!light_sample_bsdf(si, frame, m, lobes, ls.wi, below, wo_local, wi_local, f_cos)) {
        return vec3(0.0);
    }
    vec3 o = spawn_origin(si.p, below ? -si.ng : si.ng);
    bool infinite = isinf(ls.dist);
    vec3 target = infinite ? ls.wi : si.p + ls.wi * ls.dist;
    vec3 tr = shadow_transmittance(si, below, o, target, infinite, shadow_rays, capped_rays);
    if (all(equal(tr, vec3(0.0)))) {
        return vec3(0.0);
    }
    return tr * f_cos * ls.Li / (e.pmf * p_table);
}
#endif

#if defined(FEATURE_EMISSIVE_TRIANGLES) || defined(FEATURE_PUNCTUAL_LIGHTS) || ENV_LIGHT_SAMPLING
// Which light one light sample comes from, chosen with the first dimension of its 2D number u: the
// environment with probability p_env (where it is light-sampled), else a record of the emitter table
// (for the shading point ref_p with normal ref_n; a zero normal at a medium vertex). u.x is rescaled
// after each choice (reuse_choice) to place the point on the chosen light with u.y, so the choice and
// the point are stratified together: over the two triangles of a quad light, the Sobol' points stay
// one net instead of two random halves of it (default scene: relMSE 0.00223 -> 0.00217 at 64 spp).
// Shared by next-event estimation at surfaces (estimate_direct) and in media (medium_direct).
struct LightChoice {
    bool env;  // the environment (only where ENV_LIGHT_SAMPLING)
    float p;   // the probability of that choice: p_env, or 1 - p_env for the table (its record's pmf apart)
#if defined(FEATURE_EMISSIVE_TRIANGLES) || defined(FEATURE_PUNCTUAL_LIGHTS)
    Emitter e;  // the table's record, where not env
#endif
};

LightChoice choose_light(inout vec2 u, vec3 ref_p, vec3 ref_n) {
    LightChoice c;
    c.env = false;
    c.p = 1.0;
#if ENV_LIGHT_SAMPLING
    float p_env = light_select_env_probability();
    if (u.x < p_env) {
        u.x = reuse_choice(u.x, 0.0, p_env);
        c.env = true;
        c.p = p_env;
        return c;
    }
    c.p = 1.0 - p_env;
    u.x = reuse_choice(u.x, p_env, c.p);
#endif
#if defined(FEATURE_EMISSIVE_TRIANGLES) || defined(FEATURE_PUNCTUAL_LIGHTS)
    c.e = select_emitter(u.x, ref_p, ref_n);
#endif
    return c;
}

// Direct light at a surface point from one light sample (one 2D number: choose_light).
vec3 estimate_direct(SurfaceInteraction si, Frame frame, Material m, Lobes lobes, inout Rng rng,
                     inout uint shadow_rays, inout uint capped_rays) {
    vec2 u = rng_next2(rng);
    LightChoice c = choose_light(u, si.p, si.ns);
#if ENV_LIGHT_SAMPLING
    if (c.env) {
        return estimate_direct_env(si, frame, m, lobes, u, c.p, rng, shadow_rays, capped_rays);
    }
#endif
#ifdef FEATURE_PUNCTUAL_LIGHTS
    if (emitter_kind(c.e) != EMITTER_KIND_TRIANGLE) {
        return direct_from_punctual(si, frame, m, lobes, c.e, c.p, shadow_rays, capped_rays);
    }
#endif
#ifdef FEATURE_EMISSIVE_TRIANGLES
    return direct_from_triangle(si, frame, m, lobes, sample_triangle_emitter(c.e, u), c.p, shadow_rays,
                                capped_rays);
#else
    return vec3(0.0);
#endif
}
#endif

#endif
