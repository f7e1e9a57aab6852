// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: many-light selection by a light BVH (Conty Estevez & Kulla 2018; pbrt-v4's BVHLightSampler),
// compiled in with --light-sampler bvh (LIGHT_SAMPLER_BVH). Built on the host (src/light_bvh.rs, which
// documents the LightBounds of each emitter kind and the build); here the descent.
//
// From the root, each interior node's two children are weighed by their LightBounds importance at the
// shading point (p, n) (pbrt-v4's LightBounds::Importance: power x the most favourable cosine at the
// emitter / clamped squared distance x the most favourable cosine at the receiver), one is chosen with
// probability proportional to it and u is rescaled for the next choice; the selection pmf is the
// product of the choices. light_bvh_pmf re-walks an emitter's bit trail (bit d: the child taken at
// depth d) with the same arithmetic, so the two pmfs agree exactly.
//
// Nodes: four RGBA32UI texels (struct GpuLightBvhNode in src/gpu_types.rs): bounds min + phi, bounds
// max + cos theta_o, cone axis + cos theta_e, (second child or emitter slot, flags). Child 0 of an
// interior node is the next node. Loops are bounded by LIGHT_BVH_MAX_DEPTH (the host keeps the tree
// within it: the bit trail is one uint).
#ifndef LIGHTS_LIGHT_BVH_GLSL
#define LIGHTS_LIGHT_BVH_GLSL
#include "common/bindings.glsl"
#include "sampling/warp.glsl"

#define LIGHT_BVH_MAX_DEPTH 32u
#define LIGHT_BVH_LEAF 1u
#define LIGHT_BVH_TWO_SIDED 2u

TEXELS_RGBA32UI(BINDING_LIGHT_BVH_NODES) light_bvh_texels;
#ifdef USE_MIS
// Bit trail of each emissive triangle (BVH order; unused for other triangles).
TEXELS_R32UI(BINDING_TRI_LIGHT_TRAIL) tri_light_trail_texels;
uint tri_light_trail(uint tri) { return texel_load(tri_light_trail_texels, tri).x; }
#endif

struct LightBvhNode {
    vec4 min_phi;
    vec4 max_cos_o;
    vec4 w_cos_e;
    uint child;
    uint flags;
};

LightBvhNode light_bvh_node(uint i) {
    LightBvhNode n;
    n.min_phi = uintBitsToFloat(texel_load(light_bvh_texels, 4u * i));
    n.max_cos_o = uintBitsToFloat(texel_load(light_bvh_texels, 4u * i + 1u));
    n.w_cos_e = uintBitsToFloat(texel_load(light_bvh_texels, 4u * i + 2u));
    uvec4 t = texel_load(light_bvh_texels, 4u * i + 3u);
    n.child = t.x;
    n.flags = t.y;
    return n;
}

float light_bvh_safe_sqrt(float x) { return sqrt(max(x, 0.0)); }
// cos(a - b), 1 where a < b; sin(a - b), 0 where a < b (pbrt-v4's cosSubClamped / sinSubClamped).
float light_bvh_cos_sub(float sin_a, float cos_a, float sin_b, float cos_b) {
    return cos_a > cos_b ? 1.0 : cos_a * cos_b + sin_a * sin_b;
}
float light_bvh_sin_sub(float sin_a, float cos_a, float sin_b, float cos_b) {
    return cos_a > cos_b ? 0.0 : sin_a * cos_b - cos_a * sin_b;
}

// pbrt-v4's LightBounds::Importance; the same operations as LightBounds::importance in src/light_bvh.rs.
float light_bvh_importance(LightBvhNode b, vec3 p, vec3 n) {
    vec3 bmin = b.min_phi.xyz;
    vec3 bmax = b.max_cos_o.xyz;
    vec3 pc = 0.5 * (bmin + bmax);
    vec3 d = p - pc;
    float d2 = dot(d, d);
    vec3 diag = bmax - bmin;
    d2 = max(d2, 0.5 * sqrt(dot(diag, diag)));

    vec3 wi = d * (1.0 / sqrt(dot(d, d)));
    float cos_w = dot(b.w_cos_e.xyz, wi);
    if ((b.flags & LIGHT_BVH_TWO_SIDED) != 0u) {
        cos_w = abs(cos_w);
    }
    float sin_w = light_bvh_safe_sqrt(1.0 - cos_w * cos_w);

    float radius2 = 0.25 * dot(diag, diag);
    float dist2 = dot(d, d);
    float cos_b = dist2 < radius2 ? -1.0 : light_bvh_safe_sqrt(1.0 - radius2 / dist2);
    float sin_b = light_bvh_safe_sqrt(1.0 - cos_b * cos_b);

    float cos_o = b.max_cos_o.w;
    float sin_o = light_bvh_safe_sqrt(1.0 - cos_o * cos_o);
    float cos_x = light_bvh_cos_sub(sin_w, cos_w, sin_o, cos_o);
    float sin_x = light_bvh_sin_sub(sin_w, cos_w, sin_o, cos_o);
    float cos_p = light_bvh_cos_sub(sin_x, cos_x, sin_b, cos_b);
    if (cos_p <= b.w_cos_e.w) {
        return 0.0;
    }
    float importance = b.min_phi.w * cos_p / d2;
    if (n != vec3(0.0)) {
        float cos_i = abs(dot(wi, n));
        float sin_i = light_bvh_safe_sqrt(1.0 - cos_i * cos_i);
        importance *= light_bvh_cos_sub(sin_i, cos_i, sin_b, cos_b);
    }
    return importance > 0.0 ? importance : 0.0;  // also 0 for NaN (p at the box centre)
}

// Infinite lights (directional) are outside the tree (LIGHT_BVH_INFINITE_COUNT of them, their emitter
// slots in LIGHT_BVH_INFINITE_SLOTS): as pbrt-v4's BVHLightSampler, each is chosen with probability
// 1 / (k + 1) and the tree with 1 / (k + 1), or each with 1 / k without a tree (LIGHT_BVH_HAS_TREE 0).
#ifdef LIGHT_BVH_INFINITE_COUNT
const uint light_bvh_infinite_slots[LIGHT_BVH_INFINITE_COUNT] = uint[](LIGHT_BVH_INFINITE_SLOTS);
#define LIGHT_BVH_TREE_PROBABILITY (float(LIGHT_BVH_HAS_TREE) / float(LIGHT_BVH_INFINITE_COUNT + LIGHT_BVH_HAS_TREE))
#else
#define LIGHT_BVH_TREE_PROBABILITY 1.0
#endif

// Choose an emitter slot for shading point p with normal n (zero: none) from one uniform number u,
// rescaled on return to where it fell in the chosen slot's share (reuse_choice). Returns false (pmf 0)
// where no emitter can reach p.
bool light_bvh_select(vec3 p, vec3 n, inout float u, out uint slot, out float pmf) {
    uint node = 0u;
    pmf = 1.0;
    slot = 0u;
#ifdef LIGHT_BVH_INFINITE_COUNT
    float p_infinite = 1.0 - LIGHT_BVH_TREE_PROBABILITY;
    if (u < p_infinite) {
        uint i = min(uint(u / p_infinite * float(LIGHT_BVH_INFINITE_COUNT)), LIGHT_BVH_INFINITE_COUNT - 1u);
        pmf = p_infinite / float(LIGHT_BVH_INFINITE_COUNT);  // each infinite light's share
        u = reuse_choice(u, float(i) * pmf, pmf);
        slot = light_bvh_infinite_slots[i];
        return true;
    }
    u = reuse_choice(u, p_infinite, LIGHT_BVH_TREE_PROBABILITY);
    pmf = LIGHT_BVH_TREE_PROBABILITY;
#endif
    // The chosen child's node is carried into the next iteration (its texels were read to weigh it):
    // two node reads per level instead of three.
    LightBvhNode nd = light_bvh_node(node);
    for (uint depth = 0u; depth <= LIGHT_BVH_MAX_DEPTH; ++depth) {
        if ((nd.flags & LIGHT_BVH_LEAF) != 0u) {
            slot = nd.child;
            // A lone root leaf is taken only where it can contribute (pbrt-v4).
            return node > 0u || light_bvh_importance(nd, p, n) > 0.0;
        }
        LightBvhNode n0 = light_bvh_node(node + 1u), n1 = light_bvh_node(nd.child);
        float c0 = light_bvh_importance(n0, p, n);
        float c1 = light_bvh_importance(n1, p, n);
        float total = c0 + c1;
        if (!(total > 0.0)) {
            break;
        }
        float p0 = c0 / total;
        if (u < p0) {
            u = reuse_choice(u, 0.0, p0);
            pmf *= p0;
            node = node + 1u;
            nd = n0;
        } else {
            u = reuse_choice(u, p0, 1.0 - p0);
            pmf *= c1 / total;
            node = nd.child;
            nd = n1;
        }
    }
    pmf = 0.0;
    return false;
}

// The probability that light_bvh_select picks the emitter with bit trail `trail` at (p, n)
// (pbrt-v4's BVHLightSampler::PMF).
float light_bvh_pmf(vec3 p, vec3 n, uint trail) {
    uint node = 0u;
    float pmf = LIGHT_BVH_TREE_PROBABILITY;
    LightBvhNode nd = light_bvh_node(node);  // carried as in light_bvh_select
    for (uint depth = 0u; depth <= LIGHT_BVH_MAX_DEPTH; ++depth) {
        if ((nd.flags & LIGHT_BVH_LEAF) != 0u) {
            return pmf;
        }
        LightBvhNode n0 = light_bvh_node(node + 1u), n1 = light_bvh_node(nd.child);
        float c0 = light_bvh_importance(n0, p, n);
        float c1 = light_bvh_importance(n1, p, n);
        float total = c0 + c1;
        if (!(total > 0.0)) {
            return 0.0;
        }
        if ((trail & 1u) == 0u) {
            pmf *= c0 / total;
            node = node + 1u;
            nd = n0;
        } else {
            pmf *= c1 / total;
            node = nd.child;
            nd = n1;
        }
        trail >>= 1u;
    }
    return 0.0;
}

#endif
