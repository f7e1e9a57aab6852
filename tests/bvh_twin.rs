//! The GLSL CWBVH traversal (shaders/bvh/cwbvh.glsl, run on the device through the test entry point
//! shaders/tests/bvh_trace.comp) against obvhs's CPU traversal of the same BVH, on a mesh of the
//! bunny's size generated here: a displaced, non-convex latitude-longitude sphere
//! (127k triangles: slivers at the poles, concave folds, random jitter; fixed seed). The 144k-triangle
//! Stanford bunny itself runs too when `ASHLIGHT_SCENES` names the external model corpus. The
//! ray-query traversal (where a driver has it) and the inline one (every triangle tested, for tiny
//! scenes) are held to the same criteria.
//!
//! 120k rays in three families: from a sphere around the model towards random points in its bounds
//! (mostly hits, many near silhouettes), from inside the bounds in random directions, and from the
//! sphere in random directions (mostly misses). Criteria:
//! - hit/miss identical, except at most 1e-4 of the rays (grazing rays at triangle edges, where the
//!   GPU's fused multiply-adds and the CPU's SSE code may round a sign test differently);
//! - where both hit: t within 1e-4 relative, and the same scene triangle, except where the two triangles
//!   are hit at the same t (a shared edge or vertex); those count against the same 1e-4 budget;
//! - any-hit queries agree with closest-hit on hit/miss (same budget), and no ray hits the loop caps.

mod common;

use ashlight::bvh::{skip_names, SceneBvh};
use ashlight::gpu_scene::GpuScene;
use ashlight::gpu_types::TestRay;
use ashlight::scene::{load_gltf, LoadOptions, Material, Scene, Triangle};
use ashlight::test_kernels::trace_rays;
use ashlight::vk::{Context, ContextDesc};
use glam::{Vec3, Vec3A};
use rand::{Rng, SeedableRng};
use std::sync::Arc;

/// A sphere of `rings` x `segments` quads (two triangles each; the pole rings are thin slivers),
/// its radius displaced by a sum of sines deep enough to fold the surface into concave ridges, plus
/// per-vertex random jitter, deterministic from the seed.
fn displaced_sphere(rings: usize, segments: usize, seed: u64) -> Scene {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut grid = vec![Vec3::ZERO; (rings + 1) * (segments + 1)];
    for i in 0..=rings {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..=segments {
            // The seam column repeats the first one exactly, so the surface stays closed.
            let jj = j % segments;
            let phi = std::f32::consts::TAU * jj as f32 / segments as f32;
            let dir = match i {
                0 => Vec3::Y,
                _ if i == rings => Vec3::NEG_Y,
                _ => Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin()),
            };
            let r = if i == 0 || i == rings {
                1.0
            } else {
                1.0 + 0.18 * (7.0 * phi).sin() * (5.0 * theta).sin()
                    + 0.06 * (23.0 * phi + 3.0 * theta).sin()
                    + 0.02 * (61.0 * theta).cos()
                    + 0.004 * rng.random_range(-1.0f32..1.0)
            };
            grid[i * (segments + 1) + j] = if j == segments { grid[i * (segments + 1)] } else { r * dir };
        }
    }
    let at = |i: usize, j: usize| grid[i * (segments + 1) + j];
    let mut triangles = Vec::with_capacity(2 * rings * segments);
    for i in 0..rings {
        for j in 0..segments {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            // At the poles one of the two triangles has zero area: leave it out.
            if i + 1 < rings {
                triangles.push(Triangle { p: [a, b, c], n: None, material: 0 });
            }
            if i > 0 {
                triangles.push(Triangle { p: [a, c, d], n: None, material: 0 });
            }
        }
    }
    Scene::from_triangles("displaced sphere", triangles, vec![Material::lambertian("grey", Vec3::splat(0.5))], None)
}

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
fn gpu_traversal_matches_obvhs_on_a_displaced_sphere() {
    let scene = displaced_sphere(200, 320, 0xb0b);
    assert_eq!(scene.triangles.len(), 2 * 200 * 320 - 2 * 320);
    // Thin triangles: the pole rings are slivers (measured worst edge ratio 291).
    let thinnest = scene
        .triangles
        .iter()
        .map(|t| {
            let e = [t.p[1] - t.p[0], t.p[2] - t.p[1], t.p[0] - t.p[2]].map(|e| e.length());
            e.iter().cloned().fold(0.0, f32::max) / e.iter().cloned().fold(f32::INFINITY, f32::min).max(1e-30)
        })
        .fold(0.0f32, f32::max);
    eprintln!("displaced sphere: {} triangles, worst edge ratio {thinnest:.0}", scene.triangles.len());
    assert!(thinnest > 30.0, "expected sliver triangles at the poles");
    check_traversal(&common::validated_context(), &scene);
}

/// The ray-query traversal (shaders/bvh/ray_query.glsl over the driver's acceleration structure)
/// against obvhs, with the same rays and criteria. Runs on the default device if it has ray queries;
/// otherwise, when ASHLIGHT_SECOND_ICD names a second driver (`.ci/run` provides Mesa 25's lavapipe,
/// which has them), this test runs itself again in a child process on that driver.
#[test]
fn ray_query_traversal_matches_obvhs_on_a_displaced_sphere() {
    const NAME: &str = "ray_query_traversal_matches_obvhs_on_a_displaced_sphere";
    let ctx = Context::new(&ContextDesc {
        validation: true,
        device: None,
        ray_query: true,
        texel_access: None,
        stack_int64: true,
        inline_triangles_max: None,
        inline_tables: None,
    })
    .unwrap();
    if ctx.limits.ray_query {
        let scene = displaced_sphere(200, 320, 0xb0b);
        check_traversal(&ctx, &scene);
        return;
    }
    let second = std::env::var("ASHLIGHT_SECOND_ICD").ok().filter(|v| !v.is_empty());
    match second {
        Some(icd) if std::env::var_os("ASHLIGHT_TWIN_CHILD").is_none() => {
            drop(ctx);
            let out = std::process::Command::new(std::env::current_exe().unwrap())
                .args([NAME, "--exact", "--nocapture", "--test-threads=1"])
                .env("VK_ICD_FILENAMES", &icd)
                .env("ASHLIGHT_TWIN_CHILD", "1")
                .output()
                .unwrap();
            let text = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
            eprintln!("on {icd}:\n{text}");
            assert!(out.status.success(), "the ray-query twin failed on {icd}");
            assert!(text.contains("1 passed"), "the child ran no test:\n{text}");
        }
        _ => eprintln!(
            "skipped: {NAME}: {} has no VK_KHR_ray_query (set ASHLIGHT_SECOND_ICD to a driver that has it, e.g. Mesa 25's lavapipe)",
            ctx.info.name
        ),
    }
}

/// A scene of 50 triangles whose BVH has more slots than triangles: two long slivers across the
/// ground beside 48 small random triangles; spatial splits give the long ones several references each (the inline
/// traversal lists each triangle once, at its first slot).
fn split_scene() -> Scene {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0x5b117);
    // Two long slivers along the diagonals of the ground (their boxes fit them badly, so splitting pays).
    let big = [
        [Vec3::new(-60.0, 0.0, -60.0), Vec3::new(60.0, 0.5, 60.0), Vec3::new(-59.0, 1.0, -60.5)],
        [Vec3::new(-60.0, 0.0, 60.0), Vec3::new(60.0, -0.5, -60.0), Vec3::new(59.5, 0.5, -59.0)],
    ];
    let mut triangles: Vec<Triangle> = big.iter().map(|&p| Triangle { p, n: None, material: 0 }).collect();
    for _ in 0..48 {
        let c = Vec3::new(rng.random_range(-2.0..2.0), rng.random_range(0.1..2.0), rng.random_range(-2.0..2.0));
        let p = [0, 1, 2].map(|_| c + 0.3 * random_unit(&mut rng));
        triangles.push(Triangle { p, n: None, material: 0 });
    }
    let scene = Scene::from_triangles(
        "slivers and splinters",
        triangles,
        vec![Material::lambertian("grey", Vec3::splat(0.5))],
        None,
    );
    let slots = SceneBvh::build(&scene.triangles).order.len();
    assert!(slots > scene.triangles.len(), "spatial splits should give the slivers several slots ({slots})");
    scene
}

/// The inline traversal (shaders/bvh/inline.glsl: every triangle tested, its data compiled into the
/// kernel) against obvhs with the same rays and criteria, on the default scene (36 triangles: a CPU
/// device picks it there by default), a coarse displaced sphere (352 triangles, asked for) and a scene
/// whose large ground triangles spatial splits gave several BVH slots (50 triangles), and
/// against the GLSL CWBVH on the same rays and device: both run the same triangle test on the same
/// v0 and edges, so every ray must hit or miss alike, at the same t to the bit, and name the same
/// triangle except where two are hit at exactly that t (a shared edge or vertex; at most 1e-4 of
/// the rays, measured: none).
#[test]
fn inline_traversal_matches_obvhs_and_the_cwbvh() {
    let default_ctx = common::validated_context();
    let inline_ctx = common::validated_context_inline_max(Some(ashlight::vk::INLINE_TRIANGLES_LIMIT));
    let cwbvh_ctx = common::validated_context_inline_max(Some(0));
    let cornell = ashlight::scene::default_scene(&LoadOptions::default()).unwrap();
    let sphere = displaced_sphere(12, 16, 0x51);
    assert_eq!(sphere.triangles.len(), 2 * 12 * 16 - 2 * 16);
    let split = split_scene();
    for (ctx, scene) in [(&default_ctx, &cornell), (&inline_ctx, &sphere), (&default_ctx, &split)] {
        let bvh = SceneBvh::build(&scene.triangles);
        let inline = GpuScene::upload(ctx, scene, Vec3::ZERO).unwrap();
        assert!(inline.inline.triangles.is_some(), "{}: the inline traversal is under test", scene.name);
        // (The split scene's bounds are mostly empty ground: its rays aim at points on its triangles.)
        let rays =
            if std::ptr::eq(scene, &split) { rays_at_triangles(scene, 120_000) } else { twin_rays(scene, 120_000) };
        check_rays(ctx, scene, &bvh, &inline, &rays, 0.3);
        let cwbvh = GpuScene::upload(&cwbvh_ctx, scene, Vec3::ZERO).unwrap();
        assert!(cwbvh.inline.triangles.is_none() && cwbvh.accel.is_none());
        for any_hit in [false, true] {
            let a = trace_rays(ctx, &inline, &rays, any_hit).unwrap();
            let b = trace_rays(&cwbvh_ctx, &cwbvh, &rays, any_hit).unwrap();
            let (mut hit_miss, mut t_bits, mut other_tri) = (0, 0, 0);
            for (a, b) in a.iter().zip(&b) {
                match (a.tri, b.tri) {
                    // (Any-hit: the inline query returns the closest hit, the CWBVH the first found.)
                    (Some(_), Some(_)) if any_hit => {}
                    (Some(_), Some(_)) if a.t.to_bits() != b.t.to_bits() => t_bits += 1,
                    // (As scene triangles: a split triangle's slots are hit at the same t.)
                    (Some(ta), Some(tb)) => other_tri += (bvh.order[ta as usize] != bvh.order[tb as usize]) as usize,
                    (None, None) => {}
                    _ => hit_miss += 1,
                }
            }
            eprintln!(
                "{}: inline against CWBVH ({}): {} rays: hit/miss mismatches {hit_miss}, t differing in its bits {t_bits}, other triangle at the same t {other_tri}",
                scene.name,
                if any_hit { "any hit" } else { "closest hit" },
                rays.len()
            );
            assert_eq!(hit_miss, 0, "{}: the two traversals disagree on hit or miss", scene.name);
            assert_eq!(t_bits, 0, "{}: the two traversals report different hit distances", scene.name);
            assert!(other_tri as f64 <= 1e-4 * rays.len() as f64, "{}: {other_tri} triangle mismatches", scene.name);
        }
        common::assert_no_validation_messages(ctx);
    }
    common::assert_no_validation_messages(&cwbvh_ctx);
}

#[test]
fn gpu_traversal_matches_obvhs_on_stanford_bunny() {
    let Some(corpus) = common::scene_corpus("bvh_twin on the Stanford bunny") else { return };
    let scene = load_gltf(&corpus.join("StanfordBunny/bunny.glb"), &LoadOptions::default()).unwrap();
    assert!(scene.triangles.len() > 100_000, "expected the 144k-triangle bunny");
    check_traversal(&common::validated_context(), &scene);
}

/// Secondary rays as the megakernel traces them: each leaves a triangle of the mesh (a random point
/// of a random BVH slot, on its plane up to rounding, a random direction to either side) and names
/// it, with the slots in its plane (`SceneBvh::coplanar_masks`), as the triangles to skip
/// (`bvh_trace`'s `skip`). From tmin 0, without the skip, a fifth or more of them find a skipped
/// triangle again at t ~ 0 (measured and asserted), and with it none may. From tmin 1e-3 (past
/// obvhs's own 1e-4 floor on box distances, which would count a triangle in the plane but not in the
/// mask (outside the node's leaves or the window of 32 slots) as missed at t ~ 0), the GPU traversal must agree with obvhs's over every
/// slot but the skipped ones, by the criteria of `check_rays`: a skip that dropped another triangle
/// too would show as hit/miss or distance mismatches. On the displaced sphere (its quads jittered out
/// of plane) a ray skips its own triangle and, for the few triangles spatial splits gave several
/// slots, their other slots; in the Cornell box every triangle has its quad's other triangle in its
/// plane (the walls' exactly, the rotated blocks' up to rounding).
#[test]
fn gpu_traversal_skips_the_triangles_in_the_plane_a_ray_leaves() {
    let ctx = common::validated_context_inline_max(Some(0)); // the CWBVH: the inline traversal skips nothing
                                                             // The sphere: 240 of 127,695 slots (0.19 %), the split references; none would mean splits went
                                                             // unrecognised, many that jittered neighbours passed for coplanar.
    check_skips(&ctx, &displaced_sphere(200, 320, 0xb0b), 60_000, 0.001..=0.01);
    check_skips(&ctx, &ashlight::scene::default_scene(&LoadOptions::default()).unwrap(), 20_000, 1.0..=1.0);
    common::assert_no_validation_messages(&ctx);
}

/// The geometry the plane masks rest on (`SceneBvh::coplanar_masks`): a ray that leaves a triangle
/// starts at `offset_ray_origin` (shaders/geometry/ray.glsl, replicated here) on the side it leaves
/// towards, and moves away from the plane, so it cannot meet a triangle that lies wholly below its
/// origin. For points on the triangles with mates (random ones and the vertices, the hit point
/// interpolated in f32 as the surface interaction does, the offset along the f32 normal, both sides),
/// the origin must lie strictly above every vertex of every slot its mask names, measured along the
/// triangle's normal in f64. Scenes: the displaced sphere (split references), the Cornell box at
/// scales 1, 1e-3 and 1e4 (exact and rounded planes, both offset branches), and the ConferenceRoom
/// (rounded flat panels) with `ASHLIGHT_SCENES`. Tried: masks with a tolerance of 4 h (h, the lower
/// bound of the offset's height that `coplanar_masks` derives) fail here; with h they pass, every
/// origin at least 0.41 of its height above its mates; the committed h / 16 leaves 0.96.
#[test]
fn offset_origins_lie_above_every_plane_mate() {
    let root = common::repo_root();
    let mut scenes = vec![
        displaced_sphere(200, 320, 0xb0b),
        ashlight::scene::default_scene(&LoadOptions::default()).unwrap(),
        load_gltf(&root.join("assets/stability/cornell_scale_1e-3.gltf"), &LoadOptions::default()).unwrap(),
        load_gltf(&root.join("assets/stability/cornell_scale_1e4.gltf"), &LoadOptions::default()).unwrap(),
    ];
    if let Some(corpus) = common::scene_corpus("plane-mate margins on the ConferenceRoom") {
        scenes.push(load_gltf(&corpus.join("ConferenceRoom/conference.glb"), &LoadOptions::default()).unwrap());
    }
    for scene in &scenes {
        check_mate_margins(scene);
    }
}

/// `offset_ray_origin` of shaders/geometry/ray.glsl, on the CPU.
fn offset_ray_origin(p: Vec3, n: Vec3, scene_scale: f32) -> Vec3 {
    let origin = scene_scale / 32.0;
    let float_scale = scene_scale / 65536.0;
    let of_i = (256.0 * n).as_ivec3(); // truncation towards zero, as GLSL's int()
    let step = |p: f32, of: i32, n: f32| {
        if p.abs() < origin {
            p + float_scale * n
        } else {
            f32::from_bits((p.to_bits() as i32 + if p < 0.0 { -of } else { of }) as u32)
        }
    };
    Vec3::new(step(p.x, of_i.x, n.x), step(p.y, of_i.y, n.y), step(p.z, of_i.z, n.z))
}

fn check_mate_margins(scene: &Scene) {
    let bvh = SceneBvh::build(&scene.triangles);
    let scale = scene.ray_offset_scale();
    let masks = bvh.coplanar_masks(scale);
    let mated: Vec<usize> = (0..masks.len()).filter(|&s| masks[s].count_ones() > 1).collect();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0x0ff5e7);
    let (mut checked, mut worst) = (0usize, f64::INFINITY);
    for _ in 0..if mated.is_empty() { 0 } else { 20_000 } {
        let s = mated[rng.random_range(0..mated.len())];
        let t = &bvh.tris[s];
        let (v0, v1, v2) = (Vec3::from(t.v0), Vec3::from(t.v1), Vec3::from(t.v2));
        let ng = (v1 - v0).cross(v2 - v0).normalize();
        let n64 = (t.v1.as_dvec3() - t.v0.as_dvec3()).cross(t.v2.as_dvec3() - t.v0.as_dvec3()).normalize();
        let mates: Vec<u32> = (s.saturating_sub(16) as u32..(s + 16).min(masks.len()) as u32)
            .filter(|&j| j != s as u32 && skip_names([s as u32, masks[s]], j))
            .collect();
        let mut bary: Vec<(f32, f32)> = vec![(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)];
        for _ in 0..4 {
            let (u, v): (f32, f32) = (rng.random(), rng.random());
            bary.push(if u + v > 1.0 { (1.0 - u, 1.0 - v) } else { (u, v) });
        }
        for (b1, b2) in bary {
            let p = (1.0 - b1 - b2) * v0 + b1 * v1 + b2 * v2;
            for side in [1.0f32, -1.0] {
                let o = offset_ray_origin(p, side * ng, scale);
                let up = side as f64 * n64;
                let height = (o.as_dvec3() - t.v0.as_dvec3()).dot(up);
                for &j in &mates {
                    let m = &bvh.tris[j as usize];
                    let top = [m.v0, m.v1, m.v2]
                        .iter()
                        .map(|&v| (v.as_dvec3() - t.v0.as_dvec3()).dot(up))
                        .fold(f64::MIN, f64::max);
                    assert!(
                        height > top,
                        "{}: slot {s}, point ({b1}, {b2}), side {side}: the origin's height {height:e} is not above mate {j}'s top {top:e}",
                        scene.name
                    );
                    worst = worst.min((height - top.max(0.0)) / height);
                    checked += 1;
                }
            }
        }
    }
    eprintln!(
        "{}: {} of {} slots have plane mates; {checked} origin/mate pairs checked, the origin at least {:.3} of its height above each mate",
        scene.name,
        mated.len(),
        masks.len(),
        worst
    );
}

/// `mated`: the fraction of slots that must have other slots in their plane.
fn check_skips(ctx: &Arc<Context>, scene: &Scene, count: usize, mated: std::ops::RangeInclusive<f64>) {
    let bvh = SceneBvh::build(&scene.triangles);
    let gpu = GpuScene::upload(ctx, scene, Vec3::ZERO).unwrap();
    assert!(gpu.accel.is_none() && gpu.inline.triangles.is_none(), "the CWBVH traversal is under test");
    let masks = bvh.coplanar_masks(scene.ray_offset_scale());
    let with_mates = masks.iter().filter(|m| m.count_ones() > 1).count();
    eprintln!("{}: {with_mates} of {} slots have other slots in their plane", scene.name, masks.len());
    let fraction = with_mates as f64 / masks.len() as f64;
    assert!(mated.contains(&fraction), "{}: {fraction} of the slots have plane mates, not in {mated:?}", scene.name);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0x5a1e);
    let rays: Vec<TestRay> = (0..count)
        .map(|_| {
            let slot = rng.random_range(0..bvh.tris.len());
            let t = &bvh.tris[slot];
            let (u, v): (f32, f32) = (rng.random(), rng.random());
            let (u, v) = if u + v > 1.0 { (1.0 - u, 1.0 - v) } else { (u, v) };
            let o = Vec3::from(t.v0 * (1.0 - u - v) + t.v1 * u + t.v2 * v);
            let mut r = TestRay::new(o.into(), 0.0, random_unit(&mut rng).into(), f32::INFINITY);
            r.skip = [slot as u32, masks[slot], 0, 0];
            r
        })
        .collect();
    let skips = |r: &TestRay, tri: Option<u32>| tri.is_some_and(|tri| skip_names([r.skip[0], r.skip[1]], tri));
    let unskipped: Vec<TestRay> = rays.iter().map(|r| TestRay { skip: [u32::MAX, 0, 0, 0], ..*r }).collect();
    let count_skipped = |traced: &[TestRay]| {
        let hits = trace_rays(ctx, &gpu, traced, false).unwrap();
        hits.iter().zip(&rays).filter(|(h, r)| skips(r, h.tri)).count() as f64
    };
    let (without, with) = (count_skipped(&unskipped), count_skipped(&rays));
    eprintln!("from tmin 0: {without} of {count} rays hit a triangle they skip without the skip, {with} with it");
    assert!(without > 0.2 * count as f64, "the rays should find their own plane unless skipped");
    assert_eq!(with, 0.0, "a skipped triangle was hit");
    let rays: Vec<TestRay> = rays.iter().map(|r| TestRay { o: [r.o[0], r.o[1], r.o[2], 1e-3], ..*r }).collect();
    check_rays(ctx, scene, &bvh, &gpu, &rays, 0.2);
}

fn check_traversal(ctx: &Arc<Context>, scene: &Scene) {
    let bvh = SceneBvh::build(&scene.triangles);
    let gpu = GpuScene::upload(ctx, scene, Vec3::ZERO).unwrap();
    assert_eq!(gpu.accel.is_some(), ctx.limits.ray_query, "the traversal under test is the context's");
    assert_eq!(gpu.stats.bvh_nodes, bvh.cwbvh.nodes.len(), "the uploaded BVH is the one we compare with");
    check_rays(ctx, scene, &bvh, &gpu, &twin_rays(scene, 120_000), 0.3);
}

/// `count` rays towards random points on random triangles, each from a random point 5 units away.
fn rays_at_triangles(scene: &Scene, count: usize) -> Vec<TestRay> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0xa11);
    (0..count)
        .map(|_| {
            let t = &scene.triangles[rng.random_range(0..scene.triangles.len())];
            let (u, v): (f32, f32) = (rng.random(), rng.random());
            let (u, v) = if u + v > 1.0 { (1.0 - u, 1.0 - v) } else { (u, v) };
            let target = t.p[0] * (1.0 - u - v) + t.p[1] * u + t.p[2] * v;
            let o = target + 5.0 * random_unit(&mut rng);
            TestRay::new(o.into(), 0.0, (target - o).normalize().into(), f32::INFINITY)
        })
        .collect()
}

/// `count` rays in the three families at the top of this file, from a fixed seed.
fn twin_rays(scene: &Scene, count: usize) -> Vec<TestRay> {
    let (lo, hi) = (scene.bounds_min, scene.bounds_max);
    let center = 0.5 * (lo + hi);
    let radius = 0.5 * (hi - lo).length();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0x5eed);
    let mut rays = Vec::new();
    let in_bounds = |rng: &mut rand_pcg::Pcg64| {
        Vec3::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y), rng.random_range(lo.z..hi.z))
    };
    for i in 0..count {
        let (o, d) = match i % 5 {
            0..=2 => {
                let o = center + 2.0 * radius * random_unit(&mut rng);
                (o, (in_bounds(&mut rng) - o).normalize())
            }
            3 => (in_bounds(&mut rng), random_unit(&mut rng)),
            _ => (center + 2.0 * radius * random_unit(&mut rng), random_unit(&mut rng)),
        };
        rays.push(TestRay::new(o.into(), 0.0, d.into(), f32::INFINITY));
    }
    rays
}

/// The GPU traversal of `rays` (closest hit and any hit) against obvhs's CPU traversal, over every
/// BVH slot but those each ray's `skip` names, by the criteria at the top of this file; at least
/// `min_hits` of the rays must hit.
fn check_rays(ctx: &Arc<Context>, scene: &Scene, bvh: &SceneBvh, gpu: &GpuScene, rays: &[TestRay], min_hits: f64) {
    let closest = trace_rays(ctx, gpu, rays, false).unwrap();
    let any = trace_rays(ctx, gpu, rays, true).unwrap();
    let (mut hits, mut hit_miss, mut t_bad, mut tri_same_t, mut any_bad, mut capped) = (0, 0, 0, 0, 0, 0);
    // Ray queries: the driver's structure holds a split triangle once, at its first slot (the other
    // slots' copies are inactive primitives), so a query names no other slot; the inline list too.
    let first = bvh.first_slots(scene.triangles.len());
    let mut later_slots = 0;
    for (i, r) in rays.iter().enumerate() {
        let (o, d) = (Vec3A::from_slice(&r.o[..3]), Vec3A::from_slice(&r.d[..3]));
        let cpu = bvh.closest_hit_cpu_except(o, d, r.o[3], r.d[3], [r.skip[0], r.skip[1]]);
        let g = closest[i];
        capped += (g.capped || any[i].capped) as usize;
        if any[i].tri.is_some() != g.tri.is_some() {
            any_bad += 1;
        }
        if let Some(gtri) = g.tri {
            let first_only = gpu.accel.is_some() || gpu.inline.triangles.is_some();
            later_slots += (first_only && first[bvh.order[gtri as usize] as usize] != gtri) as usize;
        }
        match (cpu, g.tri) {
            (Some((t, tri)), Some(gtri)) => {
                hits += 1;
                let rel = (t - g.t).abs() / t.abs().max(1e-30);
                if rel > 1e-4 {
                    t_bad += 1;
                } else if bvh.order[tri as usize] != bvh.order[gtri as usize] {
                    // (Compared as scene triangles: a triangle split by spatial splits has several
                    // slots, all at the same t, and the CWBVH may report any of them.)
                    tri_same_t += 1;
                }
            }
            (None, None) => {}
            _ => hit_miss += 1,
        }
    }
    let n = rays.len() as f64;
    eprintln!(
        "{} ({}, {} triangles in {} BVH slots): {} rays, {hits} hits: hit/miss mismatches {hit_miss}, t mismatches {t_bad}, other triangle at equal t {tri_same_t}, any-hit disagreements {any_bad}, capped {capped}",
        scene.name,
        gpu.traversal_name(),
        scene.triangles.len(),
        bvh.order.len(),
        rays.len()
    );
    assert!(hits as f64 > min_hits * n, "the ray families should hit often ({hits} hits)");
    assert_eq!(t_bad, 0, "hit distances differ by more than 1e-4 relative");
    assert!(
        (hit_miss + tri_same_t) as f64 <= 1e-4 * n,
        "{hit_miss} hit/miss and {tri_same_t} triangle mismatches exceed 1e-4 of {n} rays"
    );
    assert!(any_bad as f64 <= 1e-4 * n, "any-hit disagrees with closest-hit on {any_bad} rays");
    assert_eq!(capped, 0, "no ray may hit the traversal caps on this mesh");
    assert_eq!(
        later_slots, 0,
        "ray queries or the inline list reported a split triangle at a slot other than its first"
    );
    common::assert_no_validation_messages(ctx);
}
