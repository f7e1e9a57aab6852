//! The measuring commands end to end: `bench` writes every field its README schema documents, with
//! sane values; `converge` writes a CSV whose errors fall with spp, the chart as PNG and SVG, and the
//! equal-time / equal-error tables.

mod common;

use std::process::Command;

fn ashlight(args: &[&str]) -> (String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_ashlight")).args(args).env("ASHLIGHT_VALIDATION", "1").output().unwrap();
    let (stdout, stderr) =
        (String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned());
    assert!(out.status.success(), "ashlight {args:?} failed:\n{stderr}");
    (stdout, stderr)
}

/// The JSON paths the README documents for bench reports (the rows of its schema table).
fn documented_fields() -> Vec<String> {
    let readme = std::fs::read_to_string(common::repo_root().join("README.md")).unwrap();
    let start = readme.find("<!-- bench-schema -->").expect("README has the bench schema table");
    let end = readme.find("<!-- /bench-schema -->").unwrap();
    readme[start..end]
        .lines()
        .filter_map(|l| l.strip_prefix("| `").and_then(|r| r.split('`').next()).map(str::to_string))
        .collect()
}

fn lookup<'a>(v: &'a serde_json::Value, path: &str) -> Option<&'a serde_json::Value> {
    path.split('.').try_fold(v, |v, key| if key == "[]" { v.get(0) } else { v.get(key) })
}

#[test]
fn bench_json_has_every_documented_field() {
    let dir = common::temp_dir("bench");
    let json_path = dir.join("bench.json");
    let (table, _) = ashlight(&[
        "bench",
        "--frames",
        "6",
        "--warmup",
        "2",
        "--spp-per-frame",
        "2",
        "--res",
        "32x24",
        "--json",
        json_path.to_str().unwrap(),
    ]);
    assert!(table.contains("median") && table.contains("Msamples/s"), "{table}");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json_path).unwrap()).unwrap();
    let fields = documented_fields();
    assert!(fields.len() > 30, "schema table too short: {fields:?}");
    for f in &fields {
        assert!(lookup(&v, f).is_some(), "bench JSON lacks documented field {f}");
    }
    assert_eq!(v["schema"], "ashlight-bench/1");
    assert_eq!(v["frames"].as_array().unwrap().len(), 6, "warm-up frames are excluded");
    assert_eq!(v["scene"]["triangles"], 36);
    assert!(v["scene"]["features"].as_array().unwrap().iter().any(|f| f == "emissive-triangles"));
    assert!(v["scene"]["glsl_compile_ms"].as_f64().unwrap() > 0.0);
    assert!(!v["device"]["name"].as_str().unwrap().is_empty());
    assert_eq!(v["device"]["texel_access"], "storage", "lavapipe is a CPU device");
    assert!(!v["git_revision"].as_str().unwrap().is_empty());
    // Every camera ray is counted: width * height * spp per frame * frames.
    assert_eq!(v["rays"]["camera"], 32 * 24 * 2 * 6);
    assert!(v["rays"]["per_sample"].as_f64().unwrap() > 1.0);
    assert!(v["msamples_per_s"].as_f64().unwrap() > 0.0 && v["mrays_per_s"].as_f64().unwrap() > 0.0);
    for summary in ["gpu_ms", "wall_ms"] {
        let s = &v[summary];
        let get = |k: &str| s[k].as_f64().unwrap();
        assert!(get("min") > 0.0, "{summary}");
        assert!(
            get("min") <= get("median")
                && get("median") <= get("p95")
                && get("p95") <= get("p99")
                && get("p99") <= get("max"),
            "{summary}: {s}"
        );
        assert!(get("min") <= get("mean") && get("mean") <= get("max"));
    }
    assert_eq!(v["nonfinite_samples"], 0);
}

#[test]
fn converge_errors_fall_with_spp_and_chart_is_written() {
    let dir = common::temp_dir("converge");
    // A 32x32 reference: the Mitsuba reference box-downsampled (exact for a box filter).
    let reference = common::cornell_reference();
    let ref_path = dir.join("ref32.exr");
    common::downsample(&reference, 8).write_exr(&ref_path).unwrap();
    let out = dir.join("out");
    let (tables, _) = ashlight(&[
        "converge",
        "--ref",
        ref_path.to_str().unwrap(),
        "--variants",
        "all",
        "--max-spp",
        "64",
        "--point",
        "Mitsuba 3 llvm (256x256),1.18,0.00434",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(tables.contains("equal time") && tables.contains("equal error"), "{tables}");
    let csv = std::fs::read_to_string(out.join("converge.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), "variant,spp,wall_s,gpu_s,relmse,rmse_clamped");
    let rows: Vec<Vec<String>> = lines.map(|l| l.split(',').map(str::to_string).collect()).collect();
    for v in ashlight::converge::VARIANTS {
        let series: Vec<(u32, f64, f64)> = rows
            .iter()
            .filter(|r| r[0] == v.name)
            .map(|r| (r[1].parse().unwrap(), r[2].parse().unwrap(), r[4].parse().unwrap()))
            .collect();
        let spps: Vec<u32> = series.iter().map(|s| s.0).collect();
        assert_eq!(spps, vec![1, 2, 4, 8, 16, 32, 64], "{}: doubling series", v.name);
        assert!(series.windows(2).all(|w| w[1].1 >= w[0].1), "{}: cumulative time must not decrease", v.name);
        let (first, last) = (series[0].2, series[6].2);
        // relMSE of an unbiased estimator falls as 1/spp: 64x over the series. Require 8x for the
        // variants with light sampling and 2x for BSDF-only (its fireflies make relMSE erratic);
        // biased variants stall at their bias, so only require a fall.
        let need = match (v.bias, v.name) {
            (Some(_), _) => 1.0,
            (None, "bsdf-only") => 2.0,
            (None, _) => 8.0,
        };
        eprintln!("{:<13} relMSE {first:.4} at 1 spp -> {last:.5} at 64 spp ({:.1}x)", v.name, first / last);
        assert!(last * need < first, "{}: relMSE {first} -> {last} does not fall {need}x", v.name);
    }
    for (f, magic) in [("converge.png", &b"\x89PNG"[..]), ("converge.svg", &b"<svg"[..])] {
        let bytes = std::fs::read(out.join(f)).unwrap();
        assert!(bytes.len() > 2000, "{f} is too small");
        assert!(bytes.windows(magic.len()).take(200).any(|w| w == magic), "{f} is not a {f} file");
    }
}

/// `profile` runs every memory-access kernel and the stage profile with validation on; the stage
/// shares it prints cover the whole sample loop (they sum to 100 % up to rounding), and the traversal
/// counters are plausible for the default scene through the CWBVH (every ray tests at least one
/// triangle or node); through the inline traversal, which the default scene gets by default on a CPU
/// device, it says there are no such counters.
#[test]
fn profile_prints_the_access_table_and_stage_shares() {
    let args = ["profile", "--repeats", "1", "--res", "32x32", "--spp-per-frame", "1"];
    let (stdout, _) = ashlight(&[&args[..], &["--traversal", "cwbvh"]].concat());
    for kind in ["storage buffer", "uniform buffer", "uniform texel buffer", "shared memory", "local array (scratch)"] {
        assert_eq!(
            stdout.lines().filter(|l| l.starts_with(kind)).count(),
            2,
            "no uniform and per-lane row for {kind}:\n{stdout}"
        );
    }
    // (A device without VK_KHR_shader_clock prints "megakernel stages: skipped (...)".)
    if stdout.contains("megakernel stages: skipped") {
        return;
    }
    // A stage row's share: its last number, before the '%'.
    let percent =
        |l: &str| -> Option<f64> { l.trim_end().trim_end_matches('%').split_whitespace().last()?.parse().ok() };
    let check_shares = |stdout: &str| {
        let shares: Vec<f64> = stdout
            .lines()
            .filter(|l| l.trim_end().ends_with('%') && l.starts_with("  ") && !l.contains("occupancy"))
            .filter(|l| !l.contains("of which")) // a part of the row above
            .filter_map(percent)
            .collect();
        assert_eq!(shares.len(), 9, "expected 9 exclusive stage shares:\n{stdout}");
        let total: f64 = shares.iter().sum();
        assert!((total - 100.0).abs() < 0.5, "stage shares sum to {total} %:\n{stdout}");
        let share_of = |name: &str| -> f64 {
            let line = stdout.lines().find(|l| l.contains(name)).unwrap_or_else(|| panic!("no {name} row:\n{stdout}"));
            percent(line).unwrap_or_else(|| panic!("no share in {line:?}"))
        };
        let camera = share_of("of which camera rays");
        assert!(camera > 0.0 && camera <= share_of("closest-hit traversal"), "camera rays' part {camera} %:\n{stdout}");
    };
    check_shares(&stdout);
    let line = stdout.lines().find(|l| l.contains("traversal per ray")).expect("traversal counters");
    let nums: Vec<f64> =
        line.split(|c: char| !(c.is_ascii_digit() || c == '.')).filter_map(|t| t.parse().ok()).collect();
    assert!(nums[0] + nums[1] > 0.5, "implausible traversal counters: {line}");

    let (stdout, _) = ashlight(&args);
    assert!(stdout.contains("features emissive-triangles, inline-triangles)"), "{stdout}");
    check_shares(&stdout);
    let line = stdout.lines().find(|l| l.contains("traversal per ray")).expect("traversal counters");
    assert!(line.contains("every triangle tested"), "{line}");
}
