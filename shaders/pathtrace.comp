// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the path-tracing megakernel: one invocation per pixel, `push.sample_count` samples each,
// accumulated into the pixel's running sums.
//
// Specialised per scene: the host defines FEATURE_* for what the scene uses (see src/shaders.rs).
//   FEATURE_EMISSIVE_TRIANGLES  next-event estimation on emissive triangles
//   FEATURE_PUNCTUAL_LIGHTS     KHR_lights_punctual lights in the emitter table (light sampling only)
//   FEATURE_BACKGROUND          a constant environment radiance (sampled uniformly over the sphere)
//   FEATURE_ENV_MAP             an environment map (importance-sampled; lights/environment.glsl)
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
//   FEATURE_MEDIA               participating media (shaders/media/): free flights, scattering vertices,
//                               index-matched boundaries, transmittance along shadow rays;
//                               MEDIA_MAX_SCATTER bounds the scattering events per path (--max-scatter)
//   INTEGRATOR_KIND             0: path tracing; 2: Whitted (direct light at diffuse vertices, recursion
//                               through mirrors and glass only, no indirect diffuse)
//   INTEGRATOR_RR_MODE          Russian roulette: 0 off, 1 constant survival INTEGRATOR_RR_Q,
//                               2 survival min(max(beta), 0.95) (throughput-driven)
// and the device's choices (the image is the same, bit for bit, either way):
//   BVH_STACK_INT64             traversal stack entries in one 64-bit word (shaderInt64)
//   TEXELS_AS_STORAGE_IMAGES    scene data through storage texel buffers (CPU devices)
//   LOOP_LIMIT_GUARD            detects a loop budget spent (lavapipe; src/integrator.rs)
#version 460
#extension GL_GOOGLE_include_directive : require
#ifndef PATH_REGENERATION
#define PATH_REGENERATION 1
#endif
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
#if (defined(FEATURE_EMISSIVE_TRIANGLES) || defined(FEATURE_PUNCTUAL_LIGHTS) || defined(FEATURE_BACKGROUND) || \
     defined(FEATURE_ENV_MAP)) && \
    INTEGRATOR_STRATEGY != 0
#define USE_LIGHT_SAMPLING 1
#else
#define USE_LIGHT_SAMPLING 0
#endif
layout(local_size_x = WORKGROUP_SIZE_X, local_size_y = WORKGROUP_SIZE_Y, local_size_z = 1) in;

#define GLOBALS_PRIVATE_COPY 1  // main() copies the globals first (common/bindings.glsl)
#include "common/bindings.glsl"
#include "integrator/profile.glsl"
#include "bsdf/common.glsl"
// Draw-ahead (sampling/rng.glsl): where a path segment takes a known number of draws at most: a light
// sample, the BSDF sample (with the lobe choice where a material has several lobes), roulette. Media
// and environment maps take more, and a varying number.
#if defined(SAMPLER_SOBOL) && !defined(FEATURE_MEDIA) && !defined(FEATURE_ENV_MAP) && !defined(FEATURE_BACKGROUND) && \
    !defined(RNG_NO_DRAW_AHEAD)
#ifdef BSDF_HAS_LOBES
#define RNG_DRAW_AHEAD 4
#else
#define RNG_DRAW_AHEAD 3
#endif
#endif
#include "sampling/rng.glsl"
#include "camera/pinhole.glsl"
#include "scene/surface.glsl"
#include "integrator/next_event.glsl"
#ifdef FEATURE_MEDIA
#include "media/next_event.glsl"
#ifndef MEDIA_MAX_SCATTER
#define MEDIA_MAX_SCATTER 0xffffffffu
#endif
#endif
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

// Russian roulette from vertex rr_depth on: survive with probability q (false: end the path), divide by q.
bool survive_roulette(inout vec3 beta, float eta_scale, uint depth, uint rr_depth, inout Rng rng) {
#if INTEGRATOR_RR_MODE != 0
    if (depth >= rr_depth) {
#if INTEGRATOR_RR_MODE == 1
        float q = INTEGRATOR_RR_Q;
#else
        vec3 b = beta * eta_scale;
        float q = min(max(b.r, max(b.g, b.b)), 0.95);
#endif
        if (!(rng_next(rng) < q)) {
            return false;
        }
        beta /= q;
    }
#endif
    return true;
}

// Zero at run time (gl_NumWorkGroups.z is 1), but not to the compiler. Mesa 22.3's lavapipe
// specialises a kernel on uniforms that alone decide a loop bound or an `if` ("inline uniforms") and
// did so again at every dispatch, 7-48 ms each here (README "Speed"); a bound that adds this is no
// longer decided by uniforms alone (tests/inline_uniforms.rs).
uint opaque_zero() { return gl_NumWorkGroups.z >> 31u; }

// The state of a path between its segments.
struct PathState {
    Ray ray;                 // the segment's ray
    uint depth;              // its index: 1 for the camera ray (Mitsuba's max_depth convention)
    vec3 beta;               // path throughput: product of f cos / pdf (and 1/q for roulette)
    float pdf_bsdf_prev;     // solid-angle pdf of the BSDF sample that started this segment
#ifdef USE_MIS
    vec3 ref_p_prev;         // the vertex that started this segment and its shading normal: the
    vec3 ref_n_prev;         // light BVH's selection pmf depends on them
#endif
    uvec2 origin_skip;       // the triangles the segment's ray cannot hit: the one it leaves from and
                             // those in its plane (bvh_trace's skip; none from the camera or a medium)
    bool specular_prev;      // that sample came from a delta lobe (light sampling cannot find it)
#ifdef FEATURE_VOLUME
    uint medium;             // the material whose absorbing interior the current segment crosses
#endif
    float eta_scale;         // product of eta^2 over refractions: undoes their radiance scaling for
                             // the roulette decision (pbrt's etaScale, Mitsuba's throughput * eta^2)
#ifdef FEATURE_MEDIA
    uint scatter_count;      // scattering events in media so far (MEDIA_MAX_SCATTER)
    uint null_crossings;     // index-matched boundaries crossed since the last vertex (the segment
                             // goes on as the same ray, from ray.tmin past the last of them)
    uint hero;               // the path's hero channel for free flights (drawn at its first medium)
    vec3 r_u;                // the other channels' path densities over the hero's (spectral MIS)
#endif
};

// Sample s of the pixel: its random numbers, its camera ray (segment 1) and an empty estimate.
PathState path_start(uvec2 pixel, uint pixel_index, uint seed, uint s, out Rng rng, out PathSample ps) {
    rng = rng_init(pixel_index, push.sample_base + s, seed);
    PathState st;
    st.ray = camera_ray(globals, pixel, rng_next2_now(rng));
    ps = path_sample_init();
    st.depth = 1u;
    st.beta = vec3(1.0);
    st.pdf_bsdf_prev = 0.0;
#ifdef USE_MIS
    st.ref_p_prev = vec3(0.0);
    st.ref_n_prev = vec3(0.0);
#endif
    st.origin_skip = uvec2(INVALID_INDEX, 0u);
    st.specular_prev = false;
#ifdef FEATURE_VOLUME
    st.medium = INVALID_INDEX;
#endif
    st.eta_scale = 1.0;
#ifdef FEATURE_MEDIA
    path_media = medium_stack_initial();  // the interiors the camera is in
#ifdef FEATURE_MEDIA_GRID
    grid_rng = Rng(uvec4(rng.key.xy, 0u, rng.key.w ^ 0x5bd1e995u));  // the grid estimators' own stream
#endif
    st.scatter_count = 0u;
    st.null_crossings = 0u;
    st.hero = 3u;
    st.r_u = vec3(1.0);
#endif
    return st;
}

// A finished sample into the pixel's sums; a NaN or Inf sample is dropped (counted, not written into
// the image or any layer).
void finish_sample(PathSample ps, inout uint nonfinite, inout vec3 sum, inout PixelSums sums) {
    if (any(isnan(ps.L)) || any(isinf(ps.L))) {
        nonfinite += 1u;
    } else {
        sum += ps.L;
        accumulate_pixel_sums(sums, ps);
    }
}

// Unidirectional path tracing with next-event estimation (the lecture's iterative form), the samples
// of one pixel path after path. Each iteration of the segment loop traces one segment (st.ray), adds
// what reaches the camera along it (emission, and direct light at the vertex it finds) and samples
// the next direction; END_PATH ends the path. Each contribution is tagged with its number of bounces
// (scattering vertices between the camera and the light) for the per-bounce layers.
// The loops around the segment: with PATH_REGENERATION one loop, in which a lane whose path ends
// starts its next sample in the same iteration, so a SIMD group's lanes stay busy until their last
// sample; without it, a loop over the samples around a loop over one path's segments, which a SIMD
// group leaves once all of its lanes' paths have ended: its camera rays start together and trace
// coherently (what large scenes' traversal prefers; the host chooses, src/integrator.rs), and the
// start of a sample is not in the segment loop, whose every branch that any lane takes a SIMD driver
// runs (Mesa 22.3's lavapipe runs them all). Either way each pixel's samples are traced and
// accumulated in sample order: the image is the same, bit for bit.
void render_samples(uvec2 pixel, uint pixel_index, uint seed, inout RayCounts counts, inout uint nonfinite,
                    inout vec3 sum, inout PixelSums sums) {
    uint max_depth = globals.dims.z;
    uint rr_depth = globals.dims.w;
    // Bounded: each iteration starts a sample or advances a path by a segment (or past an
    // index-matched boundary, at most MEDIA_MAX_NULL_CROSSINGS + 1 per segment).
#ifdef FEATURE_MEDIA
    uint per_segment = MEDIA_MAX_NULL_CROSSINGS + 2u;
#else
    uint per_segment = 1u;
#endif
    Rng rng;
    PathSample ps;
    PathState st;
#if PATH_REGENERATION
// END_PATH: the lane's next iteration starts its next sample.
#define END_PATH { tracing = false; continue; }
    bool tracing = false;  // a path is being traced
    bool traced = false;   // ps holds a finished path not accumulated yet
    uint s = 0u;           // samples started
    uint max_steps = push.sample_count * (max_depth * per_segment + 1u) + 1u + opaque_zero();
    for (uint step = 0u; step < max_steps; ++step) {
        if (tracing) {
            st.depth += 1u;  // the previous iteration went on to the next segment
            if (st.depth > max_depth) {
                tracing = false;
            }
        }
        if (!tracing) {
            PROFILE_START(t_samples);
            if (traced) {
                finish_sample(ps, nonfinite, sum, sums);
                traced = false;
            }
            if (s == push.sample_count) {
                break;
            }
            st = path_start(pixel, pixel_index, seed, s, rng, ps);
            tracing = true;
            s += 1u;
            traced = true;
            PROFILE_STOP(t_samples, PROFILE_SAMPLES);
        }
#else
// END_PATH: the lane leaves the segment loop. (The segment's code below is shared by both loops.)
#define END_PATH break
    uint max_segments = max_depth * per_segment + opaque_zero();
    for (uint s = 0u; s < push.sample_count + opaque_zero(); ++s) {
        PROFILE_START(t_start);
        st = path_start(pixel, pixel_index, seed, s, rng, ps);
        PROFILE_STOP(t_start, PROFILE_SAMPLES);
        for (uint k = 0u; k < max_segments; ++k) {
        if (k != 0u) {
            st.depth += 1u;  // the previous iteration went on to the next segment
            if (st.depth > max_depth) {
                break;
            }
        }
#endif
#ifdef RNG_DRAW_AHEAD
        PROFILE_START(t_rng);
        rng_draw_ahead(rng);  // the segment's draws, before its traversal (sampling/rng.glsl)
        PROFILE_STOP(t_rng, PROFILE_RNG);
#endif
        Hit hit;
        bool capped;
        PROFILE_START(t_trace);
        bool found = bvh_trace(st.ray, false, st.origin_skip, hit, capped);
        PROFILE_STOP(t_trace, PROFILE_TRACE);
        PROFILE_STOP_IF(st.depth == 1u, t_trace, PROFILE_TRACE_CAMERA);
        if (capped) {
            counts.capped += 1u;
        }
#ifdef FEATURE_MEDIA
        // ---- The medium along the segment: its emission, then a free flight that either scatters
        //      inside (a medium vertex: direct light and phase sampling) or reaches the surface ----
        uint med = medium_current(path_media);
        if (med != INVALID_INDEX) {
            Medium md = medium_load(med);
            vec3 sigma_t = md.sigma_a + md.sigma_s;
            // The part of the segment in this medium: from ray.tmin (0, or just past the index-matched
            // boundary crossed last) to the hit; t below is measured from seg_o.
            vec3 seg_o = st.ray.o + st.ray.tmin * st.ray.d;
            float t_max = found ? hit.t - st.ray.tmin : FLOAT_INF;
            float t = t_max;
            bool scattered = false;
#ifdef FEATURE_MEDIA_GRID
            uint grid = medium_grid(med);
            if (grid != INVALID_INDEX) {
                // A heterogeneous medium (media/heterogeneous.glsl): delta tracking, or marching.
                bool may_scatter = st.scatter_count < MEDIA_MAX_SCATTER && max3(md.sigma_s) > 0.0;
                if (st.hero == 3u) {
                    st.hero = min(uint(rng_next(rng) * 3.0), 2u);
                }
                vec3 le;
                uint event = grid_free_flight(md, grid, seg_o, st.ray.d, t_max, st.hero, may_scatter, st.beta, st.r_u, le, t);
                if (max3(le) > 0.0) {
                    add_contribution(ps, le, st.depth - 1u);
                }
                if (event == GRID_ENDED) {
                    END_PATH;  // the path ends
                }
                scattered = event == GRID_SCATTERED;
            } else {
#endif
            if (max3(md.emission) > 0.0) {
                add_contribution(ps, st.beta * md.emission * medium_emission_integral(sigma_t, t_max), st.depth - 1u);
            }
            if (st.scatter_count < MEDIA_MAX_SCATTER && max3(md.sigma_s) > 0.0) {
                if (st.hero == 3u) {
                    st.hero = min(uint(rng_next(rng) * 3.0), 2u);
                }
                vec3 f_over_p, ratio;
                scattered = medium_free_flight(sigma_t, md.sigma_s, t_max, st.hero, rng_next(rng), t, f_over_p, ratio);
                media_spectral_mis(st.beta, st.r_u, f_over_p, ratio);
            } else {
                st.beta *= medium_transmittance(sigma_t, t_max);  // absorption only (or no more scattering)
            }
#ifdef FEATURE_MEDIA_GRID
            }
#endif
            if (scattered) {
                if (st.depth == max_depth || all(equal(st.beta, vec3(0.0)))) {
                    END_PATH;  // the path ends
                }
                st.scatter_count += 1u;
                vec3 p = seg_o + t * st.ray.d;
#if USE_LIGHT_SAMPLING
                add_contribution(ps, st.beta * medium_direct(p, st.ray.d, md, path_media, rng, counts.shadow, counts.capped),
                                 st.depth);
#endif
                float pdf;
                vec3 wi = phase_sample(md.phase, md.g, st.ray.d, rng_next2(rng), pdf);  // weight 1: exact
                st.pdf_bsdf_prev = pdf;
#ifdef USE_MIS
                st.ref_p_prev = p;  // a medium vertex has no normal
                st.ref_n_prev = vec3(0.0);
#endif
                st.specular_prev = false;
                if (!survive_roulette(st.beta, st.eta_scale, st.depth, rr_depth, rng)) {
                    END_PATH;  // the path ends
                }
                st.ray = Ray(p, 0.0, wi, FLOAT_INF);
                st.origin_skip = uvec2(INVALID_INDEX, 0u);
                st.null_crossings = 0u;
                counts.extension += 1u;
                continue;
            }
        }
#endif

        // ---- Escaped: environment radiance, in full where light sampling could not have found it (the
        //      camera ray, unless hidden; always without light sampling), with MIS weighted ----
        if (!found) {
#ifdef HAS_ENVIRONMENT
            if (st.depth == 1u) {
                // Hidden (--hide-env) by a factor, not an `if` on a uniform alone (see opaque_zero);
                // beta: media before the first vertex.
                float shown = globals.env_dims.z == 0u ? 1.0 : 0.0;
                add_contribution(ps, st.beta * env_radiance(st.ray.d) * shown, 0u);
            } else if (USE_LIGHT_SAMPLING == 0 || ENV_LIGHT_SAMPLING == 0 || st.specular_prev) {
                add_contribution(ps, st.beta * env_radiance(st.ray.d), st.depth - 1u);
            }
#if defined(USE_MIS) && ENV_LIGHT_SAMPLING
            else {
                float w = power_heuristic(st.pdf_bsdf_prev, light_select_env_probability() * env_pdf(st.ray.d));
                add_contribution(ps, st.beta * env_radiance(st.ray.d) * w, st.depth - 1u);
            }
#endif
#endif
            END_PATH;  // the path ends
        }
#ifdef FEATURE_VOLUME
        // ---- Absorption along the segment inside a medium (Beer-Lambert transmittance) ----
        if (st.medium != INVALID_INDEX) {
            st.beta *= exp(-material_absorption(st.medium) * (hit.t - st.ray.tmin));
        }
#endif
        PROFILE_START(t_surface);
        SurfaceInteraction si = surface_interaction(st.ray, hit);
        PROFILE_STOP(t_surface, PROFILE_SURFACE);
#ifdef FEATURE_MEDIA
        // ---- An index-matched boundary is no path vertex: cross it and continue the segment ----
        if (medium_is_null_boundary(si.material)) {
            medium_cross(path_media, si.material, si.front);
            st.null_crossings += 1u;
            if (st.null_crossings > MEDIA_MAX_NULL_CROSSINGS) {
                media_capped += 1u;
                END_PATH;  // the path ends
            }
            // The same ray goes on past the boundary (no new origin: an offset origin would skip a
            // sliver of the medium behind the boundary, a bias).
            st.ray.tmin = crossing_tmin(st.ray, hit.t);
            st.origin_skip = uvec2(si.tri, si.coplanar);  // crossed once, not met again
            st.depth -= 1u;  // the same segment goes on
            continue;
        }
        float dist_prev = hit.t;  // from the previous vertex (the segment's ray starts there)
#else
        float dist_prev = hit.t;
#endif
        PROFILE_START(t_emission);
        if (st.depth == 1u) {
            record_first_hit(ps, si, hit.t);
        }

        // ---- Emission: in full where light sampling could not have found it (the camera ray, or
        //      always when light sampling is off); with MIS, weighted against light sampling ----
        if (st.depth == 1u || USE_LIGHT_SAMPLING == 0 || st.specular_prev) {
            add_contribution(ps, st.beta * surface_emission(si), st.depth - 1u);
        }
#if defined(USE_MIS) && defined(FEATURE_EMISSIVE_TRIANGLES)
        else if (si.front && dot(material_emission_factor(si.material), vec3(1.0)) > 0.0) {
            float pdf_light = emitter_pdf_solid_angle(si.tri, st.ray.d, dist_prev, st.ref_p_prev, st.ref_n_prev);
#if ENV_LIGHT_SAMPLING
            pdf_light *= 1.0 - light_select_env_probability();  // the combined light-sampling pdf
#endif
            float w = power_heuristic(st.pdf_bsdf_prev, pdf_light);
            add_contribution(ps, st.beta * surface_emission(si) * w, st.depth - 1u);
        }
#endif
        PROFILE_STOP(t_emission, PROFILE_EMISSION);
        if (!si.scatters || st.depth == max_depth) {
            END_PATH;  // back face of a one-sided surface is black; or the path is at its length limit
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
            add_contribution(ps, st.beta * estimate_direct(si, frame, m, lobes, rng, counts.shadow, counts.capped), st.depth);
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
            END_PATH;  // the path ends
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
            END_PATH;  // no valid sample, or a shading-normal direction below the geometric surface
        }
#if INTEGRATOR_KIND == KIND_WHITTED
        weight *= p_delta;
#endif
        st.beta *= weight;
        st.pdf_bsdf_prev = pdf;
#ifdef USE_MIS
        st.ref_p_prev = si.p;
        st.ref_n_prev = si.ns;
#endif
        st.specular_prev = delta;
#if defined(FEATURE_SPECULAR) || defined(FEATURE_ROUGH_GLASS)
        if (refracted && !mat_thin(m)) {
            float eta = glass_eta(m, si.front);
            st.eta_scale *= eta * eta;
#ifdef FEATURE_VOLUME
            st.medium = si.front ? si.material : INVALID_INDEX;  // entering or leaving the solid
#endif
#ifdef FEATURE_MEDIA
            medium_cross(path_media, si.material, si.front);
#endif
        }
#endif

        // ---- Russian roulette from vertex rr_depth on ----
        if (!survive_roulette(st.beta, st.eta_scale, st.depth, rr_depth, rng)) {
            END_PATH;  // the path ends
        }

        // ---- State update: the extension ray ----
        st.ray = Ray(spawn_origin(si.p, transmitted ? -si.ng : si.ng), 0.0, wi, FLOAT_INF);
        st.origin_skip = uvec2(si.tri, si.coplanar);
        counts.extension += 1u;
#ifdef FEATURE_MEDIA
        st.null_crossings = 0u;
#endif
        PROFILE_STOP(t_bsdf, PROFILE_BSDF);
#if PATH_REGENERATION
    }
#else
        }
        PROFILE_START(t_finish);
        finish_sample(ps, nonfinite, sum, sums);
        PROFILE_STOP(t_finish, PROFILE_SAMPLES);
    }
#endif
#undef END_PATH
}

// The film tile this workgroup renders. lavapipe hands each of its threads one contiguous block of
// workgroup indices (x fastest: lp_cs_tpool), so with tile = workgroup the top of the image went to
// one thread and the bottom to another, whatever their cost, and the faster thread waited at the end
// of every dispatch (the bunny in a box: 815 against 1160 ticks of CPU time). Each axis's index is
// stepped instead by a stride coprime to its tile count, near the count over the golden ratio
// (integrator::tile_strides), and each row's columns are offset by the row: a permutation of the
// tiles under which any block of consecutive workgroups covers the film evenly. Pixels keep their
// samples and sums (only which invocation traces them changes): the image is the same, bit for bit.
uvec2 tile_of_workgroup() {
    uvec2 n = gl_NumWorkGroups.xy;
    uvec2 stride = uvec2(globals.params.w & 0xffffu, globals.params.w >> 16u);
    uvec2 w = gl_WorkGroupID.xy;
    uint y = (w.y * stride.y) % n.y;
    uint x = (w.x + w.y * stride.x) % n.x;
    return uvec2(x, y);
}

void main() {
    globals = globals_ubo;  // before any branch: scalar loads (common/bindings.glsl)
    uvec2 pixel = tile_of_workgroup() * gl_WorkGroupSize.xy + gl_LocalInvocationID.xy;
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
    render_samples(pixel, pixel_index, seed, counts, nonfinite, sum, sums);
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
    for (uint i = 0u; i < 2u + opaque_zero(); ++i) {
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
#ifdef FEATURE_MEDIA
    if (media_capped != 0u) {
        atomicAdd(stats[STAT_MEDIA_CAPPED], media_capped);
    }
#endif
}
