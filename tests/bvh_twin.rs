//! The GLSL CWBVH traversal (shaders/bvh/cwbvh.glsl, run on the device through the test entry point
//! shaders/tests/bvh_trace.comp) against obvhs's CPU traversal of the same BVH, on a real mesh.
//!
//! 120k rays in three families: from a sphere around the model towards random points in its bounds
//! (mostly hits, many near silhouettes), from inside the bounds in random directions, and from the
//! sphere in random directions (mostly misses). Criteria:
//! - hit/miss identical, except at most 1e-4 of the rays (grazing rays at triangle edges, where the
//!   GPU's fused multiply-adds and the CPU's SSE code may round a sign test differently);
//! - where both hit: t within 1e-4 relative, and the same triangle, except where the two triangles
//!   are hit at the same t (a shared edge or vertex); those count against the same 1e-4 budget;
//! - any-hit queries agree with closest-hit on hit/miss (same budget), and no ray hits the loop caps.

mod common;

use ashlight::bvh::SceneBvh;
use ashlight::gpu_scene::GpuScene;
use ashlight::gpu_types::TestRay;
use ashlight::scene::{load_gltf, LoadOptions};
use ashlight::test_kernels::trace_rays;
use glam::{Vec3, Vec3A};
use rand::{Rng, SeedableRng};

fn random_unit(rng: &mut impl Rng) -> Vec3 {
    loop {
        let v = Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        let l = v.length_squared();
        if l > 1e-4 && l <= 1.0 {
            return v / l.sqrt();
        }
    }
}

#[test]
fn gpu_traversal_matches_obvhs_on_stanford_bunny() {
    let path = common::shared().join("scenes/StanfordBunny/bunny.glb");
    let scene = load_gltf(&path, &LoadOptions::default()).unwrap();
    assert!(scene.triangles.len() > 100_000, "expected the 144k-triangle bunny");
    let bvh = SceneBvh::build(&scene.triangles);
    let ctx = common::validated_context();
    let gpu = GpuScene::upload(&ctx, &scene, Vec3::ZERO).unwrap();
    assert_eq!(gpu.stats.bvh_nodes, bvh.cwbvh.nodes.len(), "the uploaded BVH is the one we compare with");

    let (lo, hi) = (scene.bounds_min, scene.bounds_max);
    let center = 0.5 * (lo + hi);
    let radius = 0.5 * (hi - lo).length();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0x5eed);
    let mut rays = Vec::new();
    let in_bounds = |rng: &mut rand_pcg::Pcg64| {
        Vec3::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y), rng.random_range(lo.z..hi.z))
    };
    for i in 0..120_000 {
        let (o, d) = match i % 5 {
            0..=2 => {
                let o = center + 2.0 * radius * random_unit(&mut rng);
                (o, (in_bounds(&mut rng) - o).normalize())
            }
            3 => (in_bounds(&mut rng), random_unit(&mut rng)),
            _ => (center + 2.0 * radius * random_unit(&mut rng), random_unit(&mut rng)),
        };
        rays.push(TestRay { o: [o.x, o.y, o.z, 0.0], d: [d.x, d.y, d.z, f32::INFINITY] });
    }

    let closest = trace_rays(&ctx, &gpu, &rays, false).unwrap();
    let any = trace_rays(&ctx, &gpu, &rays, true).unwrap();
    let (mut hits, mut hit_miss, mut t_bad, mut tri_same_t, mut any_bad, mut capped) = (0, 0, 0, 0, 0, 0);
    for (i, r) in rays.iter().enumerate() {
        let cpu = bvh.closest_hit_cpu(Vec3A::from_slice(&r.o[..3]), Vec3A::from_slice(&r.d[..3]), r.o[3], r.d[3]);
        let g = closest[i];
        capped += (g.capped || any[i].capped) as usize;
        if any[i].tri.is_some() != g.tri.is_some() {
            any_bad += 1;
        }
        match (cpu, g.tri) {
            (Some((t, tri)), Some(gtri)) => {
                hits += 1;
                let rel = (t - g.t).abs() / t.abs().max(1e-30);
                if rel > 1e-4 {
                    t_bad += 1;
                } else if tri != gtri {
                    tri_same_t += 1;
                }
            }
            (None, None) => {}
            _ => hit_miss += 1,
        }
    }
    let n = rays.len() as f64;
    eprintln!(
        "{} rays, {hits} hits: hit/miss mismatches {hit_miss}, t mismatches {t_bad}, other triangle at equal t {tri_same_t}, any-hit disagreements {any_bad}, capped {capped}",
        rays.len()
    );
    assert!(hits as f64 > 0.3 * n, "the ray families should hit often ({hits} hits)");
    assert_eq!(t_bad, 0, "hit distances differ by more than 1e-4 relative");
    assert!(
        (hit_miss + tri_same_t) as f64 <= 1e-4 * n,
        "{hit_miss} hit/miss and {tri_same_t} triangle mismatches exceed 1e-4 of {n} rays"
    );
    assert!(any_bad as f64 <= 1e-4 * n, "any-hit disagrees with closest-hit on {any_bad} rays");
    assert_eq!(capped, 0, "no ray may hit the traversal caps on this mesh");
    common::assert_no_validation_messages(&ctx);
}
