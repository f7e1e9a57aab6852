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
    // The box is flat-shaded: its NORMALs are its faces' normals, so no interpolated normals. Its 36
    // triangles are few enough for the inline traversal, which a CPU device picks by default.
    assert!(out.contains("megakernel features: emissive-triangles, inline-triangles\n"), "{out}");
    assert!(out.contains("traversal: every triangle tested, its data compiled into the kernel (36 triangles; at most 64 on this device) (--traversal auto)\n"), "{out}");
    assert!(
        out.contains("scene tables: materials and light records compiled into the kernel (--scene-tables auto)\n"),
        "{out}"
    );
    // lavapipe is a CPU device: its scene data are storage texel buffers unless asked otherwise.
    assert!(out.contains("scene data: storage texel buffers (imageLoad) (--texel-access auto)\n"), "{out}");
    assert!(out.contains("Msamples/s"), "{out}");
    let img = Image::read_exr(&exr).unwrap();
    assert_eq!((img.width, img.height, img.spp, img.seed), (24, 16, Some(3), Some(9)));
    let png = std::fs::read(dir.join("img.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");

    // The same render with one option more: its --verbose output and image.
    let variant = |name: &str, option: &[&str]| {
        let exr = dir.join(format!("{name}.exr"));
        let mut args = vec!["render", "--res", "24x16", "--spp", "3", "--seed", "9", "--verbose"];
        args.extend_from_slice(option);
        args.extend_from_slice(&["-o", exr.to_str().unwrap()]);
        let out = run_ok(&args);
        (out, Image::read_exr(&exr).unwrap())
    };

    // The GPUs' way of reading them, asked for: the same image, bit for bit.
    let (out, sampled) = variant("sampled", &["--texel-access", "sampled"]);
    assert!(out.contains("scene data: uniform texel buffers (texelFetch)\n"), "{out}");
    assert!(sampled.pixels == img.pixels, "--texel-access sampled changed the image");

    // The CWBVH, asked for: the same hits (tests/bvh_twin.rs: the same t to the bit; only a tie
    // between two triangles could name another, and none occurs here), so the same image.
    let (out, cwbvh) = variant("cwbvh", &["--traversal", "cwbvh"]);
    assert!(out.contains("megakernel features: emissive-triangles\n"), "{out}");
    assert!(out.contains("traversal: the CWBVH (3 nodes)\n"), "{out}");
    assert!(cwbvh.pixels == img.pixels, "--traversal cwbvh changed the image");
    let (out, buffers) = variant("buffers", &["--traversal", "cwbvh", "--scene-tables", "buffers"]);
    assert!(out.contains("scene tables: materials and light records read from buffers\n"), "{out}");
    assert!(buffers.pixels == img.pixels, "--scene-tables buffers changed the image");
}

#[test]
fn render_verbose_describes_density_grids() {
    let dir = common::temp_dir("cli-grid");
    let scene = common::repo_root().join("assets/media/grids/cornell_cloud.gltf");
    let exr = dir.join("img.exr");
    let out = run_ok(&[
        "render",
        scene.to_str().unwrap(),
        "--res",
        "8x8",
        "--spp",
        "1",
        "--verbose",
        "-o",
        exr.to_str().unwrap(),
    ]);
    // cloud.vdb: 37 x 37 x 34 active voxels plus the border, a uniform-scale map, background 0.
    assert!(
        out.contains("cloud.vdb: 39x39x36 voxels (with the border)") && out.contains("background 0, scale map"),
        "{out}"
    );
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
    interrupted_render_writes_its_samples("-INT");
}

/// SIGTERM (a batch system's or `kill`'s stop) is handled as Ctrl-C is.
#[test]
fn sigterm_writes_the_samples_accumulated_so_far() {
    interrupted_render_writes_its_samples("-TERM");
}

fn interrupted_render_writes_its_samples(signal: &str) {
    let dir = common::temp_dir(&format!("cli-signal{signal}"));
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
    let status = Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let deadline = Instant::now() + Duration::from_secs(60);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            child.kill().unwrap();
            panic!("the render did not stop within 60 s of kill {signal}");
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

fn run_err(args: &[&str]) -> String {
    let out = ashlight().args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "ashlight {args:?} should have failed:\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    stderr
}

#[test]
fn merge_refuses_shards_of_different_renders() {
    let dir = common::temp_dir("cli-merge-mismatch");
    let p = |n: &str| dir.join(n).to_str().unwrap().to_string();
    // The default scene saved as a file under another name: the same content, so the same scene hash.
    let copy = dir.join("copy-of-cornell.gltf");
    std::fs::write(&copy, ashlight::scene::DEFAULT_SCENE_GLTF).unwrap();
    // The same scene with one material changed.
    let mut doc: serde_json::Value = serde_json::from_slice(ashlight::scene::DEFAULT_SCENE_GLTF).unwrap();
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"][0] = serde_json::json!(0.5);
    let other = dir.join("other.gltf");
    std::fs::write(&other, serde_json::to_vec(&doc).unwrap()).unwrap();

    run_ok(&["render", "--res", "16x16", "--spp", "2", "-o", &p("a.exr")]);
    let shard = |name: &str, extra: &[&str]| {
        let mut args = vec!["render", "--spp", "2", "--spp-offset", "2"];
        if !extra.contains(&"--res") {
            args.extend(["--res", "16x16"]);
        }
        args.extend_from_slice(extra);
        let out = p(name);
        args.extend(["-o", &out]);
        run_ok(&args);
    };
    shard("same.exr", &[copy.to_str().unwrap()]);
    shard("seed.exr", &["--seed", "5"]);
    shard("res.exr", &["--res", "16x8"]);
    shard("scene.exr", &[other.to_str().unwrap()]);
    shard("depth.exr", &["--max-depth", "3"]);
    shard("background.exr", &["--background", "0.5"]);
    let a = Image::read_exr(&dir.join("a.exr")).unwrap();
    assert!(a.scene.as_deref().unwrap().starts_with("default:"), "{:?}", a.scene);
    assert!(a.estimator.as_deref().unwrap().contains("maxDepth=8"), "{:?}", a.estimator);

    // The same content under another file name merges.
    run_ok(&["merge", &p("a.exr"), &p("same.exr"), "-o", &p("m.exr")]);
    let good = std::fs::read(dir.join("m.exr")).unwrap();
    for (shard, needles) in [
        ("seed.exr", vec!["seed.exr has seed 5", "a.exr has seed 0"]),
        ("res.exr", vec!["res.exr is 16x8", "16x16"]),
        ("scene.exr", vec!["scene.exr was rendered with scene other.gltf:", "default:"]),
        ("depth.exr", vec!["estimator settings", "maxDepth=3", "maxDepth=8"]),
        ("background.exr", vec!["estimator settings", "background=0.5/0.5/0.5"]),
    ] {
        let stderr = run_err(&["merge", &p("a.exr"), &p(shard), "-o", &p("m.exr")]);
        for n in needles {
            assert!(stderr.contains(n), "merge with {shard}: no {n:?} in:\n{stderr}");
        }
        assert!(std::fs::read(dir.join("m.exr")).unwrap() == good, "a refused merge changed m.exr");
    }
}

/// Names in `dir` that look like the temporary files of an atomic write.
fn temporaries(dir: &std::path::Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(ashlight::output::TEMP_MARKER))
        .collect()
}

#[test]
fn outputs_are_replaced_atomically_and_survive_failures() {
    let dir = common::temp_dir("cli-atomic");
    let p = |n: &str| dir.join(n).to_str().unwrap().to_string();
    run_ok(&["render", "--res", "16x16", "--spp", "2", "-o", &p("img.exr")]);
    let (exr, png) = (std::fs::read(dir.join("img.exr")).unwrap(), std::fs::read(dir.join("img.png")).unwrap());
    assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
    // Failures after option parsing (at scene loading, at device choice, in the render setup) leave
    // the earlier image byte for byte.
    let bad_scene = dir.join("broken.gltf");
    std::fs::write(&bad_scene, b"{\"asset\": {\"version\": \"2.0\"}, \"meshes\": ").unwrap();
    let img = p("img.exr");
    for extra in [vec!["--camera", "7"], vec![bad_scene.to_str().unwrap()], vec!["--device", "no-such-device"]] {
        let mut args = vec!["render", "--res", "16x16", "--spp", "4", "--seed", "3", "-o", &img];
        args.extend(extra);
        run_err(&args);
        assert!(std::fs::read(dir.join("img.exr")).unwrap() == exr, "{args:?} changed img.exr");
        assert!(std::fs::read(dir.join("img.png")).unwrap() == png, "{args:?} changed img.png");
    }
    // A render that succeeds replaces both, and no temporary stays behind (nor from merge or bench).
    run_ok(&["render", "--res", "16x16", "--spp", "2", "--seed", "4", "-o", &p("img.exr")]);
    assert!(std::fs::read(dir.join("img.exr")).unwrap() != exr);
    assert_eq!(Image::read_exr(&dir.join("img.exr")).unwrap().seed, Some(4));
    run_ok(&["merge", &p("img.exr"), "-o", &p("merged.exr")]);
    run_ok(&["bench", "--res", "16x16", "--frames", "2", "--warmup", "0", "--json", &p("bench.json")]);
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("bench.json")).unwrap()).unwrap();
    assert_eq!(json["schema"], "ashlight-bench/1");
    assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
}
