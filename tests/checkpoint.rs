//! `render --checkpoint` / `--resume`: a render stopped part way (by its spp, by SIGKILL after a
//! checkpoint, or by SIGINT/SIGTERM at random moments) and resumed ends bit-identical to the
//! uninterrupted render, with and without layers; a checkpoint of another render, or without raw
//! sums, is refused naming the option.
//!
//! Every render here uses one sample per dispatch (`--dispatch-seconds 1e-9`), so a stop lands
//! between many short dispatches. (These tests first found the image depending on the dispatch
//! chunking at 512+ spp per dispatch; the cause was llvmpipe's per-invocation loop budget, now capped
//! and guarded: tests/determinism.rs.)

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use ashlight::checkpoint::{sum_channels, Checkpoint};
use ashlight::output::Image;

use common::run_ashlight as ashlight;

fn ok(args: &[&str]) -> String {
    let o = ashlight(args);
    let t = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "ashlight {args:?}:\n{t}");
    t
}

fn err(args: &[&str]) -> String {
    let o = ashlight(args);
    let t = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!o.status.success(), "ashlight {args:?} should fail:\n{t}");
    t
}

/// One sample per dispatch (module comment).
const ONE_SAMPLE: &str = "--dispatch-seconds=1e-9";

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn resumed_renders_are_bit_identical_to_uninterrupted_ones() {
    let dir = common::temp_dir("checkpoint-resume");
    for aov in [false, true] {
        let extra: &[&str] = if aov { &["--aov"] } else { &[] };
        let (full, part, resumed) = (dir.join("full.exr"), dir.join("part.exr"), dir.join("resumed.exr"));
        let run = |spp: &str, out: &Path, more: &[&str]| {
            let mut args = vec!["render", "--res", "24x16", "--seed", "5", "--spp", spp, "-o", s(out), ONE_SAMPLE];
            args.extend_from_slice(extra);
            args.extend_from_slice(more);
            ok(&args)
        };
        run("9", &full, &["--checkpoint", "1000"]);
        run("3", &part, &["--checkpoint", "1000"]);
        let t = run("9", &resumed, &["--resume", s(&part)]);
        assert!(t.contains("resuming") && t.contains("at 3 of 9 spp"), "{t}");
        let (a, b) = (std::fs::read(&full).unwrap(), std::fs::read(&resumed).unwrap());
        assert!(a == b, "aov {aov}: the resumed EXR differs from the uninterrupted one");
        assert_eq!(
            std::fs::read(full.with_extension("png")).unwrap(),
            std::fs::read(resumed.with_extension("png")).unwrap()
        );

        // Why the raw sums: at 3 spp the mean times the spp gives other bits for some pixel-channels
        // (at a power of two it is exact).
        let cp = Checkpoint::read(&part).unwrap();
        let n = cp.image.pixels.len() * 3;
        let differ = (0..n)
            .filter(|&k| (cp.image.pixels[k / 3][k % 3] * 3.0).to_bits() != cp.sums[k / 3][k % 3].to_bits())
            .count();
        eprintln!("aov {aov}: mean x spp differs from the raw sum in {differ} of {n} pixel-channels at 3 spp");
        if !aov {
            assert!(differ > 0, "expected some pixel-channels where mean x 3 is not the sum");
        }
    }
}

#[test]
fn a_killed_render_leaves_a_checkpoint_that_resumes_bit_identically() {
    let dir = common::temp_dir("checkpoint-kill");
    let out = dir.join("long.exr");
    let mut child = Command::new(env!("CARGO_BIN_EXE_ashlight"))
        .args(["render", "--res", "16x16", "--spp", "1000000", "--checkpoint", "0.3", ONE_SAMPLE])
        .args(["-o", s(&out)])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait for a checkpoint, then a little more so the kill may land mid-write of the next one.
    let deadline = Instant::now() + Duration::from_secs(60);
    while !out.exists() {
        assert!(Instant::now() < deadline, "no checkpoint within 60 s");
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(700));
    child.kill().unwrap(); // SIGKILL: no handler runs
    child.wait().unwrap();
    let cp = Checkpoint::read(&out).expect("the checkpoint left by a killed render is a complete file");
    let k = cp.image.spp.unwrap();
    assert!(k > 0 && k < 1_000_000, "{k}");
    let target = (k + 3).to_string();
    let resumed = dir.join("resumed.exr");
    ok(&["render", "--res", "16x16", "--spp", &target, "--resume", s(&out), "-o", s(&resumed), ONE_SAMPLE]);
    let full = dir.join("full.exr");
    ok(&["render", "--res", "16x16", "--spp", &target, "--checkpoint", "1000", "-o", s(&full), ONE_SAMPLE]);
    assert!(
        std::fs::read(&full).unwrap() == std::fs::read(&resumed).unwrap(),
        "killed at {k} spp, resumed to {target}"
    );
    eprintln!("killed after a checkpoint at {k} spp; resumed to {target} spp bit-identically");
}

/// SIGINT (Ctrl-C) and SIGTERM (a batch system's stop) at random moments of a checkpointed render: the
/// render stops, writes what it has with its raw sums, and resuming that file to a few more samples
/// gives the bit-identical image of an uninterrupted render to the same spp. The moments are drawn
/// from a seeded generator (uniform over 0-1.5 s after the first checkpoint appears, so they land
/// between dispatches, inside dispatches and inside checkpoint writes); each trial prints its delay
/// and the spp it stopped at.
#[test]
fn renders_stopped_by_sigint_or_sigterm_at_random_moments_resume_bit_identically() {
    use rand::{Rng, SeedableRng};
    let dir = common::temp_dir("checkpoint-signals");
    let mut rng = rand::rngs::StdRng::seed_from_u64(0x5161);
    for (trial, signal) in ["-INT", "-TERM", "-INT", "-TERM"].into_iter().enumerate() {
        let out = dir.join(format!("stopped{trial}.exr"));
        let child = Command::new(env!("CARGO_BIN_EXE_ashlight"))
            .args(["render", "--res", "16x16", "--spp", "1000000", "--checkpoint", "0.2", ONE_SAMPLE])
            .args(["-o", s(&out)])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let deadline = Instant::now() + Duration::from_secs(60);
        while !out.exists() {
            assert!(Instant::now() < deadline, "no checkpoint within 60 s");
            std::thread::sleep(Duration::from_millis(10));
        }
        let delay = Duration::from_secs_f64(rng.random_range(0.0..1.5));
        std::thread::sleep(delay);
        let status = Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
        assert!(status.success());
        let stopped = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&stopped.stderr);
        assert!(stopped.status.success(), "kill {signal} after {delay:?}: {stderr}");
        let cp = Checkpoint::read(&out).unwrap_or_else(|e| panic!("kill {signal} after {delay:?}: {e:#}"));
        let k = cp.image.spp.unwrap();
        assert!(k > 0 && k < 1_000_000, "{k}");
        assert!(stderr.contains(&format!("wrote the {k} spp")), "{stderr}");
        let target = (k + 2).to_string();
        let resumed = dir.join(format!("resumed{trial}.exr"));
        ok(&["render", "--res", "16x16", "--spp", &target, "--resume", s(&out), "-o", s(&resumed), ONE_SAMPLE]);
        let full = dir.join(format!("full{trial}.exr"));
        ok(&["render", "--res", "16x16", "--spp", &target, "--checkpoint", "1000", "-o", s(&full), ONE_SAMPLE]);
        assert!(
            std::fs::read(&full).unwrap() == std::fs::read(&resumed).unwrap(),
            "kill {signal} after {delay:?} at {k} spp, resumed to {target}: differs from the uninterrupted render"
        );
        eprintln!(
            "kill {signal} {:.3} s after the first checkpoint: stopped at {k} spp, resumed to {target} bit-identically",
            delay.as_secs_f64()
        );
    }
}

#[test]
fn checkpoints_of_other_renders_are_refused() {
    let dir = common::temp_dir("checkpoint-refuse");
    let part = dir.join("part.exr");
    let o = dir.join("out.exr");
    ok(&["render", "--res", "16x16", "--spp", "2", "--checkpoint", "1000", "-o", s(&part)]);
    // `render --resume part.exr -o out.exr` with --res 16x16 --spp 4 unless the case sets them.
    let resume = |more: &[&str]| {
        let mut args = vec!["render", "--resume", s(&part), "-o", s(&o)];
        for (flag, default) in [("--res", "16x16"), ("--spp", "4")] {
            if !more.contains(&flag) {
                args.extend([flag, default]);
            }
        }
        args.extend_from_slice(more);
        err(&args)
    };
    let mut doc: serde_json::Value = serde_json::from_slice(ashlight::scene::DEFAULT_SCENE_GLTF).unwrap();
    doc["materials"][1]["pbrMetallicRoughness"]["baseColorFactor"][1] = serde_json::json!(0.9);
    let other = dir.join("other.gltf");
    std::fs::write(&other, serde_json::to_vec(&doc).unwrap()).unwrap();
    for (more, needles) in [
        (vec!["--seed", "1"], vec!["--resume", "seed 0 but this render 1"]),
        (vec!["--res", "16x8"], vec!["resolution 16x16 but this render 16x8"]),
        (vec!["--spp-offset", "8"], vec!["--spp-offset 0 but this render 8"]),
        (vec![s(&other)], vec!["scene default:", "other.gltf:"]),
        (vec!["--max-depth", "3"], vec!["estimator settings", "maxDepth=3"]),
        (vec!["--sampler", "independent"], vec!["estimator settings", "sampler=sobol"]),
        (vec!["--aov"], vec!["layers (--aov) false but this render true"]),
        (vec!["--spp", "2"], vec!["already holds 2 spp"]),
    ] {
        let t = resume(&more);
        for n in &needles {
            assert!(t.contains(n), "{more:?}: no {n:?} in:\n{t}");
        }
    }
    assert!(!o.exists(), "a refused resume wrote {}", o.display());
    // A file without raw sums, and one whose sums belong to another render.
    let plain = dir.join("plain.exr");
    ok(&["render", "--res", "16x16", "--spp", "2", "-o", s(&plain)]);
    let t = err(&["render", "--res", "16x16", "--spp", "4", "--resume", s(&plain), "-o", s(&o)]);
    assert!(t.contains("no raw sums") && t.contains("plain.exr"), "{t}");
    let cp = Checkpoint::read(&part).unwrap();
    let mut wrong = cp.sums.clone();
    wrong[17][1] *= 1.5;
    let forged = dir.join("forged.exr");
    cp.image.write_exr_with_layers(&forged, &sum_channels(&wrong, None)).unwrap();
    let t = err(&["render", "--res", "16x16", "--spp", "4", "--resume", s(&forged), "-o", s(&o)]);
    assert!(t.contains("do not match the image at pixel (1, 1)"), "{t}");
    let _ = Image::read_exr(&part).unwrap();
}
