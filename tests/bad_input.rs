//! Bad input must give a clear error naming the file and the problem, a non-zero exit, never a panic
//! and never a hang. Every case runs the real binary with `--validation` at a tiny resolution; the
//! glTF files are assembled here, and a positive control proves the assembled files are valid, so
//! each failure is due to the one defect injected.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use base64::Engine as _;
use serde_json::{json, Value};

const TIMEOUT: Duration = Duration::from_secs(120);

// ---------------------------------------------------------------------------------------------
// Running the binary
// ---------------------------------------------------------------------------------------------

/// A fresh, empty folder for one test's inputs and outputs (removed when the test passes).
fn temp_dir(test: &str) -> common::TestDir {
    common::temp_dir(&format!("bad-input-{test}"))
}

struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    args: Vec<String>,
}

impl Run {
    fn context(&self) -> String {
        format!(
            "ashlight {}\nexit: {:?}\n--- stdout ---\n{}\n--- stderr ---\n{}",
            self.args.join(" "),
            self.code,
            self.stdout,
            self.stderr
        )
    }

    fn assert_no_panic(&self) {
        for bad in ["panicked", "RUST_BACKTRACE"] {
            assert!(
                !self.stderr.contains(bad) && !self.stdout.contains(bad),
                "the renderer panicked:\n{}",
                self.context()
            );
        }
    }

    fn assert_ok(&self) {
        self.assert_no_panic();
        assert_eq!(self.code, Some(0), "expected success:\n{}", self.context());
    }

    /// Non-zero exit, no panic, and an error on stderr containing every one of `needles`
    /// (case-insensitive).
    fn assert_error(&self, needles: &[&str]) {
        self.assert_no_panic();
        assert!(matches!(self.code, Some(c) if c != 0), "expected a non-zero exit:\n{}", self.context());
        assert!(self.stderr.contains("error"), "expected an error message on stderr:\n{}", self.context());
        let lower = self.stderr.to_lowercase();
        for n in needles {
            assert!(lower.contains(&n.to_lowercase()), "stderr does not mention {n:?}:\n{}", self.context());
        }
    }
}

/// Run `ashlight` with `args`, output to files in `dir` (so no pipe can fill up), killing it after
/// [`TIMEOUT`].
fn ashlight(dir: &Path, args: &[&str]) -> Run {
    let out_path = dir.join(format!("stdout-{}.txt", unique()));
    let err_path = dir.join(format!("stderr-{}.txt", unique()));
    let mut child = Command::new(env!("CARGO_BIN_EXE_ashlight"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env_remove("RUST_BACKTRACE")
        .env_remove("ASHLIGHT_VALIDATION")
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out_path).unwrap())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .expect("cannot start the ashlight binary");
    let deadline = Instant::now() + TIMEOUT;
    let status = loop {
        match child.try_wait().expect("cannot wait for ashlight") {
            Some(s) => break s,
            None if Instant::now() >= deadline => {
                let _ = child.kill();
                let _ = child.wait();
                panic!(
                    "ashlight {} did not finish within {TIMEOUT:?} (killed); stderr so far:\n{}",
                    args.join(" "),
                    std::fs::read_to_string(&err_path).unwrap_or_default()
                );
            }
            None => std::thread::sleep(Duration::from_millis(20)),
        }
    };
    Run {
        code: status.code(),
        stdout: String::from_utf8_lossy(&std::fs::read(&out_path).unwrap()).into_owned(),
        stderr: String::from_utf8_lossy(&std::fs::read(&err_path).unwrap()).into_owned(),
        args: args.iter().map(|s| s.to_string()).collect(),
    }
}

fn unique() -> usize {
    static N: AtomicUsize = AtomicUsize::new(0);
    N.fetch_add(1, Ordering::SeqCst)
}

/// `ashlight render --validation --res 16x16 --spp 1 --out DIR/render.exr [scene] [extra...]`.
fn render(dir: &Path, scene: Option<&Path>, extra: &[&str]) -> Run {
    let out = dir.join("render.exr");
    let out = out.to_str().unwrap().to_string();
    let scene = scene.map(|p| p.to_str().unwrap().to_string());
    let mut args: Vec<&str> = vec!["render", "--validation", "--res", "16x16", "--spp", "1", "--out", &out];
    if let Some(s) = &scene {
        args.push(s);
    }
    args.extend_from_slice(extra);
    ashlight(dir, &args)
}

/// The path as the renderer prints it.
fn shown(p: &Path) -> String {
    p.display().to_string()
}

// ---------------------------------------------------------------------------------------------
// Assembling glTF files
// ---------------------------------------------------------------------------------------------

enum Indices {
    None,
    U16(Vec<u16>),
    U32(Vec<u32>),
}

/// One mesh with one primitive, one node, one scene; an emissive double-sided material.
struct Model {
    positions: Vec<[f32; 3]>,
    indices: Indices,
    /// Primitive mode; None: omitted (TRIANGLES).
    mode: Option<u32>,
}

impl Model {
    /// A valid one-triangle model, facing +Z, 16-bit indices.
    fn triangle() -> Model {
        Model {
            positions: vec![[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]],
            indices: Indices::U16(vec![0, 1, 2]),
            mode: None,
        }
    }

    /// The glTF JSON (buffer 0 without a uri) and the binary buffer it describes.
    fn build(&self) -> (Value, Vec<u8>) {
        let mut bin: Vec<u8> = Vec::new();
        for p in &self.positions {
            for c in p {
                bin.extend_from_slice(&c.to_le_bytes());
            }
        }
        let pos_len = bin.len();
        // min/max are required on POSITION; non-finite values cannot be written to JSON and are
        // skipped (the defect under test is in the binary data, not here).
        let mut min = [f32::INFINITY; 3];
        let mut max = [f32::NEG_INFINITY; 3];
        for p in &self.positions {
            for k in 0..3 {
                if p[k].is_finite() {
                    min[k] = min[k].min(p[k]);
                    max[k] = max[k].max(p[k]);
                }
            }
        }
        let (min, max) = (min.map(|x| x.min(0.0)), max.map(|x| x.max(0.0)));

        let mut buffer_views = vec![json!({
            "buffer": 0, "byteOffset": 0, "byteLength": pos_len, "target": 34962
        })];
        let mut accessors = vec![json!({
            "bufferView": 0, "componentType": 5126, "count": self.positions.len(),
            "type": "VEC3", "min": min, "max": max
        })];
        let mut primitive = json!({ "attributes": { "POSITION": 0 }, "material": 0 });
        let index_data: Option<(Vec<u8>, u32, usize)> = match &self.indices {
            Indices::None => None,
            Indices::U16(v) => Some((v.iter().flat_map(|i| i.to_le_bytes()).collect(), 5123, v.len())),
            Indices::U32(v) => Some((v.iter().flat_map(|i| i.to_le_bytes()).collect(), 5125, v.len())),
        };
        if let Some((bytes, component_type, count)) = index_data {
            let offset = bin.len();
            bin.extend_from_slice(&bytes);
            buffer_views.push(json!({
                "buffer": 0, "byteOffset": offset, "byteLength": bytes.len(), "target": 34963
            }));
            accessors.push(json!({
                "bufferView": 1, "componentType": component_type, "count": count, "type": "SCALAR"
            }));
            primitive["indices"] = json!(1);
        }
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        if let Some(mode) = self.mode {
            primitive["mode"] = json!(mode);
        }
        let doc = json!({
            "asset": { "version": "2.0", "generator": "ashlight tests/bad_input.rs" },
            "scene": 0,
            "scenes": [ { "nodes": [0] } ],
            "nodes": [ { "mesh": 0, "name": "triangle node" } ],
            "meshes": [ { "name": "tri", "primitives": [primitive] } ],
            "materials": [ {
                "name": "glow",
                "emissiveFactor": [1.0, 1.0, 1.0],
                "doubleSided": true,
                "pbrMetallicRoughness": { "baseColorFactor": [0.5, 0.5, 0.5, 1.0], "metallicFactor": 0.0 }
            } ],
            "accessors": accessors,
            "bufferViews": buffer_views,
            "buffers": [ { "byteLength": bin.len() } ]
        });
        (doc, bin)
    }
}

/// An edit injecting one defect into a valid glTF document.
type Edit = Box<dyn Fn(&mut Value)>;

fn data_uri(bin: &[u8]) -> String {
    format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(bin))
}

/// Write `doc` as a .gltf with `bin` embedded as buffer 0's base64 data URI.
fn write_gltf_embedded(path: &Path, mut doc: Value, bin: &[u8]) {
    doc["buffers"][0]["uri"] = json!(data_uri(bin));
    std::fs::write(path, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
}

/// Write `doc` as a .glb whose buffer 0 is the BIN chunk.
fn write_glb(path: &Path, doc: &Value, bin: &[u8]) {
    std::fs::write(path, common::glb_bytes(doc, bin)).unwrap();
}

/// Build `model` as an embedded .gltf in `dir`, render it, return the run and the scene path.
fn render_model(dir: &Path, model: &Model) -> (Run, PathBuf) {
    let (doc, bin) = model.build();
    let path = dir.join("scene.gltf");
    write_gltf_embedded(&path, doc, &bin);
    (render(dir, Some(&path), &[]), path)
}

/// A closed unit cube without emitters or camera as a .glb (what Khronos's Box.glb is: the
/// test once used that file from the external corpus), written into `dir`.
fn box_glb(dir: &Path) -> PathBuf {
    let c = |i: usize| {
        [if i & 1 == 0 { -0.5 } else { 0.5 }, if i & 2 == 0 { -0.5 } else { 0.5 }, if i & 4 == 0 { -0.5 } else { 0.5 }]
    };
    let positions: Vec<[f32; 3]> = (0..8).map(c).collect();
    // Six faces, counter-clockwise seen from outside.
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let indices = quads.iter().flat_map(|q| [q[0], q[1], q[2], q[0], q[2], q[3]]).collect();
    let (mut doc, bin) = Model { positions, indices: Indices::U16(indices), mode: None }.build();
    doc["materials"][0] = json!({
        "name": "grey",
        "pbrMetallicRoughness": { "baseColorFactor": [0.8, 0.0, 0.0, 1.0], "metallicFactor": 0.0 }
    });
    let path = dir.join("box.glb");
    write_glb(&path, &doc, &bin);
    path
}

fn max_pixel(image: &ashlight::output::Image) -> f32 {
    image.pixels.iter().flat_map(|p| p.iter().copied()).fold(0.0f32, f32::max)
}

// ---------------------------------------------------------------------------------------------
// Positive controls: the helpers make valid files
// ---------------------------------------------------------------------------------------------

#[test]
fn control_valid_triangle_gltf_renders() {
    let dir = temp_dir("control-gltf");
    let (run, _) = render_model(&dir, &Model::triangle());
    run.assert_ok();
    let image = ashlight::output::Image::read_exr(&dir.join("render.exr")).unwrap();
    assert!(max_pixel(&image) > 0.0, "the emissive triangle is not visible:\n{}", run.context());
}

#[test]
fn control_valid_triangle_glb_and_external_bin_render() {
    let dir = temp_dir("control-glb");
    let (doc, bin) = Model::triangle().build();
    let glb = dir.join("scene.glb");
    write_glb(&glb, &doc, &bin);
    render(&dir, Some(&glb), &[]).assert_ok();

    let mut doc = doc;
    doc["buffers"][0]["uri"] = json!("scene.bin");
    let gltf = dir.join("external.gltf");
    std::fs::write(&gltf, serde_json::to_vec(&doc).unwrap()).unwrap();
    std::fs::write(dir.join("scene.bin"), &bin).unwrap();
    render(&dir, Some(&gltf), &[]).assert_ok();

    // 32-bit indices and no indices at all are valid too.
    for indices in [Indices::U32(vec![0, 1, 2]), Indices::None] {
        let model = Model { indices, ..Model::triangle() };
        render_model(&dir, &model).0.assert_ok();
    }
}

// ---------------------------------------------------------------------------------------------
// 1. Missing file
// ---------------------------------------------------------------------------------------------

#[test]
fn missing_scene_file() {
    let dir = temp_dir("missing");
    let path = dir.join("does-not-exist.gltf");
    render(&dir, Some(&path), &[]).assert_error(&[&shown(&path), "cannot read"]);
}

// ---------------------------------------------------------------------------------------------
// 2. Not glTF
// ---------------------------------------------------------------------------------------------

#[test]
fn random_bytes_are_not_gltf() {
    use rand::{Rng, SeedableRng};
    let dir = temp_dir("random-bytes");
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let bytes: Vec<u8> = (0..4096).map(|_| rng.random()).collect();
    for name in ["noise.gltf", "noise.glb"] {
        let path = dir.join(name);
        std::fs::write(&path, &bytes).unwrap();
        render(&dir, Some(&path), &[]).assert_error(&[&shown(&path), "not a valid glTF"]);
    }
    // A GLB header followed by garbage.
    let mut glb = common::glb_bytes(&Model::triangle().build().0, &[]);
    glb.truncate(20);
    glb.extend_from_slice(&bytes[..64]);
    let path = dir.join("garbage-after-header.glb");
    std::fs::write(&path, &glb).unwrap();
    render(&dir, Some(&path), &[]).assert_error(&[&shown(&path), "not a valid glTF"]);
}

#[test]
fn json_that_is_not_gltf() {
    let dir = temp_dir("json-not-gltf");
    for (i, text) in
        [r#"{"hello": "world", "numbers": [1, 2, 3]}"#, r#"[1, 2, 3]"#, r#"{"asset": {"version": "2.0"}, "meshes": "#]
            .iter()
            .enumerate()
    {
        let path = dir.join(format!("not-gltf-{i}.gltf"));
        std::fs::write(&path, text).unwrap();
        render(&dir, Some(&path), &[]).assert_error(&[&shown(&path), "not a valid glTF"]);
    }
}

// ---------------------------------------------------------------------------------------------
// 3. Truncated or corrupt buffers
// ---------------------------------------------------------------------------------------------

#[test]
fn embedded_buffer_shorter_than_byte_length() {
    let dir = temp_dir("short-base64");
    let (doc, bin) = Model::triangle().build();
    let path = dir.join("short.gltf");
    // The data URI carries 12 bytes less than buffers[0].byteLength.
    write_gltf_embedded(&path, doc, &bin[..bin.len() - 12]);
    render(&dir, Some(&path), &[]).assert_error(&[&shown(&path), "buffer 0", "byteLength"]);
}

#[test]
fn glb_bin_chunk_cut_short() {
    let dir = temp_dir("short-glb");
    let (doc, bin) = Model::triangle().build();

    // (i) The file itself is cut off in the middle of the BIN chunk (the chunk header claims more).
    let mut bytes = common::glb_bytes(&doc, &bin);
    bytes.truncate(bytes.len() - 16);
    let path = dir.join("truncated-file.glb");
    std::fs::write(&path, &bytes).unwrap();
    render(&dir, Some(&path), &[]).assert_error(&[&shown(&path), "not a valid glTF", "truncated"]);

    // (ii) A well-formed container whose BIN chunk holds fewer bytes than buffers[0].byteLength.
    let path = dir.join("short-chunk.glb");
    write_glb(&path, &doc, &bin[..bin.len() - 12]);
    render(&dir, Some(&path), &[]).assert_error(&[&shown(&path), "buffer 0", "byteLength"]);
}

#[test]
fn external_bin_file_missing() {
    let dir = temp_dir("missing-bin");
    let (mut doc, _) = Model::triangle().build();
    doc["buffers"][0]["uri"] = json!("missing-buffer.bin");
    let path = dir.join("external.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    render(&dir, Some(&path), &[]).assert_error(&[&shown(&path), "cannot load buffer 0", "missing-buffer.bin"]);
}

#[test]
fn external_bin_file_too_short() {
    let dir = temp_dir("short-bin");
    let (mut doc, bin) = Model::triangle().build();
    doc["buffers"][0]["uri"] = json!("short.bin");
    let path = dir.join("external.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    std::fs::write(dir.join("short.bin"), &bin[..bin.len() - 12]).unwrap();
    render(&dir, Some(&path), &[]).assert_error(&[&shown(&path), "buffer 0", "byteLength"]);
}

#[test]
fn accessor_reaches_past_its_buffer_view() {
    let dir = temp_dir("accessor-past-view");
    let (doc, bin) = Model::triangle().build();

    let cases: Vec<(&str, Edit)> = vec![
        ("byteOffset", Box::new(|d: &mut Value| d["accessors"][0]["byteOffset"] = json!(8))),
        ("count", Box::new(|d: &mut Value| d["accessors"][0]["count"] = json!(4))),
        ("index-count", Box::new(|d: &mut Value| d["accessors"][1]["count"] = json!(6))),
        // Counts whose byte size overflows 64-bit arithmetic must not crash either.
        ("huge-count", Box::new(|d: &mut Value| d["accessors"][0]["count"] = json!(u64::MAX / 4))),
        ("huge-offset", Box::new(|d: &mut Value| d["accessors"][0]["byteOffset"] = json!(u64::MAX - 3))),
        ("huge-view-offset", Box::new(|d: &mut Value| d["bufferViews"][0]["byteOffset"] = json!(u64::MAX - 3))),
        // The buffer view itself reaches past the end of the buffer.
        ("view-past-buffer", Box::new(|d: &mut Value| d["bufferViews"][1]["byteOffset"] = json!(1000))),
    ];
    for (what, edit) in cases {
        let mut d = doc.clone();
        edit(&mut d);
        let path = dir.join(format!("{what}.gltf"));
        write_gltf_embedded(&path, d, &bin);
        render(&dir, Some(&path), &[]).assert_error(&[&shown(&path), "mesh 0 'tri' primitive 0"]);
    }
}

#[test]
fn accessor_with_an_unsupported_layout() {
    let dir = temp_dir("accessor-layout");
    let (doc, bin) = Model::triangle().build();
    let cases: Vec<(&str, Edit, &[&str])> = vec![
        // Quantized positions (KHR_mesh_quantization layouts) are read by the gltf crate only as f32.
        (
            "position-u16",
            Box::new(|d: &mut Value| d["accessors"][0]["componentType"] = json!(5123)),
            &["mesh 0 'tri' primitive 0", "POSITION"],
        ),
        (
            "position-vec2",
            Box::new(|d: &mut Value| {
                d["accessors"][0]["type"] = json!("VEC2");
                d["accessors"][0]["min"] = json!([-1.0, -1.0]);
                d["accessors"][0]["max"] = json!([1.0, 1.0]);
            }),
            &["POSITION"],
        ),
        (
            "indices-float",
            Box::new(|d: &mut Value| d["accessors"][1]["componentType"] = json!(5126)),
            &["mesh 0 'tri' primitive 0", "indices"],
        ),
        (
            "indices-vec2",
            Box::new(|d: &mut Value| d["accessors"][1]["type"] = json!("VEC2")),
            &["mesh 0 'tri' primitive 0", "indices"],
        ),
    ];
    for (what, edit, needles) in cases {
        let mut d = doc.clone();
        edit(&mut d);
        let path = dir.join(format!("{what}.gltf"));
        write_gltf_embedded(&path, d, &bin);
        let mut all = vec![shown(&path)];
        all.extend(needles.iter().map(|s| s.to_string()));
        render(&dir, Some(&path), &[]).assert_error(&all.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    }
}

// ---------------------------------------------------------------------------------------------
// 4. Index out of range
// ---------------------------------------------------------------------------------------------

#[test]
fn index_out_of_range() {
    let dir = temp_dir("index-range");
    for (i, indices) in [Indices::U16(vec![0, 1, 3]), Indices::U32(vec![0, 70000, 2])].into_iter().enumerate() {
        let sub = dir.join(i.to_string());
        std::fs::create_dir_all(&sub).unwrap();
        let model = Model { indices, ..Model::triangle() };
        let (run, path) = render_model(&sub, &model);
        run.assert_error(&[&shown(&path), "out of range", "mesh 0 'tri' primitive 0"]);
    }
}

// ---------------------------------------------------------------------------------------------
// 5. Non-finite positions
// ---------------------------------------------------------------------------------------------

#[test]
fn nan_position() {
    let dir = temp_dir("nan");
    let mut model = Model::triangle();
    model.positions[1][0] = f32::NAN;
    let (run, path) = render_model(&dir, &model);
    run.assert_error(&[&shown(&path), "non-finite", "mesh 0 'tri' primitive 0"]);
}

#[test]
fn inf_position() {
    let dir = temp_dir("inf");
    for (i, value) in [f32::INFINITY, f32::NEG_INFINITY].into_iter().enumerate() {
        let sub = dir.join(i.to_string());
        std::fs::create_dir_all(&sub).unwrap();
        let mut model = Model::triangle();
        model.positions[2][1] = value;
        let (run, path) = render_model(&sub, &model);
        run.assert_error(&[&shown(&path), "non-finite", "mesh 0 'tri' primitive 0"]);
    }
}

// ---------------------------------------------------------------------------------------------
// 6. Nothing to render
// ---------------------------------------------------------------------------------------------

#[test]
fn nodes_without_meshes_have_no_triangles() {
    let dir = temp_dir("no-meshes");
    let doc = json!({
        "asset": { "version": "2.0" },
        "scene": 0,
        "scenes": [ { "nodes": [0] } ],
        "nodes": [ { "name": "empty", "children": [1] }, { "name": "leaf", "translation": [1, 2, 3] } ]
    });
    let path = dir.join("empty.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    render(&dir, Some(&path), &[]).assert_error(&[&shown(&path), "no triangles"]);
}

#[test]
fn points_and_lines_primitives_are_rejected() {
    let dir = temp_dir("points-lines");
    for (mode, (mode_name, indices)) in
        [(0u32, ("Points", vec![0u16, 1, 2])), (1, ("Lines", vec![0, 1, 1, 2])), (3, ("LineStrip", vec![0, 1, 2]))]
    {
        let sub = dir.join(mode.to_string());
        std::fs::create_dir_all(&sub).unwrap();
        let model = Model { indices: Indices::U16(indices), mode: Some(mode), ..Model::triangle() };
        let (run, path) = render_model(&sub, &model);
        run.assert_error(&[&shown(&path), mode_name, "mesh 0 'tri' primitive 0"]);
    }
}

// ---------------------------------------------------------------------------------------------
// 7. Resolution
// ---------------------------------------------------------------------------------------------

#[test]
fn resolution_beyond_device_limits() {
    let dir = temp_dir("res-huge");
    let out = dir.join("render.exr");
    let run = ashlight(
        &dir,
        &["render", "--validation", "--res", "100000x100000", "--spp", "1", "--out", out.to_str().unwrap()],
    );
    run.assert_error(&["resolution", "100000x100000", "limit"]);
    assert!(!out.exists(), "no image may be written");
}

#[test]
fn zero_resolution_is_a_usage_error() {
    let dir = temp_dir("res-zero");
    for res in ["0x10", "10x0", "16", "ax16"] {
        let out = dir.join("render.exr");
        let run =
            ashlight(&dir, &["render", "--validation", "--res", res, "--spp", "1", "--out", out.to_str().unwrap()]);
        run.assert_error(&["--res", res]);
    }
    let run = ashlight(&dir, &["render", "--validation", "--res", "0x10", "--out", "x.exr"]);
    run.assert_error(&["positive"]);
}

// ---------------------------------------------------------------------------------------------
// 8. Unknown device
// ---------------------------------------------------------------------------------------------

#[test]
fn unknown_device_lists_the_available_ones() {
    let dir = temp_dir("device");
    let listing = ashlight(&dir, &["devices"]);
    listing.assert_ok();
    let devices: Vec<&str> = listing.stdout.lines().filter(|l| !l.is_empty()).collect();
    assert!(!devices.is_empty(), "no devices:\n{}", listing.context());
    for want in ["no-such-gpu-xyz", "99"] {
        let run = render(&dir, None, &["--device", want]);
        run.assert_error(&[want, "available devices"]);
        for d in &devices {
            assert!(run.stderr.contains(d), "the device list lacks {d:?}:\n{}", run.context());
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 9. No emitters
// ---------------------------------------------------------------------------------------------

#[test]
fn no_emitters_and_black_background_renders_black_with_a_warning() {
    let dir = temp_dir("no-emitters");
    let scene = box_glb(&dir);
    assert!(scene.exists(), "{} is missing", scene.display());
    let run = render(&dir, Some(&scene), &[]);
    run.assert_ok();
    assert!(
        run.stderr.contains("warning") && run.stderr.contains("no emitters"),
        "expected a 'no emitters' warning:\n{}",
        run.context()
    );
    let image = ashlight::output::Image::read_exr(&dir.join("render.exr")).unwrap();
    assert_eq!(image.pixels.len(), 16 * 16);
    assert!(image.pixels.iter().all(|p| *p == [0.0; 3]), "the image is not black (max {})", max_pixel(&image));

    let lit = dir.join("lit");
    std::fs::create_dir_all(&lit).unwrap();
    let run = render(&lit, Some(&scene), &["--background", "1,1,1"]);
    run.assert_ok();
    assert!(!run.stderr.contains("no emitters"), "no warning expected with a background:\n{}", run.context());
    let image = ashlight::output::Image::read_exr(&lit.join("render.exr")).unwrap();
    assert!(max_pixel(&image) > 0.0, "the lit image is black");
}

// ---------------------------------------------------------------------------------------------
// 10. Output path
// ---------------------------------------------------------------------------------------------

#[test]
fn output_must_be_exr() {
    let dir = temp_dir("out-png");
    for name in ["foo.png", "foo", "foo.exr.txt"] {
        let out = dir.join(name);
        let run =
            ashlight(&dir, &["render", "--validation", "--res", "16x16", "--spp", "1", "--out", out.to_str().unwrap()]);
        run.assert_error(&[&shown(&out), ".exr"]);
        assert!(!out.exists(), "{} must not be written", out.display());
    }
}

// ---------------------------------------------------------------------------------------------
// 11. Camera index
// ---------------------------------------------------------------------------------------------

#[test]
fn camera_index_beyond_the_scene_cameras() {
    let dir = temp_dir("camera");
    render(&dir, None, &["--camera", "5"]).assert_error(&["--camera 5", "1 perspective camera"]);
    // A scene with no camera at all.
    let (doc, bin) = Model::triangle().build();
    let path = dir.join("no-camera.gltf");
    write_gltf_embedded(&path, doc, &bin);
    render(&dir, Some(&path), &["--camera", "0"]).assert_error(&[&shown(&path), "--camera 0", "0 perspective camera"]);
}

// ---------------------------------------------------------------------------------------------
// 12. Bad options: each refused before any work, naming the option and the value, and an existing
//     image at --out is left as it was
// ---------------------------------------------------------------------------------------------

/// Render a small good image to DIR/render.exr and return its bytes (and the PNG's).
fn good_render(dir: &Path) -> (Vec<u8>, Vec<u8>) {
    render(dir, None, &[]).assert_ok();
    (std::fs::read(dir.join("render.exr")).unwrap(), std::fs::read(dir.join("render.png")).unwrap())
}

/// `ashlight render --validation --out DIR/render.exr ARGS...` (no default resolution or spp).
fn render_opts(dir: &Path, args: &[&str]) -> Run {
    let out = dir.join("render.exr");
    let mut all = vec!["render", "--validation", "--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    ashlight(dir, &all)
}

fn assert_untouched(dir: &Path, good: &(Vec<u8>, Vec<u8>), run: &Run) {
    assert!(std::fs::read(dir.join("render.exr")).unwrap() == good.0, "render.exr changed:\n{}", run.context());
    assert!(std::fs::read(dir.join("render.png")).unwrap() == good.1, "render.png changed:\n{}", run.context());
    assert!(!run.stdout.contains("rendered"), "it rendered before refusing:\n{}", run.context());
}

#[test]
fn zero_samples_and_zero_resolutions_are_refused() {
    let dir = temp_dir("zero-spp");
    let good = good_render(&dir);
    let run = render_opts(&dir, &["--res", "16x16", "--spp", "0"]);
    run.assert_error(&["--spp 0", "at least 1 sample"]);
    assert_untouched(&dir, &good, &run);
    for res in ["0x0", "0x16", "16x0"] {
        let run = render_opts(&dir, &["--spp", "1", "--res", res]);
        run.assert_error(&["--res", res, "positive"]);
        assert_untouched(&dir, &good, &run);
    }
    for bad in ["--dispatch-seconds=0", "--dispatch-seconds=nan", "--dispatch-seconds=-1"] {
        let run = render(&dir, None, &[bad]);
        run.assert_error(&["--dispatch-seconds"]);
        assert_untouched(&dir, &good, &run);
    }
}

#[test]
fn non_finite_exposure_and_negative_or_non_finite_background_are_refused() {
    let dir = temp_dir("exposure-background");
    let good = good_render(&dir);
    for exposure in ["nan", "inf", "NaN", "1e30", "-100", "two"] {
        let run = render(&dir, None, &["--exposure", exposure]);
        run.assert_error(&["--exposure", exposure]);
        assert_untouched(&dir, &good, &run);
    }
    for exposure in ["-inf", "-nan"] {
        render(&dir, None, &["--exposure", exposure]).assert_error(&["--exposure", exposure]);
    }
    for background in ["-1", "nan", "inf", "-inf", "1,-0.5,1", "1,NaN,1", "0.5,inf,0.5", "1,2"] {
        let run = render(&dir, None, &["--background", background]);
        run.assert_error(&["--background", background]);
        assert_untouched(&dir, &good, &run);
    }
    // merge checks its exposure too, before reading anything.
    let out = dir.join("merged.exr");
    let shard = dir.join("render.exr");
    let run = ashlight(&dir, &["merge", shard.to_str().unwrap(), "--exposure", "nan", "-o", out.to_str().unwrap()]);
    run.assert_error(&["--exposure", "nan"]);
    assert!(!out.exists());
    // Positive control: a negative exposure is a darker preview, and accepted (it once was parsed as a flag).
    let dark = dir.join("dark");
    std::fs::create_dir_all(&dark).unwrap();
    render(&dark, None, &["--exposure", "-2"]).assert_ok();
    let (exr, png) = (std::fs::read(dark.join("render.exr")).unwrap(), std::fs::read(dark.join("render.png")).unwrap());
    assert_eq!(exr, good.0, "the exposure must not change the EXR");
    assert_ne!(png, good.1, "the exposure must change the preview");
}

#[test]
fn output_folder_that_cannot_be_created() {
    let dir = temp_dir("out-folder");
    // A regular file where a folder of the output path should be.
    let blocker = dir.join("not-a-folder");
    std::fs::write(&blocker, b"a file").unwrap();
    let out = blocker.join("sub").join("render.exr");
    let run = ashlight(&dir, &["render", "--res", "16x16", "--spp", "1", "--out", out.to_str().unwrap()]);
    run.assert_error(&[&shown(&out), "cannot create the folder", &shown(&blocker)]);
    assert!(!run.stdout.contains("rendered"), "it rendered before refusing:\n{}", run.context());
    assert_eq!(std::fs::read(&blocker).unwrap(), b"a file");
    // The same for merge, bench --json and converge -o (checked before any rendering).
    let json = blocker.join("bench.json");
    ashlight(&dir, &["bench", "--res", "16x16", "--frames", "1", "--warmup", "0", "--json", json.to_str().unwrap()])
        .assert_error(&["--json", &shown(&json), "cannot create the folder"]);
    let conv = blocker.join("converge");
    ashlight(&dir, &["converge", "--ref", "missing.exr", "--max-spp", "1", "-o", conv.to_str().unwrap()])
        .assert_error(&["--out", &shown(&conv), "cannot create the folder"]);
    let merged = blocker.join("merged.exr");
    ashlight(&dir, &["merge", "missing.exr", "-o", merged.to_str().unwrap()]).assert_error(&[
        "--out",
        &shown(&merged),
        "cannot create the folder",
    ]);
}

#[test]
fn bench_and_converge_zero_or_invalid_counts() {
    let dir = temp_dir("counts");
    let json = dir.join("bench.json");
    let j = json.to_str().unwrap();
    let conv = dir.join("out");
    let o = conv.to_str().unwrap();
    for (mut args, needles) in [
        (vec!["bench", "--frames", "0", "--json", j], vec!["--frames 0"]),
        (vec!["bench", "--spp-per-frame", "0", "--json", j], vec!["--spp-per-frame 0"]),
        (vec!["bench", "--frames", "-3", "--json", j], vec!["-3"]),
        (vec!["bench", "--frames", "many", "--json", j], vec!["--frames", "many"]),
        (vec!["bench", "--warmup", "1.5", "--json", j], vec!["--warmup", "1.5"]),
        (vec!["converge", "--ref", "r.exr", "--max-spp", "0"], vec!["--max-spp 0"]),
        (vec!["converge", "--ref", "r.exr", "--time-budget", "nan"], vec!["--time-budget NaN"]),
        (vec!["converge", "--ref", "r.exr", "--time-budget", "0"], vec!["--time-budget 0"]),
        (vec!["converge", "--ref", "r.exr", "--equal-error", "inf"], vec!["--equal-error inf"]),
        (vec!["converge", "--ref", "r.exr", "--point", "x,nan,1"], vec!["--point", "x,nan,1"]),
    ] {
        if args[0] == "converge" {
            args.extend(["-o", o]);
        }
        ashlight(&dir, &args).assert_error(&needles);
    }
    assert!(!json.exists());
    assert!(!conv.exists(), "converge must not create its folder before checking its options");
}

/// `--traversal inline` compiles every triangle into the kernel, whose compile grows with them: a
/// scene beyond the bound is refused before any work, naming the file, the count and the bound.
#[test]
fn inline_traversal_of_a_large_scene_is_refused() {
    let dir = temp_dir("inline-large");
    let good = good_render(&dir);
    let veach = common::repo_root().join("assets/veach/veach.gltf");
    let run = render(&dir, Some(&veach), &["--traversal", "inline"]);
    run.assert_error(&["--traversal inline", "veach.gltf", "1292 triangles", "at most 512"]);
    assert_untouched(&dir, &good, &run);
}
