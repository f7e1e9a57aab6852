//! The counter-based RNG makes every sample a pure function of (pixel, sample index, dimension, seed):
//! - the same seed renders a bit-identical EXR, whatever the dispatch chunking;
//! - two half sample ranges merged equal the full render up to float rounding;
//! - a different seed gives a different image.

mod common;

use ashlight::integrator::{render_scene, RenderSettings};
use ashlight::output::{merge, Image};
use ashlight::scene::{default_scene, LoadOptions};

#[test]
fn same_seed_is_bit_identical_and_shards_merge_to_the_full_render() {
    let ctx = common::validated_context();
    let scene = default_scene(&LoadOptions::default()).unwrap();
    let dir = common::temp_dir("determinism");
    let base = RenderSettings { width: 48, height: 40, spp: 12, seed: 3, ..Default::default() };

    let a = render_scene(&ctx, &scene, &base).unwrap();
    // Tiny dispatch target: one sample per dispatch, so the chunking differs from the first render.
    let b = render_scene(&ctx, &scene, &RenderSettings { dispatch_seconds: 1e-9, ..base.clone() }).unwrap();
    assert!(b.dispatches >= 12, "expected one dispatch per sample, got {}", b.dispatches);
    let differing = a.image.pixels.iter().zip(&b.image.pixels).filter(|(x, y)| x != y).count();
    assert_eq!(differing, 0, "{differing} pixels differ between two renders with the same seed");
    let (pa, pb) = (dir.join("a.exr"), dir.join("b.exr"));
    a.image.write_exr(&pa).unwrap();
    b.image.write_exr(&pb).unwrap();
    assert!(std::fs::read(&pa).unwrap() == std::fs::read(&pb).unwrap(), "same seed must give a bit-identical EXR");

    // Shards: samples 0..5 and 5..12, merged by spp weight.
    let s1 = render_scene(&ctx, &scene, &RenderSettings { spp: 5, ..base.clone() }).unwrap();
    let s2 = render_scene(&ctx, &scene, &RenderSettings { spp: 7, spp_offset: 5, ..base.clone() }).unwrap();
    let (p1, p2) = (dir.join("s1.exr"), dir.join("s2.exr"));
    s1.image.write_exr(&p1).unwrap();
    s2.image.write_exr(&p2).unwrap();
    let shards =
        vec![("s1".to_string(), Image::read_exr(&p1).unwrap()), ("s2".to_string(), Image::read_exr(&p2).unwrap())];
    assert_eq!(shards[1].1.spp_offset, Some(5));
    let merged = merge(&shards).unwrap();
    assert_eq!(merged.spp, Some(12));
    // Float rounding: each shard mean is rounded once, the merge once more; relative 1e-5 covers it
    // (a wrong merge, e.g. unweighted, errs by ~10% here).
    let mut worst = 0.0f32;
    for (m, f) in merged.pixels.iter().zip(&a.image.pixels) {
        for c in 0..3 {
            let err = (m[c] - f[c]).abs() / f[c].abs().max(1e-3);
            worst = worst.max(err);
        }
    }
    eprintln!("merged vs full: worst relative difference {worst:.2e}");
    assert!(worst < 1e-5, "merged shards differ from the full render by {worst}");

    let other = render_scene(&ctx, &scene, &RenderSettings { seed: 4, ..base.clone() }).unwrap();
    assert_ne!(other.image.pixels, a.image.pixels, "a different seed must change the image");
    common::assert_no_validation_messages(&ctx);
}
