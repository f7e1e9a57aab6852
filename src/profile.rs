//! `ashlight profile`: where device time goes. Microbenchmarks of the ways a kernel reads memory
//! (`shaders/profile/loads.comp`: storage, uniform and texel buffers, shared memory, a dynamically
//! indexed local array; at compile-time uniform and at per-lane indices), timed by GPU timestamps;
//! and the megakernel's stages timed inside the kernel with VK_KHR_shader_clock.

use std::sync::Arc;

use anyhow::Result;
use ash::vk;

use crate::gpu_scene::GpuScene;
use crate::gpu_types::{profile_section, PROFILE_SECTIONS, PROFILE_STAGE_NAMES};
use crate::integrator::{PathTracer, RenderSettings};
use crate::scene::Scene;
use crate::shaders;
use crate::vk::{Buffer, ComputePipeline, Context, TexelAccess, TimestampPool};

/// One access kind of `loads.comp` (its LOAD_KIND).
pub const LOAD_KINDS: [(u32, &str); 8] = [
    (0, "none (index arithmetic only)"),
    (1, "storage buffer"),
    (2, "uniform buffer"),
    (3, "uniform texel buffer"),
    (7, "storage texel buffer"),
    (4, "shared memory"),
    (5, "local array (scratch)"),
    (6, "8 texel loads, branch not taken"),
];

#[derive(Clone, Debug)]
pub struct LoadRow {
    pub kind: &'static str,
    pub divergent: bool,
    /// Device time of the whole dispatch.
    pub ms: f64,
    /// Nanoseconds per load per invocation, the index arithmetic (kind 0) subtracted.
    pub ns_per_load: f64,
}

const TABLE: usize = 1024; // entries of loads.comp's TABLE
const GROUPS: u32 = 512;
const ITERATIONS: u32 = 256;

/// Run every (kind, divergence) pair `repeats` times; the median dispatch time of each is reported.
pub fn load_microbenchmarks(ctx: &Arc<Context>, repeats: usize) -> Result<Vec<LoadRow>> {
    let Some(timestamps) = TimestampPool::new(ctx)? else {
        anyhow::bail!("the device's compute queue has no timestamps: nothing to time with");
    };
    // Small entries, so that `v.x & 1` keeps the index chain going without overflow concerns.
    let table: Vec<[u32; 4]> =
        (0..TABLE as u32).map(|i| [i.wrapping_mul(2654435761) >> 28, i & 7, i & 3, i & 1]).collect();
    let bytes: &[u8] = bytemuck::cast_slice(&table);
    let ssbo = Buffer::storage_with_data(ctx, "profile table (storage)", bytes)?;
    let ubo = Buffer::uniform_with_data(ctx, "profile table (uniform)", bytes)?;
    // The table as texels both ways, whichever way the context reads scene data.
    let table_texels =
        |name: &str, access| Buffer::texels_with_access(ctx, name, bytes, vk::Format::R32G32B32A32_UINT, access);
    let texels = table_texels("profile table (uniform texels)", TexelAccess::Sampled)?;
    let storage_texels = table_texels("profile table (storage texels)", TexelAccess::Storage)?;
    let out = Buffer::storage_zeroed(ctx, "profile result", (GROUPS * 64 * 4) as u64)?;
    let mut rows = Vec::new();
    for divergent in [false, true] {
        let mut baseline = 0.0;
        for (kind, name) in LOAD_KINDS {
            let defines = vec![
                ("LOAD_KIND".to_string(), kind.to_string()),
                ("INDEX_DIVERGENT".to_string(), (divergent as u32).to_string()),
            ];
            let compiled = shaders::compile(ctx, "profile/loads.comp", &defines)?;
            let pipeline = ComputePipeline::new(
                ctx,
                "profile loads",
                &compiled.spirv,
                &[(0, &ssbo), (1, &ubo), (2, &texels), (3, &out), (4, &storage_texels)],
                4,
            )?;
            let mut times = Vec::new();
            for _ in 0..repeats.max(1) {
                ctx.one_shot(|cmd| {
                    timestamps.record_reset(cmd);
                    timestamps.record(cmd, 0, vk::PipelineStageFlags::TOP_OF_PIPE);
                    pipeline.record_dispatch(cmd, bytemuck::bytes_of(&ITERATIONS), [GROUPS, 1, 1]);
                    timestamps.record(cmd, 1, vk::PipelineStageFlags::BOTTOM_OF_PIPE);
                })?;
                times.push(timestamps.elapsed_seconds()? * 1e3);
            }
            times.sort_by(f64::total_cmp);
            let ms = times[times.len() / 2];
            if kind == 0 {
                baseline = ms;
            }
            let loads = GROUPS as f64 * 64.0 * ITERATIONS as f64;
            rows.push(LoadRow { kind: name, divergent, ms, ns_per_load: (ms - baseline) * 1e6 / loads });
        }
    }
    Ok(rows)
}

/// The megakernel's stages timed inside the kernel (shaders/integrator/profile.glsl).
#[derive(Clone, Debug)]
pub struct StageProfile {
    /// Clock ticks per stage summed over pixels and measured dispatches (PROFILE_STAGE_NAMES order).
    pub ticks: [u64; PROFILE_SECTIONS],
    /// Median device time of a dispatch with the timers compiled in, and without.
    pub profiled_ms: f64,
    pub plain_ms: f64,
    /// The feature set compiled into the (plain) kernel.
    pub features: String,
    /// Rays of all types traced in the profiled dispatches.
    pub rays: u64,
}

impl StageProfile {
    /// (stage, its share of the SIMD groups' time in the sample loop, part of the row above) rows: the
    /// exclusive stages, with the camera rays' part of closest-hit traversal, then the rest of the loop.
    pub fn shares(&self) -> Vec<(String, f64, bool)> {
        use profile_section::*;
        let t = &self.ticks;
        let total = t[TOTAL].max(1) as f64;
        let share = |i: usize| (PROFILE_STAGE_NAMES[i].to_string(), t[i] as f64 / total, i == TRACE_CAMERA);
        let nee_only = t[NEE].saturating_sub(t[SHADOW]);
        // The exclusive stages (NEE includes SHADOW; TRACE_CAMERA is a part of TRACE).
        let exclusive = [SURFACE, BSDF, SAMPLES, RNG, EMISSION];
        let accounted = t[TRACE] + t[NEE] + exclusive.iter().map(|&i| t[i]).sum::<u64>();
        let mut rows = vec![share(TRACE), share(TRACE_CAMERA), share(SHADOW)];
        rows.push(("next-event estimation without its shadow ray".into(), nee_only as f64 / total, false));
        rows.extend(exclusive.map(share));
        rows.push((
            "rest: the loop's own control, state blends, the timers".into(),
            t[TOTAL].saturating_sub(accounted) as f64 / total,
            false,
        ));
        rows
    }

    /// SIMD occupancy of traversal: (node visits per lane-iteration, triangle tests per lane-iteration),
    /// each the work the lanes needed over the group iterations run times the subgroup size.
    pub fn occupancy(&self, subgroup_size: u32) -> (f64, f64) {
        use profile_section::*;
        let t = &self.ticks;
        let s = subgroup_size.max(1) as f64;
        (
            t[NODE_VISITS] as f64 / (t[NODE_ITERATIONS].max(1) as f64 * s),
            t[TRI_TESTS] as f64 / (t[TRI_ITERATIONS].max(1) as f64 * s),
        )
    }

    /// Node visits and triangle tests per ray traced.
    pub fn per_ray(&self) -> (f64, f64) {
        let rays = self.rays.max(1) as f64;
        let t = &self.ticks;
        (t[profile_section::NODE_VISITS] as f64 / rays, t[profile_section::TRI_TESTS] as f64 / rays)
    }
}

/// Time the scene's megakernel by stage: `frames` dispatches of `spp_per_frame` after one warm-up, with
/// the stage timers compiled in, then the same without them (the timers' own cost).
pub fn stage_profile(
    ctx: &Arc<Context>,
    scene: &Scene,
    settings: &RenderSettings,
    frames: u32,
    spp_per_frame: u32,
) -> Result<StageProfile> {
    let gpu = GpuScene::upload(ctx, scene, settings.lighting())?;
    let run = |profile: bool| -> Result<(f64, [u64; PROFILE_SECTIONS], String, u64)> {
        let s = RenderSettings { profile_stages: profile, ..settings.clone() };
        let mut tracer = PathTracer::new(ctx, &gpu, scene, &s)?;
        tracer.dispatch(spp_per_frame)?;
        let mut times = Vec::new();
        let mut ticks = [0u64; PROFILE_SECTIONS];
        let mut rays = 0;
        for _ in 0..frames.max(1) {
            let t = tracer.dispatch(spp_per_frame)?;
            rays += t.counters.camera_rays + t.counters.extension_rays + t.counters.shadow_rays;
            times.push(t.gpu_seconds.unwrap_or(t.wall_seconds) * 1e3);
            if let Some(st) = tracer.stage_ticks() {
                for (a, b) in ticks.iter_mut().zip(st) {
                    *a += b;
                }
            }
        }
        times.sort_by(f64::total_cmp);
        Ok((times[times.len() / 2], ticks, shaders::feature_list(&tracer.features), rays))
    };
    let (profiled_ms, ticks, _, rays) = run(true)?;
    let (plain_ms, _, features, _) = run(false)?;
    Ok(StageProfile { ticks, profiled_ms, plain_ms, features, rays })
}
