// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: estimators in heterogeneous media (FEATURE_MEDIA_GRID): a material's sigma_a, sigma_s and
// emission times the density of its grid (media/grid.glsl) at each point.
//
// Free flight (MEDIA_TRANSMITTANCE 0 or 1): delta tracking with the majorant grid, as pbrt-v4's
// VolPathIntegrator: along each majorant segment, tentative collisions at rate sigma_maj[c] (c the
// path's hero channel); at each, the emission j(x) is added with the tentative collision's weight,
// then an absorption (probability sigma_a[c] / sigma_maj[c]: the path ends), a scattering
// (sigma_s[c] / sigma_maj[c]: a medium vertex) or a null collision (the rest: go on). The other
// channels stay unbiased through the path-level spectral MIS of media/homogeneous.glsl: per event the
// factor f and the densities p_k had channel k been the hero are
//   null: f = T_maj sigma_n, p_k = T_maj,k sigma_n,k    scattering: f = T_maj sigma_s, p_k = T_maj,k sigma_s,k
//   passage to t_max: f = T_maj, p_k = T_maj,k          (sigma_n = sigma_maj - sigma_t >= 0)
// and the emission at a tentative collision weighs beta T_maj / p_c / mean(r sigma_maj T_maj / p_c),
// p_c = sigma_maj[c] T_maj[c] (pbrt's r_e). Where no more scattering is allowed (--max-scatter, or a
// medium without sigma_s), a scattering event ends the path too: the segment only attenuates (by
// sigma_t, as the homogeneous case does).
//
// Transmittance of shadow rays (MEDIA_TRANSMITTANCE): 0 ratio tracking, T = prod (1 - sigma_t(x_i) /
// mu) over tentative collisions at rate mu = max over channels of the majorant (one grey majorant, so
// every channel is unbiased), with pbrt's roulette once max(T) < 0.05; 1 delta tracking's 0/1 estimate
// (each channel dies at a tentative collision with probability sigma_t / mu, one number for all three);
// 2 fixed-step ray marching (the lecture's baseline, biased): T = exp(-sum sigma_t(x_i) h_i) over cells
// of MEDIA_MARCH_STEP from where the ray enters the grid, x_i uniform in cell i (one random offset per
// ray), so the optical depth is unbiased and T is not (Jensen). In march mode free flights invert the
// marched optical depth of the hero channel (sigma_t constant in each cell) and the emission is the
// marched integral sum_i T_i j_i (1 - e^(-sigma_t,i h_i)) / sigma_t,i.
//
// Every loop is bounded: GRID_MAX_EVENTS tentative collisions and majorant cells per free flight or
// shadow segment, GRID_MAX_MARCH_STEPS cells per march; reaching a bound ends that estimate (the path,
// or the shadow ray, contributes 0) and counts in STAT_MEDIA_CAPPED.
#ifndef MEDIA_HETEROGENEOUS_GLSL
#define MEDIA_HETEROGENEOUS_GLSL
#include "media/grid.glsl"
#include "media/homogeneous.glsl"

#ifndef MEDIA_TRANSMITTANCE
#define MEDIA_TRANSMITTANCE 0
#endif
#ifndef MEDIA_MARCH_STEP
#define MEDIA_MARCH_STEP 0.01
#endif
#define GRID_MAX_EVENTS 1024u
#define GRID_MAX_MARCH_STEPS 512u

#define GRID_PASSAGE 0u
#define GRID_SCATTERED 1u
#define GRID_ENDED 2u

// The random numbers of grid estimators: a stream of their own (the path's stream stays as in
// homogeneous scenes), set per sample by pathtrace.comp.
Rng grid_rng;

float grid_max3(vec3 c) { return max(c.r, max(c.g, c.b)); }

#if MEDIA_TRANSMITTANCE == 2
// Ray marching: the cells of [t0, t1] and the point of each, for the optical depth (see above).
// Transmittance of the segment [0, t_max] of ray (o, d).
vec3 grid_march_transmittance(GridInfo g, vec3 sigma_t0, vec3 o, vec3 d, float t_max) {
    Dda it;
    if (!dda_init(g, o, d, t_max, it)) {
        return vec3(1.0);
    }
    vec3 qo = grid_point(g, o), qd = grid_dir(g, d);
    float h = MEDIA_MARCH_STEP;
    float u = rng_next(grid_rng);
    vec3 tau = vec3(0.0);
    float a = it.t_min;
    for (uint i = 0u; i < GRID_MAX_MARCH_STEPS; ++i) {
        float b = min(a + h, it.t_max);
        float x = a + u * (b - a);
        tau += sigma_t0 * (grid_density(g, qo + x * qd) * (b - a));
        if (b >= it.t_max) {
            return exp(-tau);
        }
        a = b;
    }
    media_capped += 1u;
    return vec3(0.0);
}
#endif

// Transmittance along the segment [0, t_max] of ray (o, d) in medium md with grid `grid`.
vec3 grid_transmittance(Medium md, uint grid, vec3 o, vec3 d, float t_max) {
    GridInfo g = grid_load(grid);
    vec3 sigma_t0 = md.sigma_a + md.sigma_s;
#if MEDIA_TRANSMITTANCE == 2
    return grid_march_transmittance(g, sigma_t0, o, d, t_max);
#else
    Dda it;
    if (!dda_init(g, o, d, t_max, it)) {
        return vec3(1.0);
    }
    vec3 qo = grid_point(g, o), qd = grid_dir(g, d);
    float mu_t0 = grid_max3(sigma_t0);
    vec3 tr = vec3(1.0);
    float t0 = 0.0, t1 = -1.0, mu = 0.0;  // the current majorant segment (none yet)
    bool have = false;
    for (uint i = 0u; i < GRID_MAX_EVENTS; ++i) {
        if (!have) {
            float maj;
            if (!dda_next(g, it, t0, t1, maj)) {
                return tr;
            }
            mu = maj * mu_t0;
            have = true;
        }
        if (!(mu > 0.0)) {
            have = false;  // an empty cell: nothing to collide with
            continue;
        }
        float t = t0 - log(1.0 - rng_next(grid_rng)) / mu;
        if (!(t < t1)) {
            have = false;
            continue;
        }
        t0 = t;
        vec3 sigma_t = sigma_t0 * grid_density(g, qo + t * qd);
#if MEDIA_TRANSMITTANCE == 1
        float u = rng_next(grid_rng);
        tr = mix(tr, vec3(0.0), lessThan(vec3(u), sigma_t / mu));
        if (all(equal(tr, vec3(0.0)))) {
            return tr;
        }
#else
        tr *= max(vec3(1.0) - sigma_t / mu, vec3(0.0));
        if (grid_max3(tr) < 0.05) {
            if (rng_next(grid_rng) < 0.75) {
                return vec3(0.0);
            }
            tr /= 0.25;
        }
#endif
    }
    media_capped += 1u;
    return vec3(0.0);
#endif
}

// Free flight along the segment [0, t_max] of ray (o, d) in medium md with grid `grid`, hero channel
// `hero`: GRID_PASSAGE (reached t_max), GRID_SCATTERED (at t) or GRID_ENDED (absorbed, or no
// contribution). Updates beta and the channel ratios r (media_spectral_mis); `le` gets the emission
// collected on the way, already weighted by the path throughput.
uint grid_free_flight(Medium md, uint grid, vec3 o, vec3 d, float t_max, uint hero, bool may_scatter,
                      inout vec3 beta, inout vec3 r, out vec3 le, out float t) {
    le = vec3(0.0);
    t = t_max;
    GridInfo g = grid_load(grid);
    Dda it;
    if (!dda_init(g, o, d, t_max, it)) {
        return GRID_PASSAGE;  // the ray misses the grid's box: density 0 all the way
    }
    vec3 qo = grid_point(g, o), qd = grid_dir(g, d);
    vec3 sigma_t0 = md.sigma_a + md.sigma_s;
    bool emits = grid_max3(md.emission) > 0.0;
#if MEDIA_TRANSMITTANCE == 2
    // Ray marching: invert the hero channel's marched optical depth.
    float h = MEDIA_MARCH_STEP;
    vec3 beta0 = beta;  // the emission's weight (the whole segment's, whatever the free flight does)
    float u = rng_next(grid_rng);
    float target = -log(1.0 - rng_next(grid_rng));
    vec3 tau = vec3(0.0);
    float a = it.t_min;
    bool collided = false;
    for (uint i = 0u; i < GRID_MAX_MARCH_STEPS; ++i) {
        float b = min(a + h, it.t_max);
        float x = a + u * (b - a);
        float dens = grid_density(g, qo + x * qd);
        vec3 sigma_t = sigma_t0 * dens;
        if (emits) {
            le += beta0 * exp(-tau) * (md.emission * dens) * medium_emission_integral(sigma_t, b - a);
        }
        float s = sigma_t[hero];
        if (!collided && may_scatter && s > 0.0 && tau[hero] + s * (b - a) >= target) {
            collided = true;
            t = a + (target - tau[hero]) / s;
            vec3 tr = exp(-(tau + sigma_t * (t - a)));
            vec3 f = md.sigma_s * dens * tr;
            vec3 p = sigma_t * tr;
            float pc = p[hero];
            media_spectral_mis(beta, r, pc > 0.0 ? f / pc : vec3(0.0), pc > 0.0 ? p / pc : vec3(1.0));
            if (!emits) {
                return GRID_SCATTERED;
            }
        }
        tau += sigma_t * (b - a);
        if (b >= it.t_max) {
            if (collided) {
                return GRID_SCATTERED;
            }
            vec3 tr = exp(-tau);
            if (!may_scatter) {
                beta *= tr;  // attenuation only
                return GRID_PASSAGE;
            }
            float pc = tr[hero];
            media_spectral_mis(beta, r, pc > 0.0 ? tr / pc : vec3(0.0), pc > 0.0 ? tr / pc : vec3(1.0));
            return GRID_PASSAGE;
        }
        a = b;
    }
    media_capped += 1u;
    return GRID_ENDED;
#else
    vec3 t_maj = vec3(1.0);  // majorant transmittance since the last tentative collision
    float t0 = 0.0, t1 = -1.0;
    vec3 sigma_maj = vec3(0.0);
    bool have = false;
    for (uint i = 0u; i < GRID_MAX_EVENTS; ++i) {
        if (!have) {
            float maj;
            if (!dda_next(g, it, t0, t1, maj)) {
                // Passage: f = T_maj, p_k = T_maj,k.
                float pc = t_maj[hero];
                media_spectral_mis(beta, r, pc > 0.0 ? t_maj / pc : vec3(0.0), pc > 0.0 ? t_maj / pc : vec3(1.0));
                return GRID_PASSAGE;
            }
            sigma_maj = maj * sigma_t0;
            have = true;
        }
        if (!(sigma_maj[hero] > 0.0)) {
            t_maj *= exp(-sigma_maj * (t1 - t0));
            have = false;
            continue;
        }
        float tc = t0 - log(1.0 - rng_next(grid_rng)) / sigma_maj[hero];
        if (!(tc < t1)) {
            t_maj *= exp(-sigma_maj * (t1 - t0));
            have = false;
            continue;
        }
        t_maj *= exp(-sigma_maj * (tc - t0));
        t0 = tc;
        float dens = grid_density(g, qo + tc * qd);
        vec3 sigma_a = md.sigma_a * dens, sigma_s = md.sigma_s * dens;
        float pdf = sigma_maj[hero] * t_maj[hero];
        if (emits) {
            vec3 r_e = r * sigma_maj * t_maj / pdf;
            float m = dot(r_e, vec3(1.0 / 3.0));
            if (m > 0.0) {
                le += beta * t_maj / pdf * (md.emission * dens) / m;
            }
        }
        float p_absorb = sigma_a[hero] / sigma_maj[hero];
        float p_scatter = sigma_s[hero] / sigma_maj[hero];
        float um = rng_next(grid_rng);
        if (um < p_absorb) {
            return GRID_ENDED;
        }
        if (um < p_absorb + p_scatter) {
            if (!may_scatter) {
                return GRID_ENDED;  // attenuation only: scattering removes the path as absorption does
            }
            vec3 f = t_maj * sigma_s;
            float pc = f[hero];
            media_spectral_mis(beta, r, f / pc, f / pc);  // pc > 0: p_scatter > um >= 0
            t = tc;
            return GRID_SCATTERED;
        }
        vec3 f = t_maj * max(sigma_maj - sigma_a - sigma_s, vec3(0.0));
        float pc = f[hero];
        if (!(pc > 0.0)) {
            return GRID_ENDED;
        }
        media_spectral_mis(beta, r, f / pc, f / pc);
        t_maj = vec3(1.0);
    }
    media_capped += 1u;
    return GRID_ENDED;
#endif
}

#endif
