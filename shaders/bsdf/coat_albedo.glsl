// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: the GGX coat's directional albedo E(mu, roughness, F0) = F0 (A - B) + B, and its cosine-weighted
// average, read from the host-computed tables (src/bsdf_tables/: layout and derivation), bilinear in
// (roughness, mu). Used to weigh the diffuse base under the coat so that energy is conserved.
#ifndef BSDF_COAT_ALBEDO_GLSL
#define BSDF_COAT_ALBEDO_GLSL
#include "common/bindings.glsl"

#define COAT_ROUGHNESS_NODES 32
#define COAT_MU_NODES 32
#define COAT_TABLE_B (COAT_ROUGHNESS_NODES * COAT_MU_NODES)
#define COAT_TABLE_AVG (2 * COAT_ROUGHNESS_NODES * COAT_MU_NODES)

#ifdef FEATURE_COAT
// (A, B) at (mu, roughness), both clamped to [0, 1].
vec2 coat_albedo_ab(float mu, float roughness) {
    float x = clamp(mu, 0.0, 1.0) * float(COAT_MU_NODES - 1);
    float y = clamp(roughness, 0.0, 1.0) * float(COAT_ROUGHNESS_NODES - 1);
    int x0 = min(int(x), COAT_MU_NODES - 2), y0 = min(int(y), COAT_ROUGHNESS_NODES - 2);
    float fx = x - float(x0), fy = y - float(y0);
    int i00 = y0 * COAT_MU_NODES + x0;
    int i10 = i00 + COAT_MU_NODES;
    vec2 v00 = vec2(coat_albedo(i00), coat_albedo(COAT_TABLE_B + i00));
    vec2 v01 = vec2(coat_albedo(i00 + 1), coat_albedo(COAT_TABLE_B + i00 + 1));
    vec2 v10 = vec2(coat_albedo(i10), coat_albedo(COAT_TABLE_B + i10));
    vec2 v11 = vec2(coat_albedo(i10 + 1), coat_albedo(COAT_TABLE_B + i10 + 1));
    return mix(mix(v00, v01, fx), mix(v10, v11, fx), fy);
}

// (A_avg, B_avg) at roughness, linear in roughness: the exact cosine-weighted averages of the
// interpolant in mu (so the diffuse weights integrate to what the coat leaves).
vec2 coat_albedo_avg_ab(float roughness) {
    float y = clamp(roughness, 0.0, 1.0) * float(COAT_ROUGHNESS_NODES - 1);
    int y0 = min(int(y), COAT_ROUGHNESS_NODES - 2);
    float fy = y - float(y0);
    vec2 v0 = vec2(coat_albedo(COAT_TABLE_AVG + y0), coat_albedo(COAT_TABLE_AVG + COAT_ROUGHNESS_NODES + y0));
    vec2 v1 = vec2(coat_albedo(COAT_TABLE_AVG + y0 + 1), coat_albedo(COAT_TABLE_AVG + COAT_ROUGHNESS_NODES + y0 + 1));
    return mix(v0, v1, fy);
}
#endif

#endif
