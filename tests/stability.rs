//! The stability suite: scenes in assets/stability/ built where sampling methods fail (a tiny very
//! bright light, a huge dim light, a light just behind an occluder, a camera grazing a huge plane, the
//! Cornell box at scales 1e-3 and 1e4, sliver and degenerate triangles, coincident faces, a closed room
//! lit through a small opening). See assets/stability/README.md and manifest.json.
//!
//! For each scene: no non-finite sample, no ray cut by the traversal caps (every loop is bounded, so
//! the render finishes), and the image mean within 5 standard errors of the expected value, per
//! channel. The expected image is the scene's Mitsuba 3 reference, another scene's reference where the
//! answer must be the same (scale invariance, slivers, coincident faces), or the analytic image. The
//! standard error combines ours, sqrt(sum of the variance layer) / pixels, with the reference's, from
//! its _var.exr the same way. Pixels the manifest marks as hot (a sub-pixel light seen directly,
//! which no renderer converges at these spp) are left out of both means.

mod common;

use std::path::PathBuf;

use ashlight::integrator::render_scene;
use ashlight::scene::{load_gltf, LoadOptions};
use common::manifest::{self, settings_from_args};

fn dir() -> PathBuf {
    common::repo_root().join("assets/stability")
}

fn check(scene_key: &str, spp: u32) {
    manifest::check(&dir(), scene_key, spp);
}

#[test]
fn tiny_very_bright_light() {
    check("tiny_light", 256);
}

#[test]
fn huge_dim_light() {
    check("huge_dim_light", 256);
}

#[test]
fn light_just_behind_an_occluder() {
    check("occluded_light", 1024);
}

#[test]
fn camera_grazing_a_huge_plane() {
    check("grazing_plane", 64);
}

#[test]
fn scale_1e_minus_3_equals_unit_box() {
    check("cornell_scale_1e-3", 256);
}

#[test]
fn scale_1e4_equals_unit_box() {
    check("cornell_scale_1e4", 256);
}

#[test]
fn sliver_and_degenerate_triangles_change_nothing() {
    check("cornell_slivers", 256);
}

#[test]
fn coincident_faces_change_nothing() {
    check("cornell_coincident", 256);
}

#[test]
fn closed_room_lit_through_a_small_opening() {
    check("small_opening", 1024);
}

#[test]
fn unit_box_matches_its_reference() {
    check("cornell_unit", 256);
}

/// A paired, much sharper check of the scenes that must equal the unit box: rendered with the same
/// seed, they trace the same random numbers through geometry that differs only by scale or
/// duplicated faces, so their image means differ by far less than the noise of either. Bound: 1e-4
/// relative per channel (measured: 6e-6 for the scales, 0 for the coincident faces). The sliver scene
/// is not paired: its extra triangles reorder the BVH and with it the emitter table, so the same
/// random number picks another light triangle and the noise decorrelates; the 5-sigma test above
/// covers it. Before ray offsets
/// were scaled with the scene, the 1e-3 box was 2.8e-3 too bright: the 5-sigma test above let that
/// pass (z = 1.6), this one does not.
#[test]
fn paired_renders_equal_the_unit_box() {
    let m = manifest::manifest(&dir());
    let ctx = common::validated_context();
    let render = |key: &str| {
        let e = &m.scenes[key];
        let scene = load_gltf(&dir().join(&e.file), &LoadOptions::default()).unwrap();
        let r = render_scene(&ctx, &scene, &settings_from_args(&e.ashlight_args, 64)).unwrap();
        assert_eq!(r.counters.nonfinite_samples, 0, "{key}");
        r.image.mean()
    };
    let unit = render("cornell_unit");
    for key in ["cornell_scale_1e-3", "cornell_scale_1e4", "cornell_coincident"] {
        let mean = render(key);
        for c in 0..3 {
            let rel = (mean[c] - unit[c]).abs() / unit[c];
            eprintln!("{key} channel {c}: {:.6} vs unit {:.6}: relative difference {rel:.1e}", mean[c], unit[c]);
            assert!(rel < 1e-4, "{key} channel {c} differs from the unit box by {rel:.2e} (same seed)");
        }
    }
    common::assert_no_validation_messages(&ctx);
}
