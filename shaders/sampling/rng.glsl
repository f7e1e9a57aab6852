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
#ifdef RNG_DRAW_AHEAD
    uint ahead;       // the draw number of a0 (rng_draw_ahead)
    vec2 a0, a1, a2;  // draws ahead, ahead + 1, ahead + 2
#if RNG_DRAW_AHEAD > 3
    vec2 a3;          // and ahead + 3
#endif
#endif
};

Rng rng_init(uint pixel, uint sample_index, uint seed) {
    Rng rng;
    rng.key = uvec4(pixel, sample_index, 0u, seed);
#ifdef RNG_DRAW_AHEAD
    rng.ahead = 0u;
    rng.a0 = rng.a1 = rng.a2 = vec2(0.0);
#if RNG_DRAW_AHEAD > 3
    rng.a3 = vec2(0.0);
#endif
#endif
    return rng;
}

// 32 uniform bits (for choices among more than 2^24 items): always the hash, in both samplers.
uint rng_next_uint(inout Rng rng) {
    uint h = pcg4d(rng.key).x;
    rng.key.z += 1u;
    return h;
}

#ifdef SAMPLER_SOBOL
// Padded Owen-scrambled Sobol' (Burley, "Practical Hash-based Owen Scrambling", JCGT 9(4), 2020;
// pbrt-v4's PaddedSobolSampler with FastOwenScrambler): every draw (1D or 2D) is its own low-discrepancy
// sequence over the pixel's sample indices, the first one or two Sobol' dimensions, decorrelated from
// the other draws by a per-draw shuffle of the sample index and per-draw Owen scrambling, both keyed by
// a hash of (pixel, draw number, seed). Unbiased (each value is uniform and the draws are independent in
// distribution); stratified over the samples of a pixel: any aligned block of 2^m samples of a 2D draw
// is a (0,m,2)-net. Branch-free: the second Sobol' dimension (Pascal matrix mod 2) is a superset-parity
// transform of the index bits, 5 shift-mask-xor steps.

// Owen scrambling of a 32-digit binary fraction v (digit 1 = the top bit): digit k is flipped by a hash
// of digits 1..k-1. owen_hash works on the digits in reverse (bit-reversed) order, where a carry or
// a product only moves information from low bits to high ones, i.e. from earlier digits to later:
// owen_scramble(v) = bitfieldReverse(owen_hash(bitfieldReverse(v))).
uint owen_hash(uint v, uint seed) {
    v ^= v * 0x3d20adeau;
    v += seed;
    v *= (seed >> 16) | 1u;
    v ^= v * 0x05526c56u;
    v ^= v * 0x53a22864u;
    return v;
}

// Sobol' dimension 1 of index i, with its digits in reverse order (bit k = digit k + 1): digit j is the
// parity of the index bits k with k a bit-superset of j (Lucas: the Pascal matrix mod 2).
uint sobol_dim1_reversed(uint i) {
    i ^= (i >> 1u) & 0x55555555u;
    i ^= (i >> 2u) & 0x33333333u;
    i ^= (i >> 4u) & 0x0f0f0f0fu;
    i ^= (i >> 8u) & 0x00ff00ffu;
    i ^= (i >> 16u) & 0x0000ffffu;
    return i;
}

// The seeds of draw `draw` of a pixel's samples: index shuffle, then one Owen seed per coordinate.
uvec4 sobol_seeds(uint pixel, uint draw, uint seed) { return pcg4d(uvec4(pixel, draw, seed, 0x9e3779b9u)); }

uvec4 sobol_draw_seeds(inout Rng rng) {
    uvec4 h = sobol_seeds(rng.key.x, rng.key.z, rng.key.w);
    rng.key.z += 1u;
    return h;
}

// Nested uniform shuffle of the sample index (bit k flipped by a hash of the bits above it, i.e. the
// index's bits Owen-scrambled as digits from the top): aligned blocks of 2^m indices map onto aligned
// blocks of 2^m indices, so stratification survives the shuffle.
uint sobol_index(uint sample_index, uint seed) {
    return bitfieldReverse(owen_hash(bitfieldReverse(sample_index), seed));
}

// Sobol' dimension 0 of index i is bitfieldReverse(i) (van der Corput); Owen-scrambled it is
// bitfieldReverse(owen_hash(i)), and dimension 1 likewise from sobol_dim1_reversed(i).
// A 2D draw of sample `sample_index` with the draw's seeds h; a 1D draw is its first coordinate.
vec2 sobol_draw2(uint sample_index, uvec4 h) {
    uint i = sobol_index(sample_index, h.x);
    uvec2 v = bitfieldReverse(uvec2(owen_hash(i, h.y), owen_hash(sobol_dim1_reversed(i), h.z)));
    return vec2(v >> 8u) * (1.0 / 16777216.0);
}

// The next draw computed here and now, also under RNG_DRAW_AHEAD (a sample's first draw).
vec2 rng_next2_now(inout Rng rng) {
    return sobol_draw2(rng.key.y, sobol_draw_seeds(rng));
}

#ifdef RNG_DRAW_AHEAD
// Draw-ahead: a draw is a pure function of (pixel, sample, draw number, seed), so the draws a path
// segment will take can be computed before its traversal, where their hash chains (pcg4d ten
// multiplies deep, then two Owen scramblings four each) overlap with it, instead of heading the chains
// that lead to the next rays. rng_draw_ahead computes the next RNG_DRAW_AHEAD draws (3 or 4), and the
// draws that follow are selected from them: the same numbers, to the bit, as computed on the spot. The
// kernel defines RNG_DRAW_AHEAD only where a segment takes no more draws than that (pathtrace.comp).
void rng_draw_ahead(inout Rng rng) {
    rng.ahead = rng.key.z;
    rng.a0 = sobol_draw2(rng.key.y, sobol_seeds(rng.key.x, rng.key.z, rng.key.w));
    rng.a1 = sobol_draw2(rng.key.y, sobol_seeds(rng.key.x, rng.key.z + 1u, rng.key.w));
    rng.a2 = sobol_draw2(rng.key.y, sobol_seeds(rng.key.x, rng.key.z + 2u, rng.key.w));
#if RNG_DRAW_AHEAD > 3
    rng.a3 = sobol_draw2(rng.key.y, sobol_seeds(rng.key.x, rng.key.z + 3u, rng.key.w));
#endif
}

vec2 rng_next2(inout Rng rng) {
    uint k = rng.key.z - rng.ahead;
    rng.key.z += 1u;
#if RNG_DRAW_AHEAD > 3
    return k == 0u ? rng.a0 : (k == 1u ? rng.a1 : (k == 2u ? rng.a2 : rng.a3));
#else
    return k == 0u ? rng.a0 : (k == 1u ? rng.a1 : rng.a2);
#endif
}
#else
vec2 rng_next2(inout Rng rng) { return rng_next2_now(rng); }
#endif

float rng_next(inout Rng rng) { return rng_next2(rng).x; }
#else
// Independent samples. Uniform in [0, 1): the top 24 bits of the hash, so 1.0 is never returned.
float rng_next(inout Rng rng) {
    uint h = pcg4d(rng.key).x;
    rng.key.z += 1u;
    return float(h >> 8) * (1.0 / 16777216.0);
}

vec2 rng_next2(inout Rng rng) {
    float a = rng_next(rng);
    float b = rng_next(rng);
    return vec2(a, b);
}

vec2 rng_next2_now(inout Rng rng) { return rng_next2(rng); }
#endif

#endif
