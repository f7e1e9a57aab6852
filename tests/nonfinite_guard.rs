//! The non-finite guard: a sample whose radiance is NaN or Inf is dropped (not written into the image
//! or a layer) and counted on the device. Provoked with an emitter of radiance 3e38 (finite, near the
//! float maximum) close above a diffuse floor: next-event estimation multiplies it by a geometry
//! factor above 1 and overflows to +Inf for floor points close enough to it, while camera rays that see the
//! emitter directly carry a finite 3e38.

mod common;

use ashlight::integrator::{render_scene, RenderSettings};
use ashlight::scene::{Material, PerspectiveCamera, Scene, Triangle};
use glam::Vec3;

#[test]
fn infinite_samples_are_dropped_and_counted() {
    let quad = |y: f32, s: f32, up: bool, material: u32| {
        let c = [Vec3::new(-s, y, -s), Vec3::new(s, y, -s), Vec3::new(s, y, s), Vec3::new(-s, y, s)];
        let (a, b) =
            if up { ([c[0], c[2], c[1]], [c[0], c[3], c[2]]) } else { ([c[0], c[1], c[2]], [c[0], c[2], c[3]]) };
        [Triangle { p: a, n: None, material }, Triangle { p: b, n: None, material }]
    };
    let mut triangles = Vec::new();
    triangles.extend(quad(0.0, 2.0, true, 0)); // floor, facing up
    triangles.extend(quad(0.05, 0.5, false, 1)); // emitter just above it, facing down
    for t in &triangles[..2] {
        assert!(t.normal_scaled().y > 0.0);
    }
    let base = Material::lambertian("floor", Vec3::splat(0.8));
    let scene = Scene {
        name: "overflow".into(),
        triangles,
        materials: vec![base.clone(), Material { name: "huge".into(), emission: Vec3::splat(3e38), ..base }],
        camera: Some(PerspectiveCamera::look_at(Vec3::new(0.0, 3.0, 3.0), Vec3::ZERO, Vec3::Y, 0.8, "test".into())),
        warnings: vec![],
        uvs: vec![],
        textures: vec![],
        tangents: vec![],
        lights: vec![],
        bounds_min: Vec3::new(-2.0, 0.0, -2.0),
        bounds_max: Vec3::new(2.0, 0.05, 2.0),
        density_grids: vec![],
    };
    let ctx = common::validated_context();
    let r =
        render_scene(&ctx, &scene, &RenderSettings { width: 32, height: 32, spp: 4, aov: true, ..Default::default() })
            .unwrap();
    eprintln!("non-finite samples dropped: {}", r.counters.nonfinite_samples);
    assert!(r.counters.nonfinite_samples > 0, "the overflow should have produced non-finite samples");
    assert!(r.image.pixels.iter().all(|p| p.iter().all(|x| x.is_finite())), "a non-finite sample reached the image");
    let aov = r.aov.unwrap();
    assert!(
        aov.bounce.iter().all(|l| l.iter().all(|p| p.iter().all(|x| x.is_finite()))),
        "a non-finite sample reached a layer"
    );
    common::assert_no_validation_messages(&ctx);
}
