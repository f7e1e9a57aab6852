//! The command line end to end: render + PNG, shard and merge, Ctrl-C keeping the accumulated
//! samples, `devices`. Every render runs with the validation layer (`--validation` makes the command
//! fail on any validation message).

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use ashlight::output::Image;

fn ashlight() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ashlight"));
    c.env("ASHLIGHT_VALIDATION", "1");
    c
}

fn run_ok(args: &[&str]) -> String {
    let out = ashlight().args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "ashlight {args:?} failed:\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    String::from_utf8_lossy(&out.stdout).into_owned() + &stderr
}

#[test]
fn devices_lists_the_driver() {
    let out = run_ok(&["devices"]);
    assert!(out.contains("driver"), "{out}");
    assert!(out.contains("Vulkan 1."), "{out}");
}

#[test]
fn render_writes_exr_and_png_with_summary() {
    let dir = common::temp_dir("cli-render");
    let exr = dir.join("img.exr");
    let out =
        run_ok(&["render", "--res", "24x16", "--spp", "3", "--seed", "9", "--verbose", "-o", exr.to_str().unwrap()]);
    assert!(out.contains("megakernel features: emissive-triangles, vertex-normals"), "{out}");
    assert!(out.contains("Msamples/s"), "{out}");
    let img = Image::read_exr(&exr).unwrap();
    assert_eq!((img.width, img.height, img.spp, img.seed), (24, 16, Some(3), Some(9)));
    let png = std::fs::read(dir.join("img.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}

#[test]
fn shards_merge_on_the_command_line() {
    let dir = common::temp_dir("cli-merge");
    let p = |n: &str| dir.join(n).to_str().unwrap().to_string();
    run_ok(&["render", "--res", "16x16", "--spp", "4", "-o", &p("full.exr")]);
    run_ok(&["render", "--res", "16x16", "--spp", "2", "-o", &p("a.exr")]);
    run_ok(&["render", "--res", "16x16", "--spp", "2", "--spp-offset", "2", "-o", &p("b.exr")]);
    run_ok(&["merge", &p("a.exr"), &p("b.exr"), "-o", &p("m.exr")]);
    let (full, merged) = (
        Image::read_exr(dir.join("full.exr").as_path()).unwrap(),
        Image::read_exr(dir.join("m.exr").as_path()).unwrap(),
    );
    assert_eq!(merged.spp, Some(4));
    for (a, b) in full.pixels.iter().zip(&merged.pixels) {
        for c in 0..3 {
            assert!((a[c] - b[c]).abs() <= 1e-5 * a[c].abs().max(1e-3), "{a:?} vs {b:?}");
        }
    }
    // Overlapping ranges would count samples twice: refused.
    let out = ashlight().args(["merge", &p("a.exr"), &p("a.exr"), "-o", &p("bad.exr")]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("overlaps"));
}

#[test]
fn ctrl_c_writes_the_samples_accumulated_so_far() {
    let dir = common::temp_dir("cli-ctrlc");
    let exr = dir.join("partial.exr");
    // Far more samples than can finish; short dispatches so the interrupt is seen quickly.
    let mut child = ashlight()
        .args([
            "render",
            "--res",
            "32x32",
            "--spp",
            "1000000",
            "--dispatch-seconds",
            "0.05",
            "-o",
            exr.to_str().unwrap(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(3));
    let status = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let deadline = Instant::now() + Duration::from_secs(60);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            child.kill().unwrap();
            panic!("the render did not stop within 60 s of Ctrl-C");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("interrupted: wrote the"), "{stderr}");
    let img = Image::read_exr(&exr).unwrap();
    let spp = img.spp.unwrap();
    assert!(spp > 0 && spp < 1_000_000, "partial render holds {spp} spp");
    assert!(
        stderr.contains(&format!("wrote the {spp} spp")),
        "the message must give the spp the file holds:\n{stderr}"
    );
    assert!(img.mean()[0] > 0.0);
}
