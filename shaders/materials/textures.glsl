// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: texture lookup (glTF samplers: repeat / clamp / mirrored repeat, bilinear or nearest, sRGB
// decoding of colour textures, KHR_texture_transform) and the material at a surface point.
// Texels are decoded to linear before filtering, as GPUs do for sRGB formats.
#ifndef MATERIALS_TEXTURES_GLSL
#define MATERIALS_TEXTURES_GLSL
#include "common/bindings.glsl"
#include "scene/surface.glsl"

#ifdef FEATURE_TEXTURES
vec3 srgb_to_linear(vec3 c) {
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), greaterThan(c, vec3(0.04045)));
}

// Wrap an integer texel coordinate into [0, n) by glTF's mode: 0 repeat, 1 clamp, 2 mirrored repeat.
int wrap_texel(int i, int n, uint mode) {
    if (mode == 1u) {
        return clamp(i, 0, n - 1);
    }
    if (mode == 2u) {
        int p = 2 * n;
        int m = ((i % p) + p) % p;
        return m < n ? m : p - 1 - m;
    }
    return ((i % n) + n) % n;
}

vec4 fetch_texel(uvec4 t, int x, int y) {
    int w = int(t.x), h = int(t.y);
    x = wrap_texel(x, w, (t.w >> 1) & 3u);
    y = wrap_texel(y, h, (t.w >> 3) & 3u);
    vec4 c = unpackUnorm4x8(texture_texel(t.z + uint(y * w + x)));
    if ((t.w & 1u) != 0u) {
        c.rgb = srgb_to_linear(c.rgb);
    }
    return c;
}

// uv (0, 0) is the image's top-left corner; texel centres at half-integers.
vec4 sample_texture(uint index, vec2 uv) {
    uvec4 t = texture_info(index);
    vec2 p = uv * vec2(t.xy);
    if ((t.w & 32u) != 0u) {
        return fetch_texel(t, int(floor(p.x)), int(floor(p.y)));
    }
    p -= 0.5;
    vec2 f = fract(p);
    int x = int(floor(p.x)), y = int(floor(p.y));
    return mix(mix(fetch_texel(t, x, y), fetch_texel(t, x + 1, y), f.x),
               mix(fetch_texel(t, x, y + 1), fetch_texel(t, x + 1, y + 1), f.x), f.y);
}
#endif

#ifdef FEATURE_TEXTURES
// Look up texture slot k (0 baseColor, 1 metallicRoughness, 2 emissive) of material m at uv; vec4(1)
// when the slot is empty.
vec4 material_texture(Material m, uint k, vec2 uv) {
    uint t = floatBitsToUint(m.tex[k]);
    if (t == INVALID_INDEX) {
        return vec4(1.0);
    }
    vec3 uv1 = vec3(uv, 1.0);
    return sample_texture(t, vec2(dot(m.tex_xform[2u * k].xyz, uv1), dot(m.tex_xform[2u * k + 1u].xyz, uv1)));
}
#endif

// Emitted radiance of material `index` at texture coordinate uv (front side).
vec3 material_emission(uint index, vec2 uv) {
    Material m = material_load(index);
#ifdef FEATURE_TEXTURES
    return m.emission.rgb * material_texture(m, 2u, uv).rgb;
#else
    return m.emission.rgb;
#endif
}

// Radiance emitted towards wo: emitters radiate from their front face only.
vec3 surface_emission(SurfaceInteraction si) {
#ifdef FEATURE_TEXTURES
    vec2 uv = si.uv;
#else
    vec2 uv = vec2(0.0);
#endif
    return si.front ? material_emission(si.material, uv) : vec3(0.0);
}

// Tangent-space normal mapping (glTF normalTexture, MikkTSpace frame): the shading normal becomes
// T n.x + B n.y + N n.z with n = (2 texel - 1) * (scale, scale, 1) and B = sign * cross(N, T). A
// mapped normal on the far side of the geometric surface, or a missing tangent, keeps the
// interpolated normal.
void apply_normal_map(inout SurfaceInteraction si, Material m) {
#if defined(FEATURE_NORMAL_MAP) && defined(FEATURE_TEXTURES)
    if (floatBitsToUint(m.tex.w) == INVALID_INDEX) {
        return;
    }
    float side = si.front ? 1.0 : -1.0;  // ns/ng were flipped for back faces: work on the front frame
    vec3 n = si.ns * side;
    vec3 t = si.tangent.xyz - n * dot(n, si.tangent.xyz);
    if (dot(t, t) < 1e-12) {
        return;
    }
    t = normalize(t);
    vec3 b = si.tangent.w * cross(n, t);
    vec3 c = material_texture(m, 3u, si.uv).rgb * 2.0 - 1.0;
    c.xy *= m.volume.w;
    vec3 mapped = normalize(c.x * t + c.y * b + c.z * n) * side;
    if (dot(mapped, si.ng) > 0.0) {
        si.ns = mapped;
    }
#endif
}

// The material at the surface point: the material's factors times its textures (glTF: baseColor
// times baseColorTexture; metallic times the blue channel and roughness times the green channel of
// metallicRoughnessTexture).
Material resolve_material(SurfaceInteraction si) {
    Material m = material_load(si.material);
#ifdef FEATURE_TEXTURES
    m.base_color *= material_texture(m, 0u, si.uv);
    vec4 mr = material_texture(m, 1u, si.uv);
    m.params.x *= mr.b;
    m.params.y *= mr.g;
#endif
    return m;
}

#endif
