// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: direct light at a scattering vertex in a medium ("requires more than a shadow ray": the shadow
// ray accumulates the transmittance of every medium it crosses, media/tracking.glsl).
//
//   L_direct(x, d) ≈ p(d, wi) Le(y -> x) T(x, y) cos(theta_y) / (|x - y|^2 p_A(y))
#ifndef MEDIA_NEXT_EVENT_GLSL
#define MEDIA_NEXT_EVENT_GLSL
#include "integrator/next_event.glsl"
#include "media/tracking.glsl"

#if defined(FEATURE_EMISSIVE_TRIANGLES) || defined(FEATURE_PUNCTUAL_LIGHTS) || ENV_LIGHT_SAMPLING
// A light sample arriving at the medium vertex p (reached along d) from unit direction wi with radiance
// Le and solid-angle density pdf > 0 (of the whole light choice): its transmittance along the shadow
// ray to `target`, the phase function, and the MIS weight against phase sampling with USE_MIS. (Not
// for delta lights, which phase sampling cannot find.)
vec3 medium_light_sample(vec3 p, vec3 d, Medium md, MediumStack stack, vec3 wi, vec3 target, vec3 Le, float pdf,
                         inout uint shadow_rays, inout uint capped_rays) {
    vec3 tr = media_transmittance(p, target, stack, uvec2(INVALID_INDEX, 0u), shadow_rays, capped_rays);
    if (all(equal(tr, vec3(0.0)))) {
        return vec3(0.0);
    }
    float ph = phase_eval(md.phase, md.g, dot(d, wi));
#ifdef USE_MIS
    float w = power_heuristic(pdf, ph);
#else
    float w = 1.0;
#endif
    return tr * Le * (ph * w / pdf);
}

// Next-event estimation at a scattering vertex p in medium `med`, reached along direction d: one
// light sample (one 2D number, chosen as at surfaces: choose_light, with no normal), its transmittance,
// the phase function; MIS against phase sampling with USE_MIS.
vec3 medium_direct(vec3 p, vec3 d, Medium md, MediumStack stack, inout Rng rng, inout uint shadow_rays,
                   inout uint capped_rays) {
    vec2 u = rng_next2(rng);
    LightChoice c = choose_light(u, p, vec3(0.0));
#if ENV_LIGHT_SAMPLING
    if (c.env) {
        EnvSample es = env_sample(rng, u);
        if (!env_sample_carries_light(es)) {
            return vec3(0.0);
        }
        return medium_light_sample(p, d, md, stack, es.wi, p + es.wi * SHADOW_FAR, es.Le, es.pdf * c.p, shadow_rays,
                                   capped_rays);
    }
#endif
#ifdef FEATURE_PUNCTUAL_LIGHTS
    if (emitter_kind(c.e) != EMITTER_KIND_TRIANGLE) {
        // A delta light: the phase function towards it, its transmittance, no MIS.
        PunctualSample ps = punctual_sample(c.e, p);
        if (!(max3(ps.Li) > 0.0) || !(c.e.pmf > 0.0)) {
            return vec3(0.0);
        }
        vec3 target = isinf(ps.dist) ? p + ps.wi * SHADOW_FAR : p + ps.wi * ps.dist;
        vec3 tr = media_transmittance(p, target, stack, uvec2(INVALID_INDEX, 0u), shadow_rays, capped_rays);
        return tr * ps.Li * (phase_eval(md.phase, md.g, dot(d, ps.wi)) / (c.e.pmf * c.p));
    }
#endif
#ifdef FEATURE_EMISSIVE_TRIANGLES
    EmitterSample ls = sample_triangle_emitter(c.e, u);
    vec3 wi;
    float pdf;
    if (!triangle_light_direction(ls, p, c.p, wi, pdf)) {
        return vec3(0.0);
    }
    return medium_light_sample(p, d, md, stack, wi, spawn_origin(ls.p, ls.n), ls.Le, pdf, shadow_rays, capped_rays);
#else
    return vec3(0.0);
#endif
}
#endif

#endif
