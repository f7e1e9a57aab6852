//! The portability verdict end to end (`ashlight compare`, `ashlight crosscheck`): independent renders
//! of the default scene pass, a render of the scene with every baseColor 5% brighter fails, and bad
//! inputs are errors with exit code 2 (pass 0, fail 1).
//!
//! Why 5% and 128 spp at 64x64: measured on lavapipe, +5% baseColor raises the red image mean by 6.5%
//! (interreflections amplify it; +2% gives +2.5%), 0.0156 on a mean of 0.24; the standard error of the
//! difference of two 128-spp means from the variance layers is 1.04e-3, so the expected z of the red
//! mean is about -15 against the threshold 5. Between independent equal renders the means' z spread
//! about 1.7x wider than the variance layers predict (the NEE estimator's heavy tails near the light
//! make the per-pixel sample variances typically low), so the margin is (15 - 5) / 1.7 ≈ 6 of those
//! real standard deviations. +2% would give z ≈ -6: too close to 5 to fail reliably at this cost.
//! Measured over 4 perturbed pairs: red z -13.9 to -15.6, pixel fraction 97.3-97.6% (threshold 99.5%);
//! over 14 equal pairs: |z| of the means ≤ 3.1, pixel fraction 99.71-99.90% (so the 99.75% once
//! proposed would fail equal scenes about one time in four; see src/compare.rs).

mod common;

use std::path::Path;
use std::process::{Command, Output};

use ashlight::output::Image;

use common::run_ashlight as ashlight;

fn text(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr)
}

fn render(scene: Option<&Path>, seed: u32, res: &str, spp: u32, aov: bool, out: &Path) {
    let (seed, spp) = (seed.to_string(), spp.to_string());
    let mut args = vec!["render", "--res", res, "--spp", &spp, "--seed", &seed, "-o", out.to_str().unwrap()];
    if aov {
        // (The verdict needs independent samples: a Sobol render's variance layer is refused.)
        args.extend(["--aov", "--sampler", "independent"]);
    }
    if let Some(s) = scene {
        args.push(s.to_str().unwrap());
    }
    let o = ashlight(&args);
    assert!(o.status.success(), "{}", text(&o));
}

/// The default scene with every baseColorFactor's RGB multiplied by `factor`.
fn perturbed_scene(dir: &Path, factor: f64) -> std::path::PathBuf {
    let mut doc: serde_json::Value = serde_json::from_slice(ashlight::scene::DEFAULT_SCENE_GLTF).unwrap();
    let mut changed = 0;
    for m in doc["materials"].as_array_mut().unwrap() {
        let c = &mut m["pbrMetallicRoughness"]["baseColorFactor"];
        for k in 0..3 {
            c[k] = serde_json::json!(c[k].as_f64().unwrap() * factor);
        }
        changed += 1;
    }
    assert_eq!(changed, 4);
    let path = dir.join("brighter.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    path
}

/// "z +1.23" of the red mean line of the report.
fn red_mean_z(report: &str) -> f64 {
    let line = report.lines().find(|l| l.trim_start().starts_with("R: ")).unwrap();
    let z = line.split(" z ").nth(1).unwrap().split(':').next().unwrap();
    z.trim().parse().unwrap()
}

fn pixel_fraction(report: &str) -> f64 {
    let line = report.lines().find(|l| l.starts_with("pixels:")).unwrap();
    line.split(" on ").nth(1).unwrap().split('%').next().unwrap().parse::<f64>().unwrap() / 100.0
}

#[test]
fn equal_scenes_pass_and_a_five_percent_brighter_scene_fails() {
    let dir = common::temp_dir("compare");
    let (a, b, c) = (dir.join("a.exr"), dir.join("b.exr"), dir.join("brighter.exr"));
    render(None, 1, "64x64", 128, true, &a);
    render(None, 2, "64x64", 128, true, &b);
    render(Some(&perturbed_scene(&dir, 1.05)), 3, "64x64", 128, true, &c);

    let o = ashlight(&["compare", a.to_str().unwrap(), b.to_str().unwrap()]);
    let report = text(&o);
    assert_eq!(o.status.code(), Some(0), "equal scenes must pass:\n{report}");
    assert!(report.contains("verdict: PASS") && report.contains("worst 8x8 regions by mean |z|"), "{report}");
    let (z, f) = (red_mean_z(&report), pixel_fraction(&report));
    eprintln!("equal: red mean z {z:+.2}, pixel fraction {f:.5}");
    assert!(z.abs() < 5.0 && f >= 0.995, "{report}");
    // The heat map's default place is beside A.
    let heat = dir.join("a.zscore.png");
    let png = std::fs::read(&heat).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 64, "heat map width");

    let heat2 = dir.join("heat").join("brighter.png");
    let o = ashlight(&["compare", a.to_str().unwrap(), c.to_str().unwrap(), "--heatmap", heat2.to_str().unwrap()]);
    let report = text(&o);
    assert_eq!(o.status.code(), Some(1), "the brighter scene must fail:\n{report}");
    assert!(report.contains("verdict: FAIL"), "{report}");
    let (z, f) = (red_mean_z(&report), pixel_fraction(&report));
    eprintln!("brighter: red mean z {z:+.2}, pixel fraction {f:.5}");
    // Expected z about -15 (module comment); fail well beyond the threshold 5.
    assert!(z < -10.0, "the red mean's z should be about -15:\n{report}");
    assert!(heat2.exists());
}

#[test]
fn compare_errors_exit_with_2_and_name_the_file() {
    let dir = common::temp_dir("compare-errors");
    let (a, plain, small) = (dir.join("a.exr"), dir.join("plain.exr"), dir.join("small.exr"));
    render(None, 1, "16x16", 2, true, &a);
    render(None, 1, "16x16", 2, false, &plain);
    render(None, 2, "8x8", 2, true, &small);
    let sobol = dir.join("sobol.exr");
    let o =
        ashlight(&["render", "--res", "16x16", "--spp", "2", "--seed", "3", "--aov", "-o", sobol.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let missing = dir.join("missing.exr");
    let not_exr = dir.join("a.png");
    for (other, needles) in [
        (&plain, vec!["plain.exr", "no variance layer", "--aov"]),
        (&sobol, vec!["sobol.exr", "Sobol sampler", "--sampler independent"]),
        (&small, vec!["a.exr is 16x16", "small.exr is 8x8"]),
        (&missing, vec!["missing.exr", "cannot read"]),
        (&not_exr, vec!["a.png", "cannot read"]),
    ] {
        let o = ashlight(&["compare", a.to_str().unwrap(), other.to_str().unwrap()]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{t}");
        for n in needles {
            assert!(t.contains(n), "no {n:?} in:\n{t}");
        }
    }
    let o = ashlight(&["compare", a.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    // The same seed twice is warned about: the samples are not independent.
    let o = ashlight(&["compare", a.to_str().unwrap(), a.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    assert!(text(&o).contains("not independent"), "{}", text(&o));
}

#[test]
fn crosscheck_needs_two_different_devices() {
    for (devices, needle) in [("0", "exactly two devices"), ("0,0", "the same device"), ("0,1,2", "exactly two")] {
        let o = ashlight(&["crosscheck", "--devices", devices, "--res", "8x8", "--spp", "1"]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{t}");
        assert!(t.contains(needle), "--devices {devices}: no {needle:?} in:\n{t}");
    }
}

/// Two drivers through the loader: VK_ICD_FILENAMES lists the system lavapipe and the ICD json named by
/// ASHLIGHT_SECOND_ICD (e.g. a newer Mesa's lavapipe). Skipped, with a note, without that variable.
#[test]
fn crosscheck_on_two_drivers_passes() {
    // Empty counts as unset: .ci/second-driver prints nothing when it could not fetch the driver.
    let Some(second) = std::env::var("ASHLIGHT_SECOND_ICD").ok().filter(|v| !v.is_empty()) else {
        eprintln!(
            "note: crosscheck_on_two_drivers_passes skipped: set ASHLIGHT_SECOND_ICD to a second Vulkan ICD json"
        );
        return;
    };
    let first = std::fs::read_dir("/usr/share/vulkan/icd.d")
        .expect("/usr/share/vulkan/icd.d")
        .map(|e| e.unwrap().path())
        .find(|p| p.file_name().unwrap().to_string_lossy().starts_with("lvp_icd"))
        .expect("the system lavapipe ICD json");
    let icds = format!("{}:{second}", first.display());
    let dir = common::temp_dir("crosscheck");
    let o = Command::new(env!("CARGO_BIN_EXE_ashlight"))
        .args(["crosscheck", "--devices", "0,1", "--res", "64x64", "--spp", "128", "-o", dir.to_str().unwrap()])
        .env("VK_ICD_FILENAMES", &icds)
        .env("ASHLIGHT_VALIDATION", "1")
        .output()
        .unwrap();
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "VK_ICD_FILENAMES={icds}:\n{t}");
    assert!(t.contains("verdict: PASS"), "{t}");
    assert!(Image::read_exr(&dir.join("b.exr")).is_ok());
}
