// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: counter-based random numbers keyed by (pixel, sample index, dimension, seed).
//
// There is no sequential state: the u-th number a sample draws is a pure function of its key, so any
// sample range of any pixel renders on its own and identically (shards, progressive chunks, re-runs).
// Hash: pcg4d, Jarzynski & Olano, "Hash Functions for GPU Rendering", JCGT 9(3), 2020.
#ifndef SAMPLING_RNG_GLSL
#define SAMPLING_RNG_GLSL

uvec4 pcg4d(uvec4 v) {
    v = v * 1664525u + 1013904223u;
    v.x += v.y * v.w;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v.w += v.y * v.z;
    v ^= v >> 16u;
    v.x += v.y * v.w;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v.w += v.y * v.z;
    return v;
}

struct Rng {
    uvec4 key;  // (pixel index, sample index, next dimension, seed)
};

Rng rng_init(uint pixel, uint sample_index, uint seed) {
    return Rng(uvec4(pixel, sample_index, 0u, seed));
}

// Uniform in [0, 1): the top 24 bits of the hash, so 1.0 is never returned.
float rng_next(inout Rng rng) {
    uint h = pcg4d(rng.key).x;
    rng.key.z += 1u;
    return float(h >> 8) * (1.0 / 16777216.0);
}

// 32 uniform bits (for choices among more than 2^24 items).
uint rng_next_uint(inout Rng rng) {
    uint h = pcg4d(rng.key).x;
    rng.key.z += 1u;
    return h;
}

vec2 rng_next2(inout Rng rng) {
    float a = rng_next(rng);
    float b = rng_next(rng);
    return vec2(a, b);
}

#endif
