//! The fog-sphere Cornell box (assets/media/cornell_fog.gltf: the default box with a floating,
//! index-matched sphere of Henyey–Greenstein g = 0.7 medium, albedo (0.91, 0.83, 0.75)), and the same
//! medium in a smooth glass container (ior 1.5, cornell_fog_glass.gltf), against their Mitsuba 3
//! `volpath` references (assets/media/make_media_refs.py: `null` or `dielectric` boundary +
//! `homogeneous` medium, 4096 spp, 64x64, max_depth 100, variance of the mean from 16 passes). Image mean per
//! channel within 5 standard errors of the difference, sqrt(se_ashlight^2 + se_mitsuba^2), each from
//! its per-pixel variance of the mean (ashlight's variance layer; the reference's _var.exr).
//! Both use max_depth 100, where the depth conventions (ashlight crosses index-matched boundaries
//! without a vertex) no longer matter.

mod common;

use ashlight::integrator::Strategy;

#[test]
fn fog_sphere_in_the_cornell_box_matches_mitsuba_volpath() {
    compare("cornell_fog", &[Strategy::Mis, Strategy::Light]);
}

#[test]
fn medium_in_a_glass_container_matches_mitsuba_volpath() {
    compare("cornell_fog_glass", &[Strategy::Mis]);
}

/// The fog box with a point light beside the sphere as well (cornell_fog_point.gltf): the delta light
/// reached from surfaces and from medium vertices, through the medium's transmittance.
#[test]
fn fog_sphere_with_a_point_light_matches_mitsuba_volpath() {
    compare("cornell_fog_point", &[Strategy::Mis, Strategy::Light]);
}

fn compare(name: &str, strategies: &[Strategy]) {
    let dir = common::repo_root().join("assets/media");
    let (scene, reference) = (dir.join(format!("{name}.gltf")), dir.join(format!("refs/{name}")));
    common::media::compare_with_mitsuba(name, &scene, &reference, strategies, false);
}
