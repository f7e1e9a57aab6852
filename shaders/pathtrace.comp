// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the path-tracing megakernel: one invocation per pixel, `push.sample_count` samples each,
// accumulated into the pixel's running sums.
//
// Specialised per scene: the host defines FEATURE_* for what the scene uses (see src/shaders.rs).
//   FEATURE_EMISSIVE_TRIANGLES  next-event estimation on emissive triangles
//   FEATURE_BACKGROUND          a constant environment radiance
//   FEATURE_VERTEX_NORMALS      interpolated shading normals
//   FEATURE_AOV                 auxiliary layers (per-bounce radiance, albedo, normal, depth, moments)
// and the estimator variant (src/integrator.rs, IntegratorOptions):
//   INTEGRATOR_STRATEGY         0: BSDF sampling only (emission on every hit); 1: light sampling (NEE,
//                               emitters reached by BSDF-sampled rays not counted); 2: both, combined
//                               by multiple importance sampling (power heuristic)
//   FEATURE_SPECULAR            delta lobes: mirrors, smooth glass, the smooth dielectric coat
//   FEATURE_MICROFACET          GGX reflection: rough metals and the rough dielectric coat
//   FEATURE_ROUGH_GLASS         GGX transmission (rough glass, Walter et al. 2007)
//   FEATURE_COAT                glTF's dielectric specular layer over the diffuse
//   FEATURE_TEXTURES            baseColor textures (texel buffers, TEXCOORD_0)
//   FEATURE_VOLUME              Beer-Lambert absorption inside solid glass
//   FEATURE_NORMAL_MAP          tangent-space normal maps
//   INTEGRATOR_KIND             0: path tracing; 2: Whitted (direct light at diffuse vertices, recursion
//                               through mirrors and glass only, no indirect diffuse)
//   INTEGRATOR_RR_MODE          Russian roulette: 0 off, 1 constant survival INTEGRATOR_RR_Q,
//                               2 survival min(max(beta), 0.95) (throughput-driven)
#version 460
#extension GL_GOOGLE_include_directive : require
#ifdef PROFILE_STAGES
#extension GL_ARB_shader_clock : require
#extension GL_KHR_shader_subgroup_basic : require
#endif

#ifndef WORKGROUP_SIZE_X
#define WORKGROUP_SIZE_X 8
#define WORKGROUP_SIZE_Y 8
#endif
#ifndef INTEGRATOR_STRATEGY
#define INTEGRATOR_STRATEGY 1
#endif
#ifndef INTEGRATOR_KIND
#define INTEGRATOR_KIND 0
#endif
#define KIND_PATH 0
#define KIND_WHITTED 2
#ifndef INTEGRATOR_RR_MODE
#define INTEGRATOR_RR_MODE 2
#endif
#ifndef INTEGRATOR_RR_Q
#define INTEGRATOR_RR_Q 0.5
#endif
#if defined(FEATURE_EMISSIVE_TRIANGLES) && INTEGRATOR_STRATEGY != 0
#define USE_LIGHT_SAMPLING 1
#else
#define USE_LIGHT_SAMPLING 0
#endif
layout(local_size_x = WORKGROUP_SIZE_X, local_size_y = WORKGROUP_SIZE_Y, local_size_z = 1) in;

#include "common/bindings.glsl"
#include "integrator/profile.glsl"
#include "sampling/rng.glsl"
#include "camera/pinhole.glsl"
#include "scene/surface.glsl"
#include "bsdf/common.glsl"
#include "integrator/next_event.glsl"
#include "materials/textures.glsl"
#include "integrator/path_sample.glsl"
#include "integrator/profile.glsl"

// Per dispatch (src/gpu_types.rs PathPush).
layout(push_constant) uniform Push {
    uint sample_base;   // first sample index of this dispatch
    uint sample_count;  // samples per pixel in this dispatch
} push;

struct RayCounts {
    uint extension;
    uint shadow;
    uint capped;
};

// Unidirectional path tracing with next-event estimation (the lecture's iterative form).
// Path length convention (Mitsuba's max_depth): `depth` is the index of the path segment being traced,
// the camera ray being segment 1, so max_depth = 1 shows emitters only and 2 is direct lighting.
// Each contribution is tagged with its number of bounces (scattering vertices between the camera and
// the light) for the per-bounce layers.
void Li(Ray ray, inout Rng rng, inout RayCounts counts, inout PathSample ps) {
    vec3 beta = vec3(1.0);  // path throughput: product of f cos / pdf (and 1/q for roulette)
    float pdf_bsdf_prev = 0.0;  // solid-angle pdf of the BSDF sample that started this segment
#ifdef USE_MIS
    vec3 ref_p_prev = vec3(0.0);  // the vertex that started this segment and its shading normal: the
    vec3 ref_n_prev = vec3(0.0);  // light BVH's selection pmf depends on them
#endif
    bool specular_prev = false; // that sample came from a delta lobe (light sampling cannot find it)
#ifdef FEATURE_VOLUME
    uint medium = INVALID_INDEX;  // the material whose absorbing interior the current segment crosses
#endif
    float eta_scale = 1.0;      // product of eta^2 over refractions: undoes their radiance scaling for
                                // the roulette decision (pbrt's etaScale, Mitsuba's throughput * eta^2)
    uint max_depth = globals.dims.z;
    uint rr_depth = globals.dims.w;

    for (uint depth = 1u; depth <= max_depth; ++depth) {
        Hit hit;
        bool capped;
        PROFILE_START(t_trace);
        bool found = bvh_trace(ray, false, hit, capped);
        PROFILE_STOP(t_trace, PROFILE_TRACE);
        if (capped) {
            counts.capped += 1u;
        }

        // ---- Escaped: environment radiance (no environment sampling yet, so every miss counts) ----
        if (!found) {
#ifdef FEATURE_BACKGROUND
            add_contribution(ps, beta * globals.background.rgb, depth - 1u);
#endif
            break;
        }
#ifdef FEATURE_VOLUME
        // ---- Absorption along the segment inside a medium (Beer-Lambert transmittance) ----
        if (medium != INVALID_INDEX) {
            beta *= exp(-material_absorption(medium) * hit.t);
        }
#endif
        PROFILE_START(t_surface);
        SurfaceInteraction si = surface_interaction(ray, hit);
        PROFILE_STOP(t_surface, PROFILE_SURFACE);
        if (depth == 1u) {
            record_first_hit(ps, si, hit.t);
        }

        // ---- Emission: in full where light sampling could not have found it (the camera ray, or
        //      always when light sampling is off); with MIS, weighted against light sampling ----
        if (depth == 1u || USE_LIGHT_SAMPLING == 0 || specular_prev) {
            add_contribution(ps, beta * surface_emission(si), depth - 1u);
        }
#ifdef USE_MIS
        else if (si.front && dot(material_emission_factor(si.material), vec3(1.0)) > 0.0) {
            float w = power_heuristic(pdf_bsdf_prev, emitter_pdf_solid_angle(si.tri, ray.d, hit.t, ref_p_prev, ref_n_prev));
            add_contribution(ps, beta * surface_emission(si) * w, depth - 1u);
        }
#endif
        if (!si.scatters || depth == max_depth) {
            break;  // back face of a one-sided surface is black; or the path is at its length limit
        }
        PROFILE_START(t_material);
        Material m = resolve_material(si);
        apply_normal_map(si, m);
        Frame frame = frame_from_normal(si.ns);
        vec3 wo_local = to_local(frame, si.wo);
        Lobes lobes = material_lobes(m, wo_local);
        PROFILE_STOP(t_material, PROFILE_SURFACE);

        // ---- Light sampling (next-event estimation) for the non-delta part: adds segment depth + 1 ----
#if USE_LIGHT_SAMPLING
        PROFILE_START(t_nee);
        if (lobes_nondelta(lobes) > 0.0) {
            add_contribution(ps, beta * estimate_direct(si, frame, m, lobes, rng, counts.shadow, counts.capped), depth);
        }
        PROFILE_STOP(t_nee, PROFILE_NEE);
#endif

        // ---- BSDF sampling: the next direction ----
        PROFILE_START(t_bsdf);
#ifdef BSDF_HAS_LOBES
        float u_lobe = rng_next(rng);
#else
        float u_lobe = 0.0;  // one lobe: no number drawn (keeps the random streams of diffuse scenes)
#endif
        vec3 u = vec3(u_lobe, rng_next2(rng));
#if INTEGRATOR_KIND == KIND_WHITTED
        // Whitted: no indirect diffuse. Continue only through a delta lobe, chosen among the delta
        // lobes (the factor p_delta keeps the estimate of their total contribution unbiased).
        float p_delta = lobes_delta(lobes);
        if (p_delta <= 0.0) {
            break;
        }
        u.x *= p_delta;
#endif
        vec3 wi_local;
        float pdf;
        bool delta;
        vec3 weight = bsdf_sample(m, wo_local, u, si.front, wi_local, pdf, delta);
        vec3 wi = to_world(frame, wi_local);
        // Through the surface: a refraction if the sample left the shading hemisphere of a transmissive
        // material; otherwise a shading-normal direction below the geometric surface, which ends the path.
        bool transmitted = dot(wi, si.ng) <= 0.0;
        bool refracted = transmitted && wi_local.z < 0.0 && lobes.glass > 0.0;
        if (all(equal(weight, vec3(0.0))) || (transmitted && !refracted && !delta)) {
            break;  // no valid sample, or a shading-normal direction below the geometric surface
        }
#if INTEGRATOR_KIND == KIND_WHITTED
        weight *= p_delta;
#endif
        beta *= weight;
        pdf_bsdf_prev = pdf;
#ifdef USE_MIS
        ref_p_prev = si.p;
        ref_n_prev = si.ns;
#endif
        specular_prev = delta;
#if defined(FEATURE_SPECULAR) || defined(FEATURE_ROUGH_GLASS)
        if (refracted && !mat_thin(m)) {
            float eta = glass_eta(m, si.front);
            eta_scale *= eta * eta;
#ifdef FEATURE_VOLUME
            medium = si.front ? si.material : INVALID_INDEX;  // entering or leaving the solid
#endif
        }
#endif

        // ---- Russian roulette from vertex rr_depth on: survive with probability q, divide by q ----
#if INTEGRATOR_RR_MODE != 0
        if (depth >= rr_depth) {
#if INTEGRATOR_RR_MODE == 1
            float q = INTEGRATOR_RR_Q;
#else
            vec3 b = beta * eta_scale;
            float q = min(max(b.r, max(b.g, b.b)), 0.95);
#endif
            if (!(rng_next(rng) < q)) {
                break;
            }
            beta /= q;
        }
#endif

        // ---- State update: the extension ray ----
        ray = Ray(spawn_origin(si.p, transmitted ? -si.ng : si.ng), 0.0, wi, FLOAT_INF);
        counts.extension += 1u;
        PROFILE_STOP(t_bsdf, PROFILE_BSDF);
    }
}

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    uint width = globals.dims.x;
    uint height = globals.dims.y;
    if (pixel.x >= width || pixel.y >= height) {
        return;
    }
    uint pixel_index = pixel.y * width + pixel.x;
    uint seed = globals.params.x;

    RayCounts counts = RayCounts(0u, 0u, 0u);
    uint nonfinite = 0u;
    // The running sums continue from the previous dispatches, one sample at a time, so the additions
    // happen in the same order whatever the dispatch chunking: the image is bit-identical for a given
    // seed and sample range. (Adding a per-dispatch partial sum instead would regroup them.)
    vec3 sum = accum[pixel_index].rgb;
    PixelSums sums = load_pixel_sums(pixel_index);
#ifdef PROFILE_STAGES
    profile_init();
#endif
    PROFILE_START(t_total);
    for (uint s = 0u; s < push.sample_count; ++s) {
        Rng rng = rng_init(pixel_index, push.sample_base + s, seed);
        Ray ray = camera_ray(globals, pixel, rng_next2(rng));
        PathSample ps = path_sample_init();
        Li(ray, rng, counts, ps);
        // A NaN or Inf sample is dropped (counted, not written into the image or any layer).
        if (any(isnan(ps.L)) || any(isinf(ps.L))) {
            nonfinite += 1u;
        } else {
            sum += ps.L;
            accumulate_pixel_sums(sums, ps);
        }
    }
    PROFILE_STOP(t_total, PROFILE_TOTAL);
#ifdef PROFILE_STAGES
    profile_store(pixel_index);
#endif
    accum[pixel_index] = vec4(sum, 0.0);
    store_pixel_sums(pixel_index, sums);

#ifdef LOOP_LIMIT_GUARD
    // A loop of two iterations whose bound the compiler cannot see: it runs once only if the driver's
    // loop budget is already spent, i.e. if some loop above was cut short.
    uint sentinel = 0u;
    for (uint i = 0u; i < 2u + (globals.dims.z >> 31); ++i) {
        sentinel += 1u;
    }
    if (sentinel != 2u) {
        atomicAdd(stats[STAT_LOOPS_CUT], 1u);  // per lane: counts the lanes of the cut groups
    }
#endif
    atomicAdd(stats[STAT_CAMERA_RAYS], push.sample_count);
    atomicAdd(stats[STAT_EXTENSION_RAYS], counts.extension);
    atomicAdd(stats[STAT_SHADOW_RAYS], counts.shadow);
    if (counts.capped != 0u) {
        atomicAdd(stats[STAT_TRAVERSAL_CAPPED], counts.capped);
    }
    if (nonfinite != 0u) {
        atomicAdd(stats[STAT_NONFINITE_SAMPLES], nonfinite);
    }
}
