//! A host twin of shaders/sampling/rng.glsl (both samplers), for tests that need the exact numbers a
//! sample draws (analytic images at the shader's film positions) and to check the GLSL bit for bit.

pub fn pcg4d(mut v: [u32; 4]) -> [u32; 4] {
    for x in v.iter_mut() {
        *x = x.wrapping_mul(1664525).wrapping_add(1013904223);
    }
    let mix = |v: &mut [u32; 4]| {
        v[0] = v[0].wrapping_add(v[1].wrapping_mul(v[3]));
        v[1] = v[1].wrapping_add(v[2].wrapping_mul(v[0]));
        v[2] = v[2].wrapping_add(v[0].wrapping_mul(v[1]));
        v[3] = v[3].wrapping_add(v[1].wrapping_mul(v[2]));
    };
    mix(&mut v);
    for x in v.iter_mut() {
        *x ^= *x >> 16;
    }
    mix(&mut v);
    v
}

fn unit(bits: u32) -> f32 {
    (bits >> 8) as f32 * (1.0 / 16777216.0)
}

fn owen_scramble(v: u32, seed: u32) -> u32 {
    let mut v = v.reverse_bits();
    v ^= v.wrapping_mul(0x3d20adea);
    v = v.wrapping_add(seed);
    v = v.wrapping_mul((seed >> 16) | 1);
    v ^= v.wrapping_mul(0x05526c56);
    v ^= v.wrapping_mul(0x53a22864);
    v.reverse_bits()
}

/// Sobol' dimension 1 by its generator matrix (v_1 = 2^31, v_(k+1) = v_k ^ (v_k >> 1)): a second
/// derivation, not the GLSL's superset-parity transform.
fn sobol_dim1(mut i: u32) -> u32 {
    let (mut r, mut v) = (0u32, 1u32 << 31);
    while i != 0 {
        if i & 1 != 0 {
            r ^= v;
        }
        i >>= 1;
        v ^= v >> 1;
    }
    r
}

/// The 2D draw number `draw` of sample `sample` of `pixel` (rng_next2), for either sampler. For the
/// independent sampler `draw` counts 1D numbers (a 2D draw takes two).
pub fn next2(sobol: bool, pixel: u32, sample: u32, draw: u32, seed: u32) -> (f32, f32) {
    if sobol {
        let h = pcg4d([pixel, draw, seed, 0x9e3779b9]);
        let i = owen_scramble(sample, h[0]);
        (unit(owen_scramble(i.reverse_bits(), h[1])), unit(owen_scramble(sobol_dim1(i), h[2])))
    } else {
        (unit(pcg4d([pixel, sample, draw, seed])[0]), unit(pcg4d([pixel, sample, draw + 1, seed])[0]))
    }
}

/// The 1D draw number `draw` (rng_next).
pub fn next1(sobol: bool, pixel: u32, sample: u32, draw: u32, seed: u32) -> f32 {
    if sobol {
        let h = pcg4d([pixel, draw, seed, 0x9e3779b9]);
        unit(owen_scramble(owen_scramble(sample, h[0]).reverse_bits(), h[1]))
    } else {
        unit(pcg4d([pixel, sample, draw, seed])[0])
    }
}
