//! A heterogeneous smoke in the Cornell box (assets/media/smoke/cornell_smoke.gltf: the default box
//! with a unit cube, placed by a rotated, non-uniformly scaled node transform, as an index-matched
//! boundary of a medium with sigma_a (1, 2, 3), sigma_s 14, HG g = 0.4 and the OpenVDB density grid
//! smoke.vdb: procedural fBm smoke with empty holes, 40275 active voxels) against its Mitsuba 3
//! `volpath` reference (assets/media/smoke/make_smoke.py + render_smoke_ref.py: `null` boundary +
//! `heterogeneous` medium whose `gridvolume` holds the same density, placed by the shared grid
//! convention, which the script checks against openvdb's BoxSampler rule at 4000 points to 1.5e-6,
//! and whose coefficients it checks with a constant grid against Mitsuba's `homogeneous` medium;
//! 4096 spp, 64x64, max_depth 100, variance of the mean from 16 passes).
//!
//! Tolerances: the image mean per channel within 5 standard errors of the difference,
//! sqrt(se_ashlight^2 + se_mitsuba^2), each from its per-pixel variance of the mean (ashlight's
//! variance layer; the reference's _var.exr), as tests/media_reference.rs (both through
//! tests/common/media.rs compare_with_mitsuba); and, because the image
//! mean alone barely sees where the smoke is (a mirrored or shifted grid moves it by little), the
//! same per block of 16x16 pixels (4x4 blocks x 3 channels = 48 z values, each |z| < 5: under
//! normal errors a false alarm has probability 48 x 5.7e-7 = 3e-5). max_depth 100 in both, where the
//! depth conventions (ashlight crosses index-matched boundaries without a vertex) no longer matter.

mod common;

use ashlight::integrator::Strategy;

#[test]
fn smoke_grid_in_the_cornell_box_matches_mitsuba_volpath() {
    let dir = common::repo_root().join("assets/media");
    let (scene, reference) = (dir.join("smoke/cornell_smoke.gltf"), dir.join("refs/cornell_smoke"));
    common::media::compare_with_mitsuba("cornell_smoke", &scene, &reference, &[Strategy::Mis, Strategy::Light], true);
}
