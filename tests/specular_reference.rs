//! Mirrors and glass against Mitsuba 3 (assets/specular: a Cornell box with a perfect mirror box and a
//! solid glass sphere, each alone and together, the pair at path lengths 2, 3 and 4 segments, and
//! Kajiya's caustic through a glass sphere with colour bleeding):
//! image mean within 5 standard errors of the reference per channel (ours from the variance layer,
//! the reference's from its _var.exr), no non-finite sample, no ray cut by a loop cap. See
//! tests/common/manifest.rs and assets/specular/README.md.

mod common;

use std::path::PathBuf;

fn check(key: &str, spp: u32) {
    let dir: PathBuf = common::repo_root().join("assets/specular");
    common::manifest::check(&dir, key, spp);
}

#[test]
fn mirror_box() {
    check("cornell_mirror", 256);
}

#[test]
fn glass_sphere() {
    check("cornell_glass", 512);
}

#[test]
fn mirror_and_glass() {
    check("cornell_mirror_glass", 512);
}

#[test]
fn mirror_and_glass_at_path_lengths_2_3_4() {
    for d in ["cornell_mirror_glass_d2", "cornell_mirror_glass_d3", "cornell_mirror_glass_d4"] {
        check(d, 256);
    }
}

/// Kajiya (1986, "The rendering equation"): a caustic through glass, and colour bleeding
/// (assets/specular/README.md, "kajiya"). First the image mean against the reference, as above. Then
/// the caustic, on two pixel sets of the 64x64 image fixed from the reference:
/// - C, the caustic: the 4 floor pixels x = 40..=43 of row 57, the only floor pixels of the
///   reference above 0.3 (green 0.86, 3.63, 2.86, 0.36);
/// - S, its surroundings: the rest of rows 56..=58, x = 37..=46 (26 pixels), inside the sphere's
///   shadow, where direct light is exactly 0.
///
/// A set's mean is over its pixels, and its standard error is sqrt(sum of the pixels' variances) / n
/// (pixels are independent estimates; each variance is that of the pixel's mean: ours from the
/// variance layer, the reference's from its _var.exr). Per channel, every comparison at 5 standard
/// errors of the difference:
/// - the caustic is there and sharp: mean(C) - 5 mean(S) > 5 SE, in the reference and in ashlight's
///   path-traced image (the reference's ratio is 29-32; at 512 spp ashlight's SE of mean(C) is ~9 %,
///   so 5x is ~8.5 SE away from the expected value, and a 10x threshold only ~7: too close to 5);
/// - ashlight's path tracer gives C the reference's mean: |z| < 5;
/// - the direct integrator (emission and one bounce of direct light; the glass blocks shadow rays, so
///   it has no caustic) is darker on C than the path tracer by more than 5 SE, and is, 5 SE above its
///   own mean, below 5 % of the reference's caustic: the caustic is light the direct integrator misses.
#[test]
fn kajiya_caustic_through_glass() {
    use ashlight::integrator::{render_scene, Integrator};
    use ashlight::output::Image;
    use ashlight::scene::{load_gltf, LoadOptions};

    check("kajiya", 1024);

    const SPP: u32 = 512; // for the caustic renders: path (seed 2, independent of check's seed 1) and direct
    const W: usize = 64;
    let caustic: Vec<usize> = (40..=43).map(|x| 57 * W + x).collect();
    let around: Vec<usize> =
        (56..=58).flat_map(|y| (37..=46).map(move |x| y * W + x)).filter(|i| !caustic.contains(i)).collect();
    assert_eq!(around.len(), 26);
    // (mean, standard error) of channel c over a pixel set.
    let stat = |img: &[[f32; 3]], var: &[[f32; 3]], set: &[usize], c: usize| -> (f64, f64) {
        let n = set.len() as f64;
        let mean = set.iter().map(|&i| img[i][c] as f64).sum::<f64>() / n;
        (mean, set.iter().map(|&i| var[i][c] as f64).sum::<f64>().sqrt() / n)
    };

    let dir = common::repo_root().join("assets/specular");
    let entry = &common::manifest::manifest(&dir).scenes["kajiya"];
    let reference = Image::read_exr(&dir.join("refs/kajiya.exr")).unwrap().pixels;
    let ref_var = Image::read_exr(&dir.join("refs/kajiya_var.exr")).unwrap().pixels;
    assert_eq!(reference.len(), W * W);
    let scene = load_gltf(&dir.join(&entry.file), &LoadOptions::default()).unwrap();
    let ctx = common::validated_context();
    let render = |integrator: Integrator, seed: u32| {
        let mut s = common::manifest::settings_from_args(&entry.ashlight_args, SPP);
        (s.integrator, s.seed) = (integrator, seed);
        let r = render_scene(&ctx, &scene, &s).unwrap();
        assert_eq!(r.counters.nonfinite_samples, 0, "kajiya {integrator:?}: non-finite samples");
        assert_eq!(r.counters.traversal_capped, 0, "kajiya {integrator:?}: rays cut by the traversal caps");
        (r.image.pixels, r.aov.unwrap().variance)
    };
    let (path, path_var) = render(Integrator::Path, 2);
    let (direct, direct_var) = render(Integrator::Direct, 3);

    for c in 0..3 {
        for (who, img, var) in [("reference", &reference, &ref_var), ("ashlight path", &path, &path_var)] {
            let ((mc, sc), (ms, ss)) = (stat(img, var, &caustic, c), stat(img, var, &around, c));
            let z = (mc - 5.0 * ms) / (sc * sc + 25.0 * ss * ss).sqrt();
            eprintln!("kajiya channel {c}, {who}: caustic {mc:.4} +- {sc:.1e}, around it {ms:.4} +- {ss:.1e}: {:.1}x, mean(C) - 5 mean(S) = {z:+.1} SE", mc / ms);
            assert!(z > 5.0, "kajiya channel {c}: {who}: the caustic is not 5x brighter than around it ({z:.1} SE)");
        }
        let (mr, sr) = stat(&reference, &ref_var, &caustic, c);
        let (mp, sp) = stat(&path, &path_var, &caustic, c);
        let (md, sd) = stat(&direct, &direct_var, &caustic, c);
        let z = (mp - mr) / (sp * sp + sr * sr).sqrt();
        let zd = (mp - md) / (sp * sp + sd * sd).sqrt();
        eprintln!("kajiya channel {c}, caustic: path {mp:.4} +- {sp:.1e} vs reference {mr:.4} +- {sr:.1e}, z {z:+.2}; direct {md:.4} +- {sd:.1e}, {zd:+.1} SE below path");
        assert!(z.abs() < 5.0, "kajiya channel {c}: the caustic is {z:.2} standard errors from the reference");
        assert!(zd > 5.0, "kajiya channel {c}: direct is not darker than path on the caustic ({zd:.1} SE)");
        assert!(md + 5.0 * sd < 0.05 * mr, "kajiya channel {c}: direct gives the caustic pixels {md} +- {sd}");
    }
    common::assert_no_validation_messages(&ctx);
}
