// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: test entry point: draws samples from the megakernel's own sampling routines (the same include
// files), one per invocation, so tests can run chi-square goodness-of-fit tests on the GLSL itself.
//   mode 0: Lambert BSDF sampling (bsdf/lambert.glsl) at normal incidence: (wi.xyz, pdf)
//   mode 1: emitter sampling (lights/emitters.glsl: alias table + uniform point on the triangle):
//           (triangle bits, barycentric b1, barycentric b2, pdf_area)
//   mode 2: smooth dielectric sampling (bsdf/specular.glsl) for wo at cos(theta) = param_a, relative
//           ior param_b, entering if param_c > 0, thin-walled if param_d > 0: (wi.xyz, weight.r)
//   mode 3: GGX conductor sampling (bsdf/microfacet.glsl), F0 = 1, for wo at cos(theta) = param_a and
//           alpha = param_b: (wi.x, wi.y, pdf, weight.r); pdf 0 marks a rejected sample.
//           The reported pdf is also checked against ggx_pdf (negated on a mismatch).
//   The whole material BSDF (bsdf/common.glsl: lobe choice, one-sample MIS, delta lobes) for material
//   index param_d, wo at cos(theta) = param_a in the xz-plane, entering if param_c > 0:
//   mode 4: bsdf_sample: (wi.xyz, code); code = the pdf (> 0) of a non-delta sample, -1 a delta
//           sample, 0 a rejected one, NaN where the pdf differs from bsdf_pdf(wi) or the weight from
//           bsdf_eval / pdf.
//   mode 5: the same samples' weights: (weight.rgb, 1 for a delta sample else 0).
//   mode 6: the density and BSDF on a grid of count cells, param_b rows in cos(theta) over [-1, 1]
//           (midpoints) by count / param_b columns in phi: (bsdf_pdf, bsdf_eval(wo, wi).g,
//           bsdf_eval(wi, wo).g where wi.z > 0 (reciprocity) else 0, P(delta lobe)); the pdf is NaN
//           where any channel of bsdf_eval is negative or not finite.
//   mode 7: phase function sampling (media/phase.glsl), type param_a, g = param_b, travel direction
//           +z: (wi.xyz, pdf); the pdf is NaN where it differs from phase_eval at the returned wi.
//   mode 8: free-flight sampling (media/homogeneous.glsl) with sigma_t = sigma_s = (param_a, param_b,
//           param_c) and t_max = param_d, a uniformly chosen hero channel: (t, or -1 for a passage to
//           t_max; the one-segment spectral MIS weight .rgb, media_spectral_mis from beta = r = 1).
#version 460
#extension GL_GOOGLE_include_directive : require
layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

#define FEATURE_EMISSIVE_TRIANGLES 1
#define FEATURE_MICROFACET 1
#define FEATURE_SPECULAR 1
#define FEATURE_ROUGH_GLASS 1
#define FEATURE_COAT 1
#include "common/bindings.glsl"
#include "sampling/rng.glsl"
#include "bsdf/common.glsl"
#include "lights/emitters.glsl"
#include "media/phase.glsl"
#include "media/homogeneous.glsl"

layout(std430, set = 0, binding = BINDING_TEST_OUT) writeonly buffer SamplesOut { vec4 samples[]; };

layout(push_constant) uniform TestPush {
    uint count;
    uint mode;
    uint seed;
    float param_a;
    float param_b;
    float param_c;
    float param_d;
} test_push;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= test_push.count) {
        return;
    }
    Rng rng = rng_init(i, 0u, test_push.seed);
    if (test_push.mode == 0u) {
        Material m = Material(vec4(0.7, 0.5, 0.3, 1.0), vec4(0.0), vec4(0.0, 1.0, 0.0, 1.5),
                              vec4(uintBitsToFloat(INVALID_INDEX)),
                              vec4[8](vec4(0.0), vec4(0.0), vec4(0.0), vec4(0.0), vec4(0.0), vec4(0.0),
                                      vec4(0.0), vec4(0.0)), vec4(0.0), vec4(0.0));
        vec3 wi;
        float pdf;
        bool delta;
        vec3 weight = bsdf_sample(m, vec3(0.0, 0.0, 1.0), vec3(0.0, rng_next2(rng)), true, wi, pdf, delta);
        // The weight must be f cos / pdf = albedo; report a mismatch as a NaN pdf.
        bool weight_ok = all(lessThan(abs(weight - m.base_color.rgb), vec3(1e-6)));
        samples[i] = vec4(wi, weight_ok ? pdf : uintBitsToFloat(0x7fc00000u));
    } else if (test_push.mode == 3u) {
        float c = test_push.param_a;
        vec3 wo = vec3(sqrt(max(0.0, 1.0 - c * c)), 0.0, c);
        vec3 wi;
        float pdf;
        vec3 w = ggx_sample(vec3(1.0), test_push.param_b, wo, rng_next2(rng), wi, pdf);
        float p2 = ggx_pdf(test_push.param_b, wo, wi);
        // h is recomputed from wi in ggx_pdf: float rounding of a steep D at small alpha allows 1e-3.
        bool same = abs(p2 - pdf) <= 1e-3 * max(pdf, 1.0);
        samples[i] = vec4(wi.x, wi.y, same ? pdf : -pdf, w.r);
    } else if (test_push.mode == 4u || test_push.mode == 5u) {
        Material m = material_load(uint(test_push.param_d));
        float c = test_push.param_a;
        bool entering = test_push.param_c > 0.0;
        vec3 wo = vec3(sqrt(max(0.0, 1.0 - c * c)), 0.0, c);
        vec3 wi;
        float pdf;
        bool delta;
        vec3 u = vec3(rng_next(rng), rng_next2(rng));
        vec3 w = bsdf_sample(m, wo, u, entering, wi, pdf, delta);
        if (test_push.mode == 5u) {
            samples[i] = vec4(w, delta ? 1.0 : 0.0);
            return;
        }
        float code;
        if (all(equal(w, vec3(0.0)))) {
            code = 0.0;
        } else if (delta) {
            code = -1.0;
        } else {
            float p2 = bsdf_pdf(m, wo, wi, entering);
            vec3 w2 = bsdf_eval(m, wo, wi, entering) / p2;
            bool same = abs(p2 - pdf) <= 1e-4 * pdf && all(lessThanEqual(abs(w2 - w), 1e-4 * max(w, vec3(1e-3))));
            code = same && pdf > 0.0 ? pdf : uintBitsToFloat(0x7fc00000u);
        }
        samples[i] = vec4(wi, code);
    } else if (test_push.mode == 6u) {
        Material m = material_load(uint(test_push.param_d));
        float c = test_push.param_a;
        bool entering = test_push.param_c > 0.0;
        vec3 wo = vec3(sqrt(max(0.0, 1.0 - c * c)), 0.0, c);
        uint rows = uint(test_push.param_b);
        uint cols = test_push.count / rows;
        float mu = -1.0 + 2.0 * (float(i / cols) + 0.5) / float(rows);
        float phi = 2.0 * PI * (float(i % cols) + 0.5) / float(cols);
        float st = sqrt(max(0.0, 1.0 - mu * mu));
        vec3 wi = vec3(st * cos(phi), st * sin(phi), mu);
        float pdf = bsdf_pdf(m, wo, wi, entering);
        vec3 f = bsdf_eval(m, wo, wi, entering);
        float f_rev = wi.z > 0.0 ? bsdf_eval(m, wi, wo, entering).g : 0.0;
        bool ok = all(greaterThanEqual(f, vec3(0.0))) && !any(isinf(f)) && !isinf(pdf) && pdf >= 0.0;
        samples[i] = vec4(ok ? pdf : uintBitsToFloat(0x7fc00000u), f.g, f_rev, lobes_delta(material_lobes(m, wo)));
    } else if (test_push.mode == 7u) {
        uint type = uint(test_push.param_a);
        float g = test_push.param_b;
        float pdf;
        vec3 wi = phase_sample(type, g, vec3(0.0, 0.0, 1.0), rng_next2(rng), pdf);
        float p2 = phase_eval(type, g, wi.z);
        samples[i] = vec4(wi, abs(p2 - pdf) <= 1e-3 * pdf ? pdf : uintBitsToFloat(0x7fc00000u));
    } else if (test_push.mode == 8u) {
        vec3 sigma = vec3(test_push.param_a, test_push.param_b, test_push.param_c);
        vec2 u = rng_next2(rng);
        float t;
        vec3 f, ratio;
        bool collided = medium_free_flight(sigma, sigma, test_push.param_d, min(uint(u.x * 3.0), 2u), u.y, t, f, ratio);
        vec3 w = vec3(1.0), r = vec3(1.0);
        media_spectral_mis(w, r, f, ratio);
        samples[i] = vec4(collided ? t : -1.0, w);
    } else if (test_push.mode == 2u) {
        float c = test_push.param_a;
        vec3 wo = vec3(sqrt(max(0.0, 1.0 - c * c)), 0.0, c);
        vec3 wi;
        vec3 w = dielectric_sample(vec3(1.0), test_push.param_b, test_push.param_d > 0.0, test_push.param_c > 0.0, wo,
                                   rng_next(rng), wi);
        samples[i] = vec4(wi, w.r);
    } else {
        EmitterSample s = sample_emitter(rng_next2(rng), vec3(0.0), vec3(0.0));
        // Recover the chosen triangle and the barycentrics of the point by matching the alias table's
        // triangles: the sample carries the point, the test compares it with every emitter.
        uint tri = INVALID_INDEX;
        vec2 bary = vec2(0.0);
        for (uint e = 0u; e < globals.params.y; ++e) {
            uint t = emitter_load(e).tri;
            vec3 v0 = tri_v0(t), e1 = tri_e1(t), e2 = tri_e2(t);  // v1 - v0 = -e1, v2 - v0 = e2
            vec3 n = tri_normal_scaled(e1, e2);
            float area2 = dot(n, n);
            vec3 d = s.p - v0;
            float b1 = dot(cross(d, e2), n) / area2;
            float b2 = dot(cross(-e1, d), n) / area2;
            float off_plane = abs(dot(d, n)) * inversesqrt(area2);
            if (off_plane < 1e-5 && b1 >= -1e-5 && b2 >= -1e-5 && b1 + b2 <= 1.0 + 1e-5) {
                tri = t;
                bary = vec2(b1, b2);
                break;
            }
        }
        samples[i] = vec4(uintBitsToFloat(tri), bary, s.pdf_area);
    }
}
