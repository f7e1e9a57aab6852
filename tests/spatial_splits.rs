//! Spatial splits (src/bvh.rs): the BVH gives a triangle much larger than the scene's average several
//! references, and each reference is a slot of its own in the uploaded arrays. A split emissive
//! triangle must still be one light: one emitter record (else light sampling would pick it once per
//! slot and count it twice), and every one of its slots must name that record (else MIS would weigh a
//! BSDF-sampled hit on the other slots as if light sampling could not have found it).
//!
//! The scene: a floor of 512 small triangles under one long emissive sliver across the diagonal
//! (split) and one small emissive triangle (not split). Checked on the host: the large light has several slots, the table one record per
//! emissive triangle with its power share, the per-slot record and pmf equal across its slots. And
//! by rendering: light sampling, BSDF sampling and MIS estimate the same image, their image means
//! within 5 combined standard errors (each render's variance layer, independent samples), as in
//! tests/strategies.rs. Double counting the split light moves the light-sampling mean by a multiple
//! of that.

mod common;

use ashlight::bvh::SceneBvh;
use ashlight::gpu_scene::GpuScene;
use ashlight::integrator::RenderSettings;
use ashlight::lights::{build_emitters, triangle_power};
use ashlight::scene::{Material, PerspectiveCamera, Scene, Triangle};
use glam::Vec3;

fn scene() -> Scene {
    let mut triangles = Vec::new();
    let n = 16;
    let at = |i: usize, j: usize| Vec3::new(-1.0 + 2.0 * i as f32 / n as f32, 0.0, -1.0 + 2.0 * j as f32 / n as f32);
    for i in 0..n {
        for j in 0..n {
            // Counter-clockwise seen from above: the floor faces +y.
            let (a, b, c, d) = (at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j));
            triangles.push(Triangle { p: [a, b, c], n: None, material: 0 });
            triangles.push(Triangle { p: [a, c, d], n: None, material: 0 });
        }
    }
    // Both lights face -y (counter-clockwise seen from below). The large one is a long sliver across
    // the diagonal: its box is 25 times its area, the case spatial splits are for.
    let large = [Vec3::new(-2.5, 1.5, -2.3), Vec3::new(-2.3, 1.5, -2.5), Vec3::new(2.5, 1.5, 2.3)];
    triangles.push(Triangle { p: large, n: None, material: 1 });
    let small = [Vec3::new(0.3, 0.6, 0.2), Vec3::new(0.5, 0.6, 0.2), Vec3::new(0.4, 0.6, 0.4)];
    triangles.push(Triangle { p: small, n: None, material: 2 });
    let mut sky = Material::lambertian("large light", Vec3::splat(0.0));
    sky.emission = Vec3::new(4.0, 4.5, 5.0);
    let mut lamp = Material::lambertian("small light", Vec3::splat(0.0));
    lamp.emission = Vec3::new(20.0, 15.0, 8.0);
    let camera = PerspectiveCamera {
        eye: Vec3::new(0.0, 0.9, 2.4),
        forward: Vec3::new(0.0, -0.9, -2.4).normalize(),
        up: Vec3::Y,
        yfov: 0.9,
        source: "test camera".into(),
    };
    Scene::from_triangles(
        "floor under a split light",
        triangles,
        vec![Material::lambertian("floor", Vec3::splat(0.5)), sky, lamp],
        Some(camera),
    )
}

#[test]
fn a_split_emissive_triangle_is_one_light() {
    let scene = scene();
    let large = scene.triangles.len() - 2;
    let small = scene.triangles.len() - 1;
    assert!(scene.triangles[large].normal_scaled().y < 0.0 && scene.triangles[small].normal_scaled().y < 0.0);
    let bvh = SceneBvh::build(&scene.triangles);
    let slots_of = |tri: usize| bvh.order.iter().filter(|&&o| o as usize == tri).count();
    eprintln!(
        "{} triangles in {} slots; the large light has {} slots, the small one {}",
        scene.triangles.len(),
        bvh.order.len(),
        slots_of(large),
        slots_of(small)
    );
    assert!(slots_of(large) >= 2, "the test needs the large light split by the BVH build");
    assert!((0..scene.triangles.len()).all(|t| slots_of(t) >= 1), "every triangle has a slot");

    // One record per emissive triangle, at its first slot, with its power share.
    let table = build_emitters(&scene, &bvh.order);
    let first = bvh.first_slots(scene.triangles.len());
    let mut records: Vec<u32> = table.iter().map(|e| bvh.order[e.tri as usize]).collect();
    records.sort_unstable();
    assert_eq!(records, vec![large as u32, small as u32], "one emitter record per emissive triangle");
    let total = triangle_power(&scene, &scene.triangles[large]) + triangle_power(&scene, &scene.triangles[small]);
    for e in &table {
        let tri = bvh.order[e.tri as usize] as usize;
        assert_eq!(e.tri, first[tri], "the record is at the triangle's first slot");
        let want = triangle_power(&scene, &scene.triangles[tri]) / total;
        assert!((e.pmf as f64 - want).abs() < 1e-6, "pmf {} against the power share {want}", e.pmf);
    }

    // Every slot of a light names its record.
    let ctx = common::validated_context();
    let gpu = GpuScene::upload(&ctx, &scene, Vec3::ZERO).unwrap();
    assert_eq!(gpu.slot_count as usize, bvh.order.len(), "the uploaded BVH is the one checked");
    for (slot, &orig) in bvh.order.iter().enumerate() {
        let e = gpu.emitter_of_slot[slot];
        if orig as usize == large || orig as usize == small {
            assert_ne!(e, u32::MAX, "slot {slot} of light {orig} names no emitter");
            assert_eq!(bvh.order[table[e as usize].tri as usize], orig, "slot {slot} names another light");
            assert_eq!(gpu.light_pmf_per_triangle[slot], table[e as usize].pmf);
        } else {
            assert_eq!(e, u32::MAX, "slot {slot} is no light");
        }
    }

    // Light sampling, BSDF sampling and MIS estimate the same image.
    let (w, h) = (48u32, 36u32);
    let base = RenderSettings { width: w, height: h, spp: 64, seed: 3, ..Default::default() };
    let renders = common::render_each_strategy(&ctx, &scene, &base);
    common::assert_image_means_agree(&renders);
    common::assert_no_validation_messages(&ctx);
}
