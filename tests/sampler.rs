//! The megakernel's random numbers, run from the GLSL itself (shaders/tests/sampler.comp, which makes
//! the draws a path makes: 2D, 1D, 2D, 1D, then a 2D draw after `skip` more):
//! - **Sobol' stratification** (a structural property, exact): for every pixel tried, the 2^m samples of
//!   an aligned block form a (0,m,2)-net in each 2D draw (every elementary interval of area 2^-m,
//!   2^a x 2^(m-a) cells for a = 0..m, holds exactly one point) and fill the 2^m strata of each 1D draw
//!   once. Blocks 0..256, 256..512 and 48..64 (a shard or progressive chunk), draws up to 40 deep.
//!   Independent numbers fail it (checked too, so the property is not vacuous).
//! - **Uniformity and independence, both samplers** (Pearson chi-square, 2^18 samples = 4096 pixels x
//!   64): each coordinate's marginal in 256 cells; the joint of pairs of coordinates from different
//!   draws of one sample (16 x 16 cells), of the same draw in neighbouring pixels and under two seeds.
//!   A wrong scramble, a draw counter that repeats, or a seed that does not reach the hash shows up as a
//!   concentrated joint histogram. (Stratification makes Sobol's counts more even than multinomial, so
//!   its statistics are smaller than chi-square: the test only rejects real departures.)
//!   alpha = 0.01 over all cases with Šidák's correction.

mod common;

use ashlight::integrator::Sampler;
use ashlight::test_kernels::{sampler_draws, SamplerQuery};

const COORDS: [&str; 8] = ["d0.x", "d0.y", "d1", "d2.x", "d2.y", "d3", "d5.x", "d5.y"];

fn query(sampler: Sampler) -> SamplerQuery {
    SamplerQuery { sampler, pixels: 1, first_pixel: 0, spp: 1, first_sample: 0, seed: 0, skip: 0 }
}

/// Cell of x in [0, 1) among 2^bits equal cells (x has 24 bits).
fn cell(x: f32, bits: u32) -> usize {
    assert!((0.0..1.0).contains(&x), "sample {x} outside [0, 1)");
    (x as f64 * (1u64 << bits) as f64) as usize
}

/// Whether `pts` (2^m of them) form a (0,m,2)-net in base 2.
fn is_net(pts: &[(f32, f32)], m: u32) -> bool {
    assert_eq!(pts.len(), 1 << m);
    (0..=m).all(|a| {
        let mut seen = vec![false; 1 << m];
        pts.iter().all(|&(x, y)| {
            let c = (cell(x, a) << (m - a)) | cell(y, m - a);
            !std::mem::replace(&mut seen[c], true)
        })
    })
}

/// Whether the 2^m values fill the 2^m strata of [0, 1) once each.
fn is_stratified(xs: &[f32], m: u32) -> bool {
    let mut seen = vec![false; 1 << m];
    xs.iter().all(|&x| !std::mem::replace(&mut seen[cell(x, m)], true))
}

/// For each pixel of the block, whether every 2D draw is a net and every 1D draw stratified.
fn block_structure(draws: &[[f32; 8]], spp: usize, m: u32) -> Vec<bool> {
    draws
        .chunks_exact(spp)
        .map(|px| {
            let pair = |i: usize, j: usize| px.iter().map(|d| (d[i], d[j])).collect::<Vec<_>>();
            let one = |i: usize| px.iter().map(|d| d[i]).collect::<Vec<_>>();
            is_net(&pair(0, 1), m)
                && is_net(&pair(3, 4), m)
                && is_net(&pair(6, 7), m)
                && is_stratified(&one(2), m)
                && is_stratified(&one(5), m)
        })
        .collect()
}

#[test]
fn sobol_blocks_of_samples_are_nets() {
    let ctx = common::validated_context();
    // (first sample, samples = 2^m, skip, seed)
    for (first_sample, m, skip, seed) in [(0u32, 8u32, 0u32, 0u32), (256, 8, 35, 7), (48, 4, 3, 1), (0, 6, 200, 12345)]
    {
        let spp = 1u32 << m;
        let q = SamplerQuery { pixels: 64, first_pixel: 1000, spp, first_sample, seed, skip, ..query(Sampler::Sobol) };
        let ok = block_structure(&sampler_draws(&ctx, q).unwrap(), spp as usize, m);
        let good = ok.iter().filter(|&&b| b).count();
        eprintln!(
            "sobol samples {first_sample}..{}, skip {skip}, seed {seed}: {good}/64 pixels are nets",
            first_sample + spp
        );
        assert_eq!(
            good,
            64,
            "samples {first_sample}..{} (skip {skip}) are not stratified in every pixel",
            first_sample + spp
        );
        // Independent numbers are not nets (the property is a property of the sampler).
        let ind = block_structure(
            &sampler_draws(&ctx, SamplerQuery { sampler: Sampler::Independent, ..q }).unwrap(),
            spp as usize,
            m,
        );
        assert_eq!(ind.iter().filter(|&&b| b).count(), 0, "independent numbers formed a net");
    }
    common::assert_no_validation_messages(&ctx);
}

/// Chi-square of the joint histogram of (a, b) in 16 x 16 cells.
fn joint_p(a: &[f32], b: &[f32]) -> (f64, f64) {
    let mut obs = vec![0.0; 256];
    for (&x, &y) in a.iter().zip(b) {
        obs[cell(x, 4) * 16 + cell(y, 4)] += 1.0;
    }
    let exp = vec![a.len() as f64 / 256.0; 256];
    let (stat, _, p) = common::chi_square(&obs, &exp);
    (stat, p)
}

#[test]
fn draws_are_uniform_and_independent() {
    let ctx = common::validated_context();
    let (pixels, spp) = (4096u32, 64u32);
    // Cases: 8 marginals + 6 pairs + neighbours + seeds, per sampler.
    let cases = 2 * (8 + 6 + 1 + 1);
    let alpha = 1.0 - (1.0 - 0.01f64).powf(1.0 / cases as f64);
    let mut failures = Vec::new();
    for sampler in [Sampler::Sobol, Sampler::Independent] {
        let name = sampler.name();
        let q = SamplerQuery { pixels, spp, first_pixel: 0, seed: 3, skip: 9, ..query(sampler) };
        let d = sampler_draws(&ctx, q).unwrap();
        let col = |i: usize| d.iter().map(|s| s[i]).collect::<Vec<f32>>();
        let mut check = |what: String, stat: f64, p: f64| {
            eprintln!("{name}: {what}: chi2 {stat:.1}, p {p:.4}");
            if p < alpha {
                failures.push(format!("{name}: {what}: p = {p:.2e} < {alpha:.2e}"));
            }
        };
        for (i, c) in COORDS.iter().enumerate() {
            let mut obs = vec![0.0; 256];
            for x in col(i) {
                obs[cell(x, 8)] += 1.0;
            }
            let (stat, _, p) = common::chi_square(&obs, &vec![d.len() as f64 / 256.0; 256]);
            check(format!("marginal of {c}"), stat, p);
        }
        // Coordinates of different draws of one sample (and the two of one 1D-2D neighbour pair).
        for (i, j) in [(0, 2), (1, 3), (2, 5), (0, 6), (5, 7), (3, 6)] {
            let (stat, p) = joint_p(&col(i), &col(j));
            check(format!("joint of {} and {}", COORDS[i], COORDS[j]), stat, p);
        }
        // The same draw in neighbouring pixels (same sample index).
        let x = col(0);
        let (a, b): (Vec<f32>, Vec<f32>) = (0..pixels as usize - 1)
            .flat_map(|p| (0..spp as usize).map(move |s| (p, s)))
            .map(|(p, s)| (x[p * spp as usize + s], x[(p + 1) * spp as usize + s]))
            .unzip();
        let (stat, p) = joint_p(&a, &b);
        check("d0.x in pixels p and p + 1".into(), stat, p);
        // The same draw under another seed.
        let other = sampler_draws(&ctx, SamplerQuery { seed: 4, ..q }).unwrap();
        let (stat, p) = joint_p(&x, &other.iter().map(|s| s[0]).collect::<Vec<_>>());
        check("d0.x under seeds 3 and 4".into(), stat, p);
    }
    common::assert_no_validation_messages(&ctx);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The GLSL's numbers equal the host twin's (tests/common/rng.rs) bit for bit, for both samplers: the
/// twin derives Sobol' dimension 1 from its generator matrix, the GLSL by a superset-parity transform.
#[test]
fn glsl_draws_equal_the_host_twin() {
    let ctx = common::validated_context();
    for sampler in [Sampler::Sobol, Sampler::Independent] {
        let sobol = sampler == Sampler::Sobol;
        let q =
            SamplerQuery { pixels: 37, first_pixel: 90_000, spp: 70, first_sample: 1000, seed: 99, skip: 11, sampler };
        let d = sampler_draws(&ctx, q).unwrap();
        // Draw numbers: 0 (2D), 1 (1D), 2 (2D), 3 (1D), 4 + skip (2D); independent: 1D counters.
        let (n0, n1, n2, n3, n5) = if sobol { (0, 1, 2, 3, 4 + q.skip) } else { (0, 2, 3, 5, 6 + q.skip) };
        let mut mismatches = 0;
        for (k, got) in d.iter().enumerate() {
            let (p, s) = (q.first_pixel + k as u32 / q.spp, q.first_sample + k as u32 % q.spp);
            let r = common::rng::next2(sobol, p, s, n0, q.seed);
            let c = common::rng::next2(sobol, p, s, n2, q.seed);
            let e = common::rng::next2(sobol, p, s, n5, q.seed);
            let want = [
                r.0,
                r.1,
                common::rng::next1(sobol, p, s, n1, q.seed),
                c.0,
                c.1,
                common::rng::next1(sobol, p, s, n3, q.seed),
                e.0,
                e.1,
            ];
            mismatches += got.iter().zip(&want).filter(|(a, b)| a.to_bits() != b.to_bits()).count();
        }
        assert_eq!(mismatches, 0, "sobol {sobol}: {mismatches} numbers differ from the host twin");
    }
    common::assert_no_validation_messages(&ctx);
}
