//! No branch of the megakernel may be decided by uniforms alone.
//!
//! Mesa 22.3's lavapipe looks for uniform values that alone decide an `if` or a loop bound
//! (`lvp_find_inlinable_uniforms`). When it finds one, it clones the kernel's NIR at every pipeline
//! bind, substitutes the values, optimises it and compiles it again. Every dispatch binds the
//! pipeline, so every dispatch paid 7–48 ms here (README "Speed: How the driver runs the
//! megakernel"). JIT instruction counts do not see that work, and speed is not asserted in tests,
//! so this test checks the cause instead.
//!
//! For each configuration:
//! - the megakernel's SPIR-V is inlined and put in SSA form by `spirv-opt` (spirv-tools);
//! - every conditional branch and switch is traced back through arithmetic, comparisons,
//!   conversions, selects and composites;
//! - loop counters that start at a constant and step by a constant are followed too: lavapipe
//!   inlines a uniform loop bound against such a counter;
//! - other phis, memory other than uniform and push-constant blocks, and built-ins are per-lane.
//!
//! A branch whose condition reaches at least one uniform-block or push-constant load, and nothing
//! per-lane, fails the test.
//!
//! The check is at least as strict as lavapipe's: NIR may still turn a small `if` into a select,
//! which this check does not model.
//!
//! It was checked against the three conditions that caused the recompiles (the loop-limit guard's
//! bound, a constant background's early return, `--hide-env`): each one restored fails the test.

mod common;

use std::collections::{HashMap, HashSet};
use std::process::Command;

use ashlight::gpu_scene::GpuScene;
use ashlight::integrator::{PathTracer, RenderSettings, Strategy};
use ashlight::scene::{default_scene, load_gltf, LoadOptions};
use glam::Vec3;

// SPIR-V opcodes and storage classes used below (SPIR-V 1.6 specification, section 3).
const OP_EXT_INST: u32 = 12;
const OP_CONSTANT_TRUE: u32 = 41;
const OP_SPEC_CONSTANT_OP: u32 = 52;
const OP_VARIABLE: u32 = 59;
const OP_LOAD: u32 = 61;
const OP_ACCESS_CHAIN: u32 = 65;
const OP_IN_BOUNDS_ACCESS_CHAIN: u32 = 66;
const OP_VECTOR_SHUFFLE: u32 = 79;
const OP_COMPOSITE_CONSTRUCT: u32 = 80;
const OP_COMPOSITE_EXTRACT: u32 = 81;
const OP_COMPOSITE_INSERT: u32 = 82;
const OP_COPY_OBJECT: u32 = 83;
const OP_COPY_LOGICAL: u32 = 400;
const OP_IADD: u32 = 128;
const OP_ISUB: u32 = 130;
const OP_PHI: u32 = 245;
const OP_BRANCH_CONDITIONAL: u32 = 250;
const OP_SWITCH: u32 = 251;
const STORAGE_UNIFORM: u32 = 2;
const STORAGE_PUSH_CONSTANT: u32 = 9;

/// Operations whose result depends on their id operands alone (all operands after the result id
/// are ids): conversions, arithmetic, dot products, relational and logical operations, bit
/// operations, select, copies.
fn is_pure_op(op: u32) -> bool {
    matches!(op, 109..=124 | 126..=148 | 154..=191 | 194..=205 | OP_COPY_OBJECT | OP_COPY_LOGICAL)
}

#[derive(Clone, Copy, Default, PartialEq)]
struct Value {
    /// Depends on nothing per-lane (constants, uniform loads, counters).
    pure: bool,
    /// Depends on at least one uniform-block or push-constant load.
    uniform: bool,
}

struct Inst {
    op: u32,
    words: Vec<u32>,
}

fn parse(spirv: &[u32]) -> Vec<Inst> {
    assert_eq!(spirv[0], 0x0723_0203, "not SPIR-V");
    let mut out = Vec::new();
    let mut i = 5;
    while i < spirv.len() {
        let count = (spirv[i] >> 16) as usize;
        assert!(count > 0 && i + count <= spirv.len(), "malformed SPIR-V at word {i}");
        out.push(Inst { op: spirv[i] & 0xffff, words: spirv[i + 1..i + count].to_vec() });
        i += count;
    }
    out
}

/// The conditional branches and switches whose condition is decided by uniforms alone: their
/// condition ids.
fn uniform_only_branches(spirv: &[u32]) -> Vec<u32> {
    let insts = parse(spirv);
    let mut storage: HashMap<u32, u32> = HashMap::new(); // pointer id -> storage class
    let mut constants: HashSet<u32> = HashSet::new();
    let mut value: HashMap<u32, Value> = HashMap::new();
    for inst in &insts {
        match inst.op {
            OP_CONSTANT_TRUE..=OP_SPEC_CONSTANT_OP => {
                constants.insert(inst.words[1]);
                value.insert(inst.words[1], Value { pure: true, uniform: false });
            }
            OP_VARIABLE => {
                storage.insert(inst.words[1], inst.words[2]);
            }
            _ => {}
        }
    }
    // Integer additions and subtractions by result id, for the loop counters.
    let steps: HashMap<u32, (u32, u32)> = insts
        .iter()
        .filter(|i| i.op == OP_IADD || i.op == OP_ISUB)
        .map(|i| (i.words[1], (i.words[2], i.words[3])))
        .collect();
    let get = |value: &HashMap<u32, Value>, id: u32| value.get(&id).copied().unwrap_or_default();
    let join = |value: &HashMap<u32, Value>, ids: &[u32]| {
        let vs: Vec<Value> = ids.iter().map(|&id| get(value, id)).collect();
        Value { pure: vs.iter().all(|v| v.pure), uniform: vs.iter().any(|v| v.uniform) }
    };
    // Blocks come in dominance order and only phis refer forwards; phis are handled without their
    // operands' values, so one pass in order settles every value.
    for inst in &insts {
        let w = &inst.words;
        let result = match inst.op {
            OP_ACCESS_CHAIN | OP_IN_BOUNDS_ACCESS_CHAIN => {
                if let Some(&class) = storage.get(&w[2]) {
                    storage.insert(w[1], class);
                }
                // The pointer is as uniform as its indices (and its base, when that is a chain).
                let base = value.get(&w[2]).copied().unwrap_or(Value { pure: true, uniform: false });
                let indices = join(&value, &w[3..]);
                value.insert(w[1], Value { pure: base.pure && indices.pure, uniform: base.uniform || indices.uniform });
                continue;
            }
            OP_LOAD => match storage.get(&w[2]) {
                Some(&STORAGE_UNIFORM) | Some(&STORAGE_PUSH_CONSTANT) => {
                    let index = value.get(&w[2]).copied().unwrap_or(Value { pure: true, uniform: false });
                    Some((w[1], Value { pure: index.pure, uniform: true }))
                }
                _ => Some((w[1], Value::default())),
            },
            OP_PHI => {
                // A counter: one incoming constant, the other this phi plus or minus a constant.
                let incoming: Vec<u32> = w[2..].chunks(2).map(|p| p[0]).collect();
                let phi = w[1];
                let is_step = |id: u32| match steps.get(&id) {
                    Some(&(a, b)) => (a == phi && constants.contains(&b)) || (b == phi && constants.contains(&a)),
                    None => false,
                };
                let counter = incoming.len() == 2
                    && incoming.iter().any(|id| constants.contains(id))
                    && incoming.iter().any(|&id| is_step(id));
                Some((phi, Value { pure: counter, uniform: false }))
            }
            op if is_pure_op(op) => Some((w[1], join(&value, &w[2..]))),
            OP_COMPOSITE_CONSTRUCT => Some((w[1], join(&value, &w[2..]))),
            OP_COMPOSITE_EXTRACT => Some((w[1], get(&value, w[2]))),
            OP_VECTOR_SHUFFLE | OP_COMPOSITE_INSERT => Some((w[1], join(&value, &w[2..4]))),
            OP_EXT_INST => Some((w[1], join(&value, &w[4..]))),
            _ => None,
        };
        if let Some((id, v)) = result {
            if !constants.contains(&id) {
                value.insert(id, v);
            }
        }
    }
    insts
        .iter()
        .filter(|i| i.op == OP_BRANCH_CONDITIONAL || i.op == OP_SWITCH)
        .map(|i| i.words[0])
        .filter(|&cond| {
            let v = get(&value, cond);
            v.pure && v.uniform
        })
        .collect()
}

/// The kernel inlined into its entry point, its variables in SSA form, constants folded.
fn inlined(spirv: &[u32], dir: &std::path::Path) -> Vec<u32> {
    let input = dir.join("kernel.spv");
    let output = dir.join("kernel.opt.spv");
    std::fs::write(&input, bytemuck::cast_slice(spirv)).unwrap();
    let run = Command::new("spirv-opt")
        .args([
            "--inline-entry-points-exhaustive",
            "--eliminate-dead-functions",
            "--private-to-local",
            "--scalar-replacement=0",
            "--eliminate-local-single-block",
            "--eliminate-local-single-store",
            "--eliminate-local-multi-store",
            "--ccp",
            "--copy-propagate-arrays",
            "--eliminate-dead-code-aggressive",
        ])
        .arg(&input)
        .arg("-o")
        .arg(&output)
        .output()
        .expect("spirv-opt (Debian/Ubuntu package spirv-tools, which .ci/install-system-packages installs)");
    assert!(run.status.success(), "spirv-opt failed: {}", String::from_utf8_lossy(&run.stderr));
    bytemuck::cast_slice(&std::fs::read(&output).unwrap()).to_vec()
}

#[test]
fn no_branch_of_the_megakernel_is_decided_by_uniforms_alone() {
    let ctx = common::validated_context();
    let dir = common::temp_dir("inline-uniforms");
    let root = common::repo_root();
    let opts = LoadOptions::default();
    let base = RenderSettings { width: 8, height: 8, spp: 1, ..Default::default() };
    let map = ashlight::env_map::EnvMap::load(&root.join("assets/envmap/env_asym_64x32.exr")).unwrap();
    let env = ashlight::env_map::EnvLight { map: std::sync::Arc::new(map), scale: 1.0, rotate_deg: 30.0 };
    let cases: Vec<(&str, ashlight::scene::Scene, RenderSettings)> = vec![
        ("default scene", default_scene(&opts).unwrap(), base.clone()),
        (
            "constant background",
            default_scene(&opts).unwrap(),
            RenderSettings { background: Vec3::splat(0.5), ..base.clone() },
        ),
        ("environment map", default_scene(&opts).unwrap(), RenderSettings { env: Some(env.clone()), ..base.clone() }),
        (
            "environment map, hidden, MIS",
            default_scene(&opts).unwrap(),
            RenderSettings { env: Some(env), hide_env: true, strategy: Strategy::Mis, ..base.clone() },
        ),
        ("light BVH", load_gltf(&root.join("assets/manylights/manylights.glb"), &opts).unwrap(), base.clone()),
        (
            "fog with a point light",
            load_gltf(&root.join("assets/media/cornell_fog_point.gltf"), &opts).unwrap(),
            base.clone(),
        ),
        ("density grid", load_gltf(&root.join("assets/media/smoke/cornell_smoke.gltf"), &opts).unwrap(), base.clone()),
        (
            "mirror and glass",
            load_gltf(&root.join("assets/specular/cornell_mirror_glass.gltf"), &opts).unwrap(),
            base.clone(),
        ),
        ("layers (--aov)", default_scene(&opts).unwrap(), RenderSettings { aov: true, ..base.clone() }),
    ];
    let mut failures = Vec::new();
    for (name, scene, settings) in &cases {
        let gpu = GpuScene::upload(&ctx, scene, settings.lighting()).unwrap();
        let pt = PathTracer::new(&ctx, &gpu, scene, settings).unwrap();
        let found = uniform_only_branches(&inlined(&pt.kernel_spirv, &dir));
        eprintln!("{name}: {} branches decided by uniforms alone", found.len());
        if !found.is_empty() {
            failures.push(format!("{name}: conditions %{found:?}"));
        }
    }
    assert!(failures.is_empty(), "branches lavapipe 22.3 would specialise at every dispatch:\n{}", failures.join("\n"));
    common::assert_no_validation_messages(&ctx);
}
