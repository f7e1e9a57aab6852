//! Deterministic mutation fuzzing of the glTF loader (issue 11), in-process: seeded mutations of our own
//! scenes (byte flips, truncations, splices, JSON field edits, edits of the binary buffer) as .gltf and
//! .glb, at least 10,000 inputs. Every input must load or give an error naming the file, and no panic
//! may escape `load_gltf_bytes` (the loader's own catch turns one into an error; those are counted and
//! printed). The same for OpenVDB density grids (`DensityGrid::from_vdb_bytes`, through the patched
//! vdb-rs), where no panic may be caught at all and a size read from a corrupt file may not allocate
//! beyond the file (an allocation failure aborts the process). Then: a declared 4 GiB buffer and a billion-element accessor are refused before anything
//! of that size is allocated, external uris naming devices are refused, and a panic caught inside the
//! loader prints nothing (its message reaches the user only as the error line).

mod common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use ashlight::scene::{load_gltf_bytes, LoadOptions};
use base64::Engine as _;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde_json::{json, Value};

const INPUTS: usize = 50_000;
const SEED: u64 = 0x11_a5_11_9e;

fn b64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// The GLB container of `doc` with `bin` as its BIN chunk (buffer 0 loses its uri).
fn to_glb(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut doc = doc.clone();
    if let Some(b) = doc["buffers"].get_mut(0).and_then(|b| b.as_object_mut()) {
        b.remove("uri");
    }
    common::glb_bytes(&doc, bin)
}

/// The embedded buffer 0 of a .gltf document.
fn embedded_buffer(doc: &Value) -> Vec<u8> {
    let uri = doc["buffers"][0]["uri"].as_str().unwrap();
    let data = uri.split_once(";base64,").unwrap().1;
    base64::engine::general_purpose::STANDARD.decode(data).unwrap()
}

/// A textured, normal-mapped quad (PNG texture as a data URI), so image decoding and tangent
/// generation are fuzzed too.
fn textured_quad() -> Value {
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, 2, 2);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().unwrap();
        w.write_image_data(&[255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 128, 128, 255, 255]).unwrap();
    }
    let positions: [f32; 12] = [-1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, -1.0, 0.0, -1.0, -1.0, 0.0];
    let uvs: [f32; 8] = [0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0];
    let indices: [u16; 6] = [0, 3, 2, 0, 2, 1];
    let mut bin: Vec<u8> = bytemuck::cast_slice(&positions).to_vec();
    bin.extend_from_slice(bytemuck::cast_slice(&uvs));
    bin.extend_from_slice(bytemuck::cast_slice(&indices));
    json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0, "rotation": [0.0, 0.0, 0.0, 1.0]}, {"camera": 0, "translation": [0.0, 0.0, 3.0]}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.6, "znear": 0.01}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0}]}],
        "materials": [{"emissiveFactor": [1.0, 1.0, 1.0], "emissiveTexture": {"index": 0},
                       "normalTexture": {"index": 0, "scale": 0.5},
                       "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicRoughnessTexture": {"index": 0}}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9729, "minFilter": 9729, "wrapS": 33648, "wrapT": 33071}],
        "images": [{"uri": format!("data:image/png;base64,{}", b64(&png_bytes))}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1.0, -1.0, 0.0], "max": [1.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 32},
            {"buffer": 0, "byteOffset": 80, "byteLength": 12}
        ],
        "buffers": [{"byteLength": bin.len(), "uri": format!("data:application/octet-stream;base64,{}", b64(&bin))}]
    })
}

/// One seed document: its JSON, binary buffer 0, and whether it is sent as GLB or as .gltf.
#[derive(Clone)]
struct Seed {
    name: String,
    doc: Value,
    bin: Vec<u8>,
}

fn seeds() -> Vec<Seed> {
    let root = common::repo_root().join("assets");
    let mut out = Vec::new();
    for rel in [
        "cornell/cornell.gltf",
        "specular/cornell_mirror.gltf",
        "stability/grazing_plane.gltf",
        "stability/cornell_slivers.gltf",
        "veach/veach.gltf",
    ] {
        let doc: Value = serde_json::from_slice(&std::fs::read(root.join(rel)).unwrap()).unwrap();
        let bin = embedded_buffer(&doc);
        out.push(Seed { name: rel.to_string(), doc, bin });
    }
    let quad = textured_quad();
    let bin = embedded_buffer(&quad);
    out.push(Seed { name: "textured quad".into(), doc: quad, bin });
    out
}

const INTERESTING: &[&str] = &[
    "0",
    "1",
    "-1",
    "2",
    "3",
    "255",
    "65535",
    "4294967295",
    "4294967296",
    "1000000000",
    "1e20",
    "-1e20",
    "0.5",
    "9223372036854775807",
    "18446744073709551615",
    "\"\"",
    "\"x\"",
    "null",
    "true",
    "[]",
    "{}",
    "[0, 0, 0]",
    "[1e30, -1e30, 0]",
    "\"data:application/octet-stream;base64,AAAA\"",
    "\"data:image/png;base64,iVBORw0KGgo=\"",
    "\"/dev/zero\"",
    "\"file:///dev/zero\"",
    "\"missing.bin\"",
    "\"http://example.com/x.bin\"",
];

/// A random place in the document: (parent, key or index).
fn random_edit(rng: &mut StdRng, doc: &mut Value) {
    let mut node = doc;
    // Walk down 1..6 levels.
    let depth = rng.random_range(1..=6);
    for level in 0..depth {
        let is_last = level + 1 == depth;
        let next_key: Option<Value> = match node {
            Value::Object(m) if !m.is_empty() => {
                let k = m.keys().nth(rng.random_range(0..m.len())).unwrap().clone();
                Some(Value::String(k))
            }
            Value::Array(a) if !a.is_empty() => Some(json!(rng.random_range(0..a.len()))),
            _ => None,
        };
        let Some(key) = next_key else { break };
        let child_is_leaf = match (&*node, &key) {
            (Value::Object(m), Value::String(k)) => !matches!(m[k], Value::Object(_) | Value::Array(_)),
            (Value::Array(a), Value::Number(i)) => {
                !matches!(a[i.as_u64().unwrap() as usize], Value::Object(_) | Value::Array(_))
            }
            _ => true,
        };
        if is_last || child_is_leaf || rng.random_bool(0.15) {
            // Edit here.
            let replacement: Option<Value> = match rng.random_range(0..10) {
                0 => None, // delete
                1 => {
                    // a number near the old one, or its negation
                    let old = match (&*node, &key) {
                        (Value::Object(m), Value::String(k)) => m[k].as_f64(),
                        (Value::Array(a), Value::Number(i)) => a[i.as_u64().unwrap() as usize].as_f64(),
                        _ => None,
                    }
                    .unwrap_or(1.0);
                    let v = match rng.random_range(0..4) {
                        0 => old + 1.0,
                        1 => old - 1.0,
                        2 => -old,
                        _ => old * 1e6,
                    };
                    Some(if v.fract() == 0.0 && v.abs() < 9e15 { json!(v as i64) } else { json!(v) })
                }
                _ => Some(serde_json::from_str(INTERESTING[rng.random_range(0..INTERESTING.len())]).unwrap()),
            };
            match (node, key) {
                (Value::Object(m), Value::String(k)) => match replacement {
                    Some(v) => {
                        m.insert(k, v);
                    }
                    None => {
                        m.remove(&k);
                    }
                },
                (Value::Array(a), Value::Number(i)) => {
                    let i = i.as_u64().unwrap() as usize;
                    match replacement {
                        Some(v) => a[i] = v,
                        None if rng.random_bool(0.5) => {
                            a.remove(i);
                        }
                        None => {
                            // duplicate instead of deleting
                            let v = a[i].clone();
                            a.push(v);
                        }
                    }
                }
                _ => unreachable!(),
            }
            return;
        }
        node = match (node, key) {
            (Value::Object(m), Value::String(k)) => m.get_mut(&k).unwrap(),
            (Value::Array(a), Value::Number(i)) => &mut a[i.as_u64().unwrap() as usize],
            _ => unreachable!(),
        };
    }
}

fn flip_bytes(rng: &mut StdRng, bytes: &mut [u8], max: usize) {
    if bytes.is_empty() {
        return;
    }
    for _ in 0..rng.random_range(1..=max) {
        let i = rng.random_range(0..bytes.len());
        if rng.random_bool(0.5) {
            bytes[i] ^= 1 << rng.random_range(0..8);
        } else {
            bytes[i] = rng.random();
        }
    }
}

fn gltf_text(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut doc = doc.clone();
    if doc["buffers"][0].is_object() {
        doc["buffers"][0]["uri"] = json!(format!("data:application/octet-stream;base64,{}", b64(bin)));
    }
    serde_json::to_vec(&doc).unwrap()
}

/// One mutated input: (name, bytes, kind).
fn mutate(rng: &mut StdRng, seeds: &[Seed], n: usize) -> (String, Vec<u8>, &'static str) {
    let seed = &seeds[rng.random_range(0..seeds.len())];
    let glb = rng.random_bool(0.5);
    let ext = if glb { "glb" } else { "gltf" };
    let name = format!("mutant-{n:05}-of-{}.{ext}", seed.name.replace('/', "-"));
    let pack = |doc: &Value, bin: &[u8]| if glb { to_glb(doc, bin) } else { gltf_text(doc, bin) };
    let (bytes, kind) = match rng.random_range(0..6) {
        0 => {
            let mut doc = seed.doc.clone();
            for _ in 0..rng.random_range(1..=3) {
                random_edit(rng, &mut doc);
            }
            (pack(&doc, &seed.bin), "json edit")
        }
        1 => {
            let mut bin = seed.bin.clone();
            flip_bytes(rng, &mut bin, 16);
            (pack(&seed.doc, &bin), "buffer edit")
        }
        2 => {
            let mut b = pack(&seed.doc, &seed.bin);
            // GLB: mostly its headers (the first 20 bytes and the BIN chunk header).
            if glb && rng.random_bool(0.5) {
                let json_len = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
                let spots = [8, 12, 20 + json_len];
                let at = spots[rng.random_range(0..spots.len())];
                let v: u32 = match rng.random_range(0..3) {
                    0 => rng.random(),
                    1 => u32::from_le_bytes(b[at..at + 4].try_into().unwrap()).wrapping_add(rng.random_range(1..9)),
                    _ => u32::from_le_bytes(b[at..at + 4].try_into().unwrap()).wrapping_sub(rng.random_range(1..9)),
                };
                b[at..at + 4].copy_from_slice(&v.to_le_bytes());
            } else {
                flip_bytes(rng, &mut b, 8);
            }
            (b, "byte flip")
        }
        3 => {
            let mut b = pack(&seed.doc, &seed.bin);
            b.truncate(rng.random_range(0..b.len()));
            (b, "truncation")
        }
        4 => {
            let other = &seeds[rng.random_range(0..seeds.len())];
            let a = pack(&seed.doc, &seed.bin);
            let b = pack(&other.doc, &other.bin);
            let (i, j) = (rng.random_range(0..a.len()), rng.random_range(0..b.len()));
            let mut out = a[..i].to_vec();
            out.extend_from_slice(&b[j..]);
            (out, "splice")
        }
        _ => {
            // A JSON edit and a buffer edit together.
            let mut doc = seed.doc.clone();
            random_edit(rng, &mut doc);
            let mut bin = seed.bin.clone();
            flip_bytes(rng, &mut bin, 4);
            (pack(&doc, &bin), "json + buffer edit")
        }
    };
    (name, bytes, kind)
}

#[test]
fn seeded_mutations_never_panic_and_every_error_names_the_file() {
    let seeds = seeds();
    // External files resolve against a folder holding a real buffer, so uris that name devices or
    // missing files are reached (and the gltf crate decodes data-URI images only with a folder).
    let dir = common::temp_dir("loader-fuzz");
    std::fs::write(dir.join("missing.bin"), &seeds[0].bin).unwrap();
    // Positive control: every seed loads, as .gltf and as .glb.
    for s in &seeds {
        load_gltf_bytes(&gltf_text(&s.doc, &s.bin), &s.name, Some(&dir), &LoadOptions::default()).unwrap();
        load_gltf_bytes(&to_glb(&s.doc, &s.bin), &s.name, Some(&dir), &LoadOptions::default()).unwrap();
    }
    let mut rng = StdRng::seed_from_u64(SEED);
    let t0 = Instant::now();
    let (mut loaded, mut errors, mut caught) = (0usize, 0usize, Vec::new());
    let mut by_kind: std::collections::BTreeMap<&str, (usize, usize)> = Default::default();
    for n in 0..INPUTS {
        let (name, bytes, kind) = mutate(&mut rng, &seeds, n);
        if std::env::var_os("ASHLIGHT_FUZZ_TRACE").is_some() {
            // For a crash the harness cannot catch (a signal): the last input is in the test folder.
            std::fs::write(dir.join("last-input"), &bytes).unwrap();
            eprintln!("input {n} {kind} {name}");
        }
        let result = std::panic::catch_unwind(|| load_gltf_bytes(&bytes, &name, Some(&dir), &LoadOptions::default()));
        let entry = by_kind.entry(kind).or_default();
        entry.0 += 1;
        match result {
            Err(_) => panic!("input {n} ({kind}, {name}) panicked out of the loader"),
            Ok(Ok(_)) => loaded += 1,
            Ok(Err(e)) => {
                errors += 1;
                entry.1 += 1;
                let msg = format!("{e:#}");
                assert!(msg.contains(&name), "input {n} ({kind}): the error does not name the file: {msg}");
                if msg.contains("internal inconsistency") {
                    caught.push(format!("{kind}: {msg}"));
                }
            }
        }
    }
    let elapsed = t0.elapsed();
    eprintln!(
        "{INPUTS} mutated inputs in {:.2} s: {loaded} loaded, {errors} errors ({} of them panics caught inside the loader)",
        elapsed.as_secs_f64(),
        caught.len()
    );
    for (kind, (count, errs)) in &by_kind {
        eprintln!("  {kind:<20} {count:>6} inputs, {errs:>6} errors");
    }
    for c in caught.iter().take(10) {
        eprintln!("  caught: {c}");
    }
    assert!(errors > INPUTS / 4 && loaded > INPUTS / 20, "the mutations should both break and keep files");
    // Panics caught inside the loader may only come from the gltf crates (known: gltf-json's POSITION
    // min/max validation indexes the accessor list before checking the index), never from ashlight.
    let ours: Vec<&String> = caught.iter().filter(|c| !c.contains(", at gltf")).collect();
    assert!(ours.is_empty(), "{} panics outside the gltf crates, e.g. {}", ours.len(), ours[0]);
    assert!(elapsed < Duration::from_secs(60), "the fuzz run took {elapsed:?} (limit 60 s in release)");
}

/// The triangle of tests/bad_input.rs as a document without uri, and its buffer.
fn triangle() -> (Value, Vec<u8>) {
    let positions: [f32; 9] = [-1.0, -1.0, 0.0, 1.0, -1.0, 0.0, 0.0, 1.0, 0.0];
    let bin: Vec<u8> = bytemuck::cast_slice(&positions).to_vec();
    let doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "material": 0}]}],
        "materials": [{"emissiveFactor": [1.0, 1.0, 1.0]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [-1.0, -1.0, 0.0], "max": [1.0, 1.0, 0.0]}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}],
        "buffers": [{"byteLength": 36}]
    });
    (doc, bin)
}

/// Peak resident memory of this process (VmHWM), in bytes.
fn peak_rss() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with("VmHWM:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse::<u64>().unwrap() * 1024
}

#[test]
fn huge_declared_sizes_are_refused_before_allocation() {
    let (doc, bin) = triangle();
    let dir = common::temp_dir("loader-huge");
    std::fs::write(dir.join("tri.bin"), &bin).unwrap();
    let before = peak_rss();
    let mut cases: Vec<(&str, Vec<u8>, &[&str])> = Vec::new();
    // A 4 GiB buffer declared in a GLB, an embedded .gltf and an external file of 36 bytes.
    let mut d = doc.clone();
    d["buffers"][0]["byteLength"] = json!(4u64 << 30);
    d["bufferViews"][0]["byteLength"] = json!(4u64 << 30);
    cases.push(("4gib.glb", to_glb(&d, &bin), &["buffer 0", "byteLength is 4294967296"]));
    cases.push(("4gib.gltf", gltf_text(&d, &bin), &["buffer 0", "byteLength is 4294967296"]));
    let mut e = d.clone();
    e["buffers"][0]["uri"] = json!("tri.bin");
    cases.push((
        "4gib-external.gltf",
        serde_json::to_vec(&e).unwrap(),
        &["buffer 0 'tri.bin'", "byteLength is 4294967296"],
    ));
    // A billion-element accessor over the real 36 bytes: beyond the triangle budget. 100 M elements
    // (33 M triangles, within it) with and without a matching view length: beyond the data.
    let mut d = doc.clone();
    d["accessors"][0]["count"] = json!(1_000_000_000u64);
    cases.push(("billion.glb", to_glb(&d, &bin), &["declares more than 67108864 triangles"]));
    d["accessors"][0]["count"] = json!(100_000_000u64);
    cases.push(("100m.glb", to_glb(&d, &bin), &["POSITION accessor 0 needs 1200000000 bytes"]));
    d["bufferViews"][0]["byteLength"] = json!(1_200_000_000u64);
    cases.push(("100m-view.glb", to_glb(&d, &bin), &["buffer view 0 reaches byte 1200000000"]));
    // A billion instances of the triangle: 30 levels of nodes with two children each, both the node
    // below (a DAG the spec forbids): 2^30 triangles from 31 nodes. Refused as not a tree.
    let mut d = doc.clone();
    let mut nodes = vec![json!({"mesh": 0})];
    for level in 1..=30 {
        nodes.push(json!({"children": [level - 1, level - 1]}));
    }
    d["nodes"] = json!(nodes);
    d["scenes"][0]["nodes"] = json!([30]);
    cases.push(("dag.glb", to_glb(&d, &bin), &["node 0 is listed as a child 2 times", "must be a tree"]));
    // A cycle reachable from the root, and a root listed twice.
    let mut d = doc.clone();
    d["nodes"] = json!([{"mesh": 0, "children": [1]}, {"children": [0]}]);
    cases.push(("cycle.glb", to_glb(&d, &bin), &["node 0 is a root of the scene twice or also another node's child"]));
    let mut d = doc.clone();
    d["scenes"][0]["nodes"] = json!([0, 0]);
    cases.push(("root-twice.glb", to_glb(&d, &bin), &["node 0 is a root of the scene twice"]));
    // A legal tree of 100 nodes instancing a mesh that declares 2 M triangles (6 M indices; the data is
    // not there): 200 M triangles, refused from the declared counts before any is read.
    let mut d = doc.clone();
    d["accessors"]
        .as_array_mut()
        .unwrap()
        .push(json!({"bufferView": 0, "componentType": 5125, "count": 6_000_000, "type": "SCALAR"}));
    d["meshes"][0]["primitives"][0]["indices"] = json!(1);
    d["nodes"] = json!((0..100).map(|_| json!({"mesh": 0})).collect::<Vec<_>>());
    d["scenes"][0]["nodes"] = json!((0..100).collect::<Vec<_>>());
    cases.push(("instances.glb", to_glb(&d, &bin), &["declares more than 67108864 triangles"]));
    // External uris naming a device or a folder: refused, never read.
    for (file, uri) in [("zero.gltf", "/dev/zero"), ("zero-url.gltf", "file:///dev/zero"), ("folder.gltf", ".")] {
        let mut e = doc.clone();
        e["buffers"][0]["uri"] = json!(uri);
        cases.push((file, serde_json::to_vec(&e).unwrap(), &["is not a regular file"]));
    }
    for (file, bytes, needles) in &cases {
        let name = dir.join(file).display().to_string();
        let err = load_gltf_bytes(bytes, &name, Some(&dir), &LoadOptions::default()).unwrap_err();
        let msg = format!("{err:#}");
        assert!(msg.contains(&name), "{msg}");
        for n in needles.iter() {
            assert!(msg.contains(n), "{file}: no {n:?} in: {msg}");
        }
    }
    let grown = peak_rss().saturating_sub(before);
    eprintln!("peak RSS grew by {:.1} MiB over {} cases", grown as f64 / (1 << 20) as f64, cases.len());
    assert!(grown < 256 << 20, "peak memory grew by {grown} bytes: something was allocated by a declared size");
}

/// Find an input the gltf crate panics on (from the same mutations), check the loader turns it into an
/// error, and that the binary's stderr carries the error and no panic message.
#[test]
fn a_panic_inside_the_loader_prints_no_panic_message() {
    let seeds = seeds();
    let mut rng = StdRng::seed_from_u64(SEED ^ 0xbad);
    let mut found: Option<(String, Vec<u8>, String)> = None;
    for n in 0..200_000 {
        let (name, bytes, _) = mutate(&mut rng, &seeds, n);
        if let Err(e) = load_gltf_bytes(&bytes, &name, Some(Path::new("/nonexistent")), &LoadOptions::default()) {
            let msg = format!("{e:#}");
            if msg.contains("internal inconsistency") {
                found = Some((name, bytes, msg));
                break;
            }
        }
    }
    let Some((name, bytes, msg)) = found else {
        eprintln!("note: no mutated input made the gltf crate panic; the binary check is skipped");
        return;
    };
    eprintln!("{name}: {msg}");
    let dir = common::temp_dir("loader-panic");
    let path: PathBuf = dir.join(Path::new(&name).file_name().unwrap());
    std::fs::write(&path, &bytes).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ashlight"))
        .args([
            "render",
            "--res",
            "8x8",
            "--spp",
            "1",
            "-o",
            dir.join("x.exr").to_str().unwrap(),
            path.to_str().unwrap(),
        ])
        .env_remove("RUST_BACKTRACE")
        .env_remove("ASHLIGHT_DEBUG_LOADER_PANICS")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("internal inconsistency") && stderr.contains(&path.display().to_string()), "{stderr}");
    assert!(!stderr.contains("panicked at"), "the panic message reached the user:\n{stderr}");
}

/// `quiet_panics` returns the panic's message and restores the thread's flag after nested use.
#[test]
fn quiet_panics_is_per_thread_and_returns_the_message() {
    use ashlight::scene::gltf_loader::quiet_panics;
    let r: Result<(), String> = quiet_panics(|| panic!("inner {}", 42));
    let e = r.unwrap_err();
    assert!(e.starts_with("inner 42, at tests/loader_fuzz.rs:"), "{e}");
    let r: Result<(), String> = quiet_panics(|| std::panic::panic_any(7u8));
    assert!(r.unwrap_err().starts_with("a panic without a message, at "));
    assert_eq!(quiet_panics(|| 5).unwrap(), 5);
    // Nested use keeps the outer flag.
    let r = quiet_panics(|| {
        let _ = quiet_panics(|| panic!("nested"));
        panic!("outer after nested")
    });
    assert!(r.unwrap_err().starts_with("outer after nested, at "));
}

/// Found by the fuzz run: a normal-mapped quad whose buffer edit made both triangles repeat a vertex
/// (indices 2, 3, 2 and 0, 0, 1) crashed the process with SIGSEGV inside the mikktspace crate (not a panic: nothing
/// could catch it). Such faces are now kept away from MikkTSpace; the file loads.
#[test]
fn degenerate_triangle_in_a_normal_mapped_mesh_loads() {
    let bin: Vec<u8> = (0..92)
        .map(|i| {
            let hex = "004080bfef00103f000096840000a03f0000803f00000000cc00803f000080bf0000000000000ebf340080bf000000009c000000000000000000803f00000000000080c6b700803f000000000000803f020003000200000000000100";
            u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).unwrap()
        })
        .collect();
    let indices: Vec<u16> = bin[80..92].chunks(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect();
    assert_eq!(indices, [2, 3, 2, 0, 0, 1]);
    let dir = common::temp_dir("loader-degenerate");
    let doc = textured_quad();
    for bytes in [to_glb(&doc, &bin), gltf_text(&doc, &bin)] {
        let scene = load_gltf_bytes(&bytes, "degenerate quad", Some(&dir), &LoadOptions::default()).unwrap();
        assert_eq!(scene.triangles.len(), 2);
        // Both faces repeat a vertex (2, 3, 2 and 0, 0, 1): neither gets a tangent frame.
        assert!(scene.tangents.iter().all(|t| *t == [glam::Vec4::ZERO; 3]), "{:?}", scene.tangents);
    }
}

/// Truncations at every 7th byte (1,500 at most per file) and 2,000 seeded mutations (1 to 4 random bytes each) of each test
/// grid (full and half floats, tiles, an affine map, a background, the 40^3 cloud): every input loads
/// or is an error naming the file; none panics (vdb-rs's asserts and todo!s, and the sizes it read
/// unchecked, were the patched ones: before, a corrupt size aborted the process in an allocation of
/// 16 TB, and blosc was handed headers larger than their buffer).
#[test]
fn corrupt_vdb_files_are_errors_not_panics_or_aborts() {
    use ashlight::scene::density_grid::DensityGrid;
    let dir = common::repo_root().join("assets/media/grids");
    let mut rng = StdRng::seed_from_u64(SEED);
    let mesh = (glam::Vec3::splat(-0.5), glam::Vec3::ONE);
    let id = glam::DMat4::IDENTITY;
    let (mut loaded, mut errors) = (0, 0);
    for f in ["constant.vdb", "half.vdb", "tiles.vdb", "affine.vdb", "background.vdb", "cloud.vdb"] {
        let bytes = std::fs::read(dir.join(f)).unwrap();
        let path = Path::new(f);
        let step = (bytes.len() / 1500).max(7);
        let mut inputs: Vec<Vec<u8>> = (0..bytes.len()).step_by(step).map(|n| bytes[..n].to_vec()).collect();
        for i in 0..2000 {
            let mut b = bytes.clone();
            for _ in 0..1 + i % 4 {
                let at = rng.random_range(0..b.len());
                b[at] = rng.random();
            }
            inputs.push(b);
        }
        for b in &inputs {
            match DensityGrid::from_vdb_bytes(b, path, "density", &id, mesh, "fuzz.gltf: material 'm'") {
                Ok(g) => {
                    assert!(g.data.iter().all(|v| v.is_finite() && *v >= 0.0), "{f}");
                    loaded += 1;
                }
                Err(e) => {
                    let e = e.to_string();
                    assert!(e.contains(f) && e.contains("fuzz.gltf"), "{f}: error without the file: {e}");
                    assert!(!e.contains("could not read it"), "{f}: vdb-rs panicked: {e}");
                    errors += 1;
                }
            }
        }
    }
    eprintln!("vdb mutations: {loaded} loaded, {errors} errors");
    assert!(loaded > 100 && errors > 5_000, "{loaded} loaded, {errors} errors");
}
