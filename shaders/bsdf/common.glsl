// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the one BSDF interface, and its conventions, written once: the glTF 2.0 metallic-roughness
// material (with KHR_materials_transmission, _ior, _specular, _volume) as a mixture of lobes.
//
// Conventions (as Mitsuba 3's bsdf.h):
//   - Directions are in the local shading frame: the shading normal is +z; wo points towards the viewer
//     (the previous vertex), wi towards the next vertex / the light. Both are unit vectors. The caller
//     flips the frame for back faces, so wo.z > 0; `entering` says whether wo is outside (front face).
//   - bsdf_eval(m, wo, wi, entering) returns f(wo, wi) * |cos(theta_i)|: the cosine factor is INCLUDED.
//   - bsdf_pdf(m, wo, wi, entering) is the solid-angle density bsdf_sample would pick wi with.
//   - bsdf_sample(m, wo, u, entering, out wi, out pdf, out delta) returns the sample weight
//     f * |cos(theta_i)| / pdf (zero when the sample is rejected): the factor the path throughput beta
//     is multiplied by.
//   - Surfaces are one-sided unless the material is doubleSided or transmissive: the caller never calls
//     a BSDF from the back of a one-sided opaque one.
//
// The material (glTF 2.0 appendix B, KHR_materials_specular):
//   f = metallic                            * conductor(F0 = baseColor, Schlick)
//     + (1 - metallic) transmission         * dielectric(ior; transmission tinted by baseColor)
//     + (1 - metallic) (1 - transmission)   * [ s F(wo.h) spec + base(wo, wi) baseColor / pi ]
//   with s = specularFactor, F = F0 + (1 - F0)(1 - |wo.h|)^5, F0 = min(((ior - 1)/(ior + 1))^2 specularColor, 1)
//   and h = normalize(wo + wi), as the spec's fresnel_mix. Each specular lobe is a GGX microfacet lobe
//   (alpha = roughness^2, Smith height-correlated) or, at roughness 0, a delta lobe (mirror, smooth
//   glass, smooth coat). The transmission lobe uses the exact dielectric Fresnel (the physical form of
//   the spec's coat-over-btdf), as pbrt and Mitsuba do.
//   One departure from the spec's formula, for energy conservation: the spec weighs the diffuse base by
//   1 - s max(F(wo.h)), which creates energy wherever the coat reflects more than F(wo.h) averaged over
//   the diffuse directions (tests/bsdf_chi2.rs measured a white-furnace albedo of 1.55 at cos 0.1 for
//   the smooth coat, 1.11 at roughness 0.5). Here the base gets what the coat leaves on both
//   directions, normalised by the average (albedo scaling: Kelemen and Szirmay-Kalos 2001, Kulla and
//   Conty 2017; Mitsuba's `plastic` couples its diffuse base the same way with exact Fresnel):
//     base(wo, wi) = (1 - g(cos_o)) (1 - g(cos_i)) / (1 - g_avg),  g(c) = s max_rgb E_coat(c),
//   E_coat the coat lobe's directional albedo (Schlick F at roughness 0; host-computed GGX tables
//   otherwise, bsdf/coat_albedo.glsl) and g_avg its cosine-weighted average. It is reciprocal, equals
//   the spec at s = 0 (Lambertian), and a white base under any coat reflects 1.
//
// Sampling: one lobe is chosen with a probability proportional to its estimated albedo for this wo
// (material_lobes). A delta lobe returns its own weight (f / p_lobe); a sample from a non-delta lobe is
// weighed by f_total / pdf_total over all non-delta lobes (one-sample MIS, the balance heuristic), so
// bsdf_eval and bsdf_pdf cover the non-delta part (pdf weighted by the selection probabilities) and
// the estimate stays unbiased whichever lobe proposed the direction.
// Features: FEATURE_SPECULAR delta lobes, FEATURE_MICROFACET GGX reflection (rough metal and rough
// coat), FEATURE_ROUGH_GLASS rough transmission, FEATURE_COAT the dielectric layer over the diffuse.
// Without them a material is Lambertian (and the lobe choice draws no random number).
#ifndef BSDF_COMMON_GLSL
#define BSDF_COMMON_GLSL
#include "common/types.glsl"
#include "bsdf/lambert.glsl"
#include "bsdf/specular.glsl"
#include "bsdf/microfacet.glsl"
#include "bsdf/rough_dielectric.glsl"
#include "bsdf/coat_albedo.glsl"

#if defined(FEATURE_SPECULAR) || defined(FEATURE_MICROFACET) || defined(FEATURE_ROUGH_GLASS) || defined(FEATURE_COAT)
#define BSDF_HAS_LOBES 1
#endif

struct Frame {
    vec3 t;
    vec3 b;
    vec3 n;
};

Frame frame_from_normal(vec3 n) {
    Frame f;
    f.n = n;
    onb_from_normal(n, f.t, f.b);
    return f;
}

vec3 to_local(Frame f, vec3 v) { return vec3(dot(v, f.t), dot(v, f.b), dot(v, f.n)); }
vec3 to_world(Frame f, vec3 v) { return v.x * f.t + v.y * f.b + v.z * f.n; }

float luminance(vec3 c) { return dot(c, vec3(0.2126, 0.7152, 0.0722)); }
float max3(vec3 c) { return max(c.r, max(c.g, c.b)); }

// ---- The material's parameters ----
float mat_alpha(Material m) { return m.params.y * m.params.y; }
bool mat_thin(Material m) { return (floatBitsToUint(m.params.z) & MATERIAL_FLAG_THIN_WALLED) != 0u; }
// Roughness 0 makes every specular lobe a delta lobe (only compiled with FEATURE_SPECULAR; without it
// a zero roughness from a texture is the GGX lobe at its smallest alpha).
bool mat_smooth(Material m) {
#ifdef FEATURE_SPECULAR
    return m.params.y == 0.0;
#else
    return false;
#endif
}
float mat_transmission(Material m) {
#if defined(FEATURE_SPECULAR) || defined(FEATURE_ROUGH_GLASS)
    return m.emission.w;
#else
    return 0.0;
#endif
}
// Dielectric coat: specularFactor s (0: none) and F0 for the Schlick Fresnel (f90 = 1, times s).
float coat_weight(Material m) {
#ifdef FEATURE_COAT
    return m.specular.w;
#else
    return 0.0;
#endif
}
vec3 coat_f0(Material m) {
    float r = (m.params.w - 1.0) / (m.params.w + 1.0);
    return min(vec3(r * r) * m.specular.rgb, vec3(1.0));
}
// Relative index for crossing from wo's side; glTF allows ior 0 (F0 = 1 for the coat) which has no
// refraction: the dielectric lobe uses 1.5 there.
float glass_ior(Material m) { return m.params.w >= 1.0 ? m.params.w : 1.5; }
float glass_eta(Material m, bool entering) { return entering ? glass_ior(m) : 1.0 / glass_ior(m); }
bool glass_is_delta(Material m) {
#ifdef FEATURE_SPECULAR
    return mat_smooth(m) || glass_ior(m) == 1.0;
#else
    return false;
#endif
}

// What the coat reflects of light arriving at cos c, g(c) = s max_rgb E_coat(c), and its cosine-weighted
// average. Schlick's F is linear in F0, so the largest channel of E is the one with the largest F0.
float coat_g(Material m, float c) {
#ifdef FEATURE_COAT
    float f0 = max3(coat_f0(m));
    if (mat_smooth(m)) {
        return coat_weight(m) * schlick(vec3(f0), clamp(c, 0.0, 1.0)).x;
    }
    vec2 ab = coat_albedo_ab(c, m.params.y);
    return coat_weight(m) * (f0 * (ab.x - ab.y) + ab.y);
#else
    return 0.0;
#endif
}
float coat_g_avg(Material m) {
#ifdef FEATURE_COAT
    float f0 = max3(coat_f0(m));
    if (mat_smooth(m)) {
        return coat_weight(m) * (f0 + (1.0 - f0) * (1.0 / 21.0));  // the integral of (1 - c)^5 2c dc is 1/21
    }
    vec2 ab = coat_albedo_avg_ab(m.params.y);
    return coat_weight(m) * (f0 * (ab.x - ab.y) + ab.y);
#else
    return 0.0;
#endif
}
// Weight of the diffuse base under the coat for the pair (wo, wi), both above the surface.
float coat_base_weight(Material m, vec3 wo, vec3 wi) {
    float g_avg = coat_g_avg(m);
    if (g_avg >= 1.0) {
        return 0.0;  // a perfectly reflecting coat (F0 = 1) leaves nothing to the base
    }
    return (1.0 - coat_g(m, wo.z)) * (1.0 - coat_g(m, wi.z)) / (1.0 - g_avg);
}

// Selection probabilities for this wo (they sum to 1). Every lobe with a non-zero weight in the
// mixture keeps a probability of at least 1% of its weight, so no direction it reflects is unsampled.
struct Lobes {
    float metal;    // conductor: mirror (smooth) or GGX
    float glass;    // dielectric transmission: smooth (delta) or rough (Walter 2007)
    float coat;     // dielectric specular layer: delta (smooth) or GGX
    float diffuse;  // Lambert under the coat
    bool is_delta;  // metal, glass and coat are delta lobes (roughness 0)
    bool glass_delta;  // the glass lobe is a delta lobe: roughness 0, or ior 1 (index-matched: light goes
                       // straight through, which no microfacet lobe can represent; pbrt-v4 does the same)
};

Lobes material_lobes(Material m, vec3 wo) {
    Lobes l = Lobes(0.0, 0.0, 0.0, 1.0, false, false);
#ifdef BSDF_HAS_LOBES
    float metallic = m.params.x;
    float w_glass = (1.0 - metallic) * mat_transmission(m);
    float w_base = (1.0 - metallic) * (1.0 - mat_transmission(m));
    float c = clamp(wo.z, 0.0, 1.0);
    float s_f = coat_g(m, c);
    l.metal = metallic * max(luminance(schlick(m.base_color.rgb, c)), 0.01);
    l.glass = w_glass;
    l.coat = w_base * s_f;
    l.diffuse = w_base * (1.0 - s_f) * luminance(m.base_color.rgb);
    float sum = l.metal + l.glass + l.coat + l.diffuse;
    if (sum > 0.0) {
        l.metal /= sum;
        l.glass /= sum;
        l.coat /= sum;
        l.diffuse /= sum;
    } else {
        l = Lobes(0.0, 0.0, 0.0, 1.0, false, false);  // a black material: nothing to sample, weight 0
    }
    l.is_delta = mat_smooth(m);
    l.glass_delta = glass_is_delta(m);
#endif
    return l;
}

// Probability of drawing a delta lobe, and of a non-delta one.
float lobes_delta(Lobes l) { return (l.is_delta ? l.metal + l.coat : 0.0) + (l.glass_delta ? l.glass : 0.0); }
float lobes_nondelta(Lobes l) { return 1.0 - lobes_delta(l); }
// The material transmits through a non-delta lobe (so light below the surface can be sampled).
bool lobes_rough_transmission(Lobes l) { return !l.glass_delta && l.glass > 0.0; }

vec3 bsdf_eval(Material m, vec3 wo, vec3 wi, bool entering) {
#ifndef BSDF_HAS_LOBES
    return lambert_eval(m.base_color.rgb, wo, wi);
#else
    float metallic = m.params.x;
    float w_base = (1.0 - metallic) * (1.0 - mat_transmission(m));
    vec3 f = vec3(0.0);
    float s = coat_weight(m);
    if (w_base > 0.0 && wo.z > 0.0 && wi.z > 0.0) {
        float base = s > 0.0 ? coat_base_weight(m, wo, wi) : 1.0;
        f += w_base * base * lambert_eval(m.base_color.rgb, wo, wi);
#ifdef FEATURE_MICROFACET
        if (s > 0.0 && !mat_smooth(m)) {
            f += (w_base * s) * ggx_eval(coat_f0(m), mat_alpha(m), wo, wi);
        }
#endif
    }
#ifdef FEATURE_MICROFACET
    if (metallic > 0.0 && !mat_smooth(m)) {
        f += metallic * ggx_eval(m.base_color.rgb, mat_alpha(m), wo, wi);
    }
#endif
#ifdef FEATURE_ROUGH_GLASS
    float w_glass = (1.0 - metallic) * mat_transmission(m);
    if (w_glass > 0.0 && !glass_is_delta(m)) {
        f += w_glass * rough_dielectric_eval(m.base_color.rgb, mat_alpha(m), glass_eta(m, entering), glass_ior(m),
                                             mat_thin(m), wo, wi);
    }
#endif
    return f;
#endif
}

float bsdf_pdf_lobes(Material m, Lobes l, vec3 wo, vec3 wi, bool entering) {
    float p = l.diffuse * lambert_pdf(wo, wi);
#ifdef FEATURE_MICROFACET
    if (l.metal > 0.0 && !l.is_delta) {
        p += l.metal * ggx_pdf(mat_alpha(m), wo, wi);
    }
    if (l.coat > 0.0 && !l.is_delta) {
        p += l.coat * ggx_pdf(mat_alpha(m), wo, wi);
    }
#endif
#ifdef FEATURE_ROUGH_GLASS
    if (l.glass > 0.0 && !l.glass_delta) {
        p += l.glass * rough_dielectric_pdf(mat_alpha(m), glass_eta(m, entering), glass_ior(m), mat_thin(m), wo, wi);
    }
#endif
    return p;
}

float bsdf_pdf(Material m, vec3 wo, vec3 wi, bool entering) {
    return bsdf_pdf_lobes(m, material_lobes(m, wo), wo, wi, entering);
}

// u.x picks the lobe (and, rescaled, the reflect/refract choice of the dielectrics); u.yz samples it.
vec3 bsdf_sample(Material m, vec3 wo, vec3 u, bool entering, out vec3 wi, out float pdf, out bool delta) {
    delta = false;
#ifndef BSDF_HAS_LOBES
    return lambert_sample(m.base_color.rgb, wo, u.yz, wi, pdf);
#else
    Lobes l = material_lobes(m, wo);
    wi = vec3(0.0);
    pdf = 0.0;
    float metallic = m.params.x;
    float w_base = (1.0 - metallic) * (1.0 - mat_transmission(m));
    float c0 = l.metal, c1 = c0 + l.glass, c2 = c1 + l.coat;
    // ---- Delta lobes: the weight f / p_lobe directly ----
#ifdef FEATURE_SPECULAR
    if ((l.is_delta && (u.x < c0 || (u.x >= c1 && u.x < c2))) || (l.glass_delta && u.x >= c0 && u.x < c1)) {
        delta = true;
        if (u.x < c0) {
            pdf = l.metal;
            return mirror_sample(m.base_color.rgb, wo, wi) * (metallic / l.metal);
        }
        if (u.x < c1) {
            pdf = l.glass;
            float w_glass = (1.0 - metallic) * mat_transmission(m);
            float u_choice = (u.x - c0) / l.glass;
            return dielectric_sample(m.base_color.rgb, glass_ior(m), mat_thin(m), entering, wo, u_choice, wi)
                 * (w_glass / l.glass);
        }
        pdf = l.coat;
        wi = vec3(-wo.x, -wo.y, wo.z);
        return (w_base * coat_weight(m) / l.coat) * schlick(coat_f0(m), wo.z);
    }
#endif
    // ---- Non-delta lobes: propose a direction, weigh by f_total / pdf_total ----
    bool proposed = false;
#ifdef FEATURE_ROUGH_GLASS
    if (!l.glass_delta && u.x >= c0 && u.x < c1) {
        float u_choice = (u.x - c0) / l.glass;
        proposed = rough_dielectric_sample(mat_alpha(m), glass_eta(m, entering), glass_ior(m), mat_thin(m), wo, u.yz,
                                           u_choice, wi);
        if (!proposed) {
            return vec3(0.0);
        }
    }
#endif
#ifdef FEATURE_MICROFACET
    if (!proposed && !l.is_delta && (u.x < c0 || (u.x >= c1 && u.x < c2))) {
        float p_lobe;
        ggx_sample(u.x < c0 ? m.base_color.rgb : coat_f0(m), mat_alpha(m), wo, u.yz, wi, p_lobe);
        if (!(p_lobe > 0.0)) {
            return vec3(0.0);
        }
        proposed = true;
    }
#endif
    if (!proposed) {
        float p_lobe;
        lambert_sample(m.base_color.rgb, wo, u.yz, wi, p_lobe);
    }
    pdf = bsdf_pdf_lobes(m, l, wo, wi, entering);
    return pdf > 0.0 ? bsdf_eval(m, wo, wi, entering) / pdf : vec3(0.0);
#endif
}

#endif
