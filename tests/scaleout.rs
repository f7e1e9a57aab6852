//! The scale-out recipe (`assets/scaleout/`): one image from many shards rendered by a batch engine.
//! - `run-local.sh 4 4 --res 32x32` (the per-index command as local processes, then `merge`) gives
//!   the single 16-spp render up to float rounding: relative difference <= 1e-5, as in
//!   tests/determinism.rs (each shard mean is rounded once, the merge once more; a wrong offset or an
//!   unweighted merge errs by far more);
//! - the Slurm script passes `bash -n`, and run as array tasks 0..3 (SLURM_ARRAY_TASK_ID set by hand)
//!   plus its merge step gives the same final image as the local runner, bit for bit;
//! - the Kubernetes manifest has the keys an Indexed Job and its merge Job need (checked as text:
//!   no YAML parser is a dependency, and python3 with PyYAML is not guaranteed), no tabs, and its
//!   shard command, run by /bin/sh with JOB_COMPLETION_INDEX set, renders the right sample range.

mod common;

use std::path::Path;
use std::process::Command;

use ashlight::output::Image;

const BIN: &str = env!("CARGO_BIN_EXE_ashlight");

fn scaleout(file: &str) -> std::path::PathBuf {
    common::repo_root().join("assets/scaleout").join(file)
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.env("ASHLIGHT_VALIDATION", "1").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{cmd:?} failed:\n{text}");
    assert!(!text.contains("panicked"), "{text}");
    text
}

fn worst_relative_difference(a: &Image, b: &Image) -> f32 {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let mut worst = 0.0f32;
    for (m, f) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            worst = worst.max((m[c] - f[c]).abs() / f[c].abs().max(1e-3));
        }
    }
    worst
}

#[test]
fn local_runner_merges_to_the_single_render() {
    let dir = common::temp_dir("scaleout-local");
    let out = dir.join("local");
    let log = run(Command::new("bash")
        .arg(scaleout("run-local.sh"))
        .args(["4", "4", "--res", "32x32"])
        .env("ASHLIGHT", BIN)
        .env("SEED", "5")
        .env("JOBS", "2")
        .env("OUT", &out));
    assert!(log.contains("4 shards x 4 spp merged"), "{log}");
    let full_path = dir.join("full.exr");
    run(Command::new(BIN).args(["render", "--res", "32x32", "--spp", "16", "--seed", "5", "-o"]).arg(&full_path));
    let merged = Image::read_exr(&out.join("final.exr")).unwrap();
    let full = Image::read_exr(&full_path).unwrap();
    assert_eq!((merged.spp, merged.seed, merged.spp_offset.unwrap_or(0)), (Some(16), Some(5), 0));
    for i in 0..4u64 {
        let s = Image::read_exr(&out.join(format!("shard_{i}.exr"))).unwrap();
        assert_eq!((s.spp, s.spp_offset.unwrap_or(0)), (Some(4), 4 * i), "shard {i}");
    }
    let worst = worst_relative_difference(&merged, &full);
    eprintln!("run-local.sh 4 x 4 spp merged vs one 16-spp render: worst relative difference {worst:.2e}");
    assert!(worst <= 1e-5, "merged shards differ from the single render by {worst}");
    assert!(merged.pixels != Image::read_exr(&out.join("shard_0.exr")).unwrap().pixels);

    // A failing shard stops the recipe before the merge, with the shard's error.
    let bad = dir.join("bad");
    let o = Command::new("bash")
        .arg(scaleout("run-local.sh"))
        .args(["2", "1", "--res", "0x4"])
        .env("ASHLIGHT", BIN)
        .env("OUT", &bad)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("shard 0 failed") && err.contains("not merging"), "{err}");
    assert!(!bad.join("final.exr").exists());

    // The Slurm script, as the array's tasks and then its merge step, on the same settings.
    let slurm = scaleout("slurm-array.sh");
    run(Command::new("bash").arg("-n").arg(&slurm));
    let work = dir.join("slurm");
    let env = |c: &mut Command| {
        c.env("ASHLIGHT", BIN).env("SHARDS", "4").env("SPP", "4").env("SEED", "5").env("WORKDIR", &work);
    };
    for i in 0..4 {
        let mut c = Command::new("bash");
        c.arg(&slurm).args(["--res", "32x32"]).env("SLURM_ARRAY_TASK_ID", i.to_string());
        env(&mut c);
        run(&mut c);
    }
    let mut c = Command::new("bash");
    c.arg(&slurm).arg("merge");
    env(&mut c);
    run(&mut c);
    let slurm_final = Image::read_exr(&work.join("final.exr")).unwrap();
    assert!(slurm_final.pixels == merged.pixels, "the Slurm recipe's image differs from the local runner's");
    run(Command::new("bash").arg("-n").arg(scaleout("run-local.sh")));
}

#[test]
fn kubernetes_manifest_is_an_indexed_job_with_a_merge_step() {
    let path = scaleout("k8s-indexed-job.yaml");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(!text.contains('\t'), "YAML forbids tabs for indentation");
    let docs: Vec<&str> = text.split("\n---\n").collect();
    assert_eq!(docs.len(), 3, "a PersistentVolumeClaim, the shard Job and the merge Job");
    for (doc, kind) in docs.iter().zip(["PersistentVolumeClaim", "Job", "Job"]) {
        let top: Vec<&str> = doc.lines().filter(|l| !l.starts_with([' ', '#']) && !l.is_empty()).collect();
        assert!(top.contains(&format!("kind: {kind}").as_str()), "expected kind {kind}:\n{doc}");
        assert!(top.iter().any(|l| l.starts_with("apiVersion: ")) && doc.contains("metadata:\n  name: "), "{doc}");
        assert!(top.contains(&"spec:"), "{doc}");
    }
    let value = |doc: &str, key: &str| -> String {
        let line =
            doc.lines().find(|l| l.trim_start().starts_with(&format!("{key}:"))).unwrap_or_else(|| panic!("no {key}"));
        let v = line.split_once(':').unwrap().1;
        v.split('#').next().unwrap().trim().trim_matches('"').to_string()
    };
    let (shards, merge) = (docs[1], docs[2]);
    assert_eq!(value(shards, "apiVersion"), "batch/v1");
    assert_eq!(value(shards, "completionMode"), "Indexed");
    assert_eq!(value(shards, "restartPolicy"), "Never");
    let n: u32 = value(shards, "completions").parse().unwrap();
    assert!(value(shards, "parallelism").parse::<u32>().unwrap() <= n);
    assert_eq!(value(merge, "value").parse::<u32>().unwrap(), n, "the merge waits for as many shards as completions");
    assert!(merge.contains("initContainers:") && merge.contains("claimName: ashlight-scaleout"));
    assert!(shards.contains("claimName: ashlight-scaleout"));
    for key in ["template:", "containers:", "command:", "args:", "volumeMounts:", "mountPath: /work"] {
        assert!(shards.contains(key) && merge.contains(key), "{key}");
    }
    assert!(merge.contains("ashlight merge /work/shard_*.exr -o /work/final.exr"), "{merge}");

    // The shard command as /bin/sh runs it (the folded `>-` scalar joins its lines with spaces),
    // with /work moved to a temporary folder and the ashlight binary on PATH, for index 2 at 1 spp.
    let folded: Vec<&str> = shards
        .lines()
        .skip_while(|l| l.trim() != "- >-")
        .skip(1)
        .take_while(|l| l.starts_with("              "))
        .map(str::trim)
        .collect();
    let command = folded.join(" ");
    assert!(command.contains("--spp-offset $((JOB_COMPLETION_INDEX*SPP)) --spp $SPP --seed $SEED"), "{command}");
    let dir = common::temp_dir("scaleout-k8s");
    let command = command.replace("/work/", &format!("{}/", dir.display())).replace("--res 256x256", "--res 16x16");
    let bin_dir = Path::new(BIN).parent().unwrap();
    let path = format!("{}:{}", bin_dir.display(), std::env::var("PATH").unwrap_or_default());
    run(Command::new("/bin/sh")
        .args(["-c", &command])
        .env("PATH", path)
        .env("JOB_COMPLETION_INDEX", "2")
        .env("SPP", "1")
        .env("SEED", "3"));
    let shard = Image::read_exr(&dir.join("shard_2.exr")).unwrap();
    assert_eq!((shard.width, shard.spp, shard.spp_offset, shard.seed), (16, Some(1), Some(2), Some(3)));
}
