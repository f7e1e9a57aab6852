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

use ashlight::integrator::{render_scene, RenderSettings, Strategy};
use ashlight::output::Image;
use ashlight::scene::{load_gltf, LoadOptions};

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
    let reference = Image::read_exr(&dir.join(format!("refs/{name}.exr"))).unwrap();
    let reference_var = Image::read_exr(&dir.join(format!("refs/{name}_var.exr"))).unwrap();
    let (rounding, _) = common::half_float_rounding_bound(&reference);
    let scene = load_gltf(&dir.join(format!("{name}.gltf")), &LoadOptions::default()).unwrap();
    assert_eq!(scene.materials.iter().filter(|m| m.medium.is_some()).count(), 1);
    let ctx = common::validated_context();
    for &strategy in strategies {
        let s = RenderSettings {
            width: 64,
            height: 64,
            spp: 64,
            max_depth: 100,
            strategy,
            aov: true,
            seed: 3,
            ..Default::default()
        };
        let t0 = std::time::Instant::now();
        let r = render_scene(&ctx, &scene, &s).unwrap();
        assert_eq!(r.counters.nonfinite_samples, 0);
        assert_eq!(r.counters.traversal_capped, 0);
        assert_eq!(r.counters.media_capped, 0);
        let aov = r.aov.unwrap();
        let n = r.image.pixels.len() as f64;
        let (mean, ref_mean) = (r.image.mean(), reference.mean());
        for c in 0..3 {
            let se_a = aov.variance.iter().map(|p| p[c] as f64).sum::<f64>().sqrt() / n;
            let se_m = reference_var.pixels.iter().map(|p| p[c] as f64).sum::<f64>().sqrt() / n;
            let se = se_a.hypot(se_m);
            let z = (mean[c] - ref_mean[c]) / se;
            eprintln!(
                "{name} {strategy:?} channel {c}: ashlight {:.5} (se {se_a:.1e}) Mitsuba {:.5} (se {se_m:.1e}) z {z:+.2} [{:.1} s]",
                mean[c],
                ref_mean[c],
                t0.elapsed().as_secs_f64()
            );
            // Half floats move the reference mean by at most this much: small against se.
            assert!(rounding * ref_mean[c] < 0.2 * se, "reference precision {rounding} is not << se {se}");
            assert!(z.abs() < 5.0, "{name} {strategy:?} channel {c}: {z:.2} standard errors from Mitsuba");
        }
    }
    common::assert_no_validation_messages(&ctx);
}
