//! The path-tracing pass: specialises and builds the megakernel for a scene, then renders samples
//! progressively in dispatches short enough for a GPU watchdog, accumulating on the device.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Result};
use ash::vk;
use glam::Vec3;
use gpu_allocator::MemoryLocation;

use crate::gpu_scene::GpuScene;
use crate::gpu_types::{binding, stat, Globals, PathPush};
use crate::output::Image;
use crate::scene::Scene;
use crate::shaders::{self, WORKGROUP_SIZE};
use crate::vk::{Buffer, ComputePipeline, Context, TimestampPool};

#[derive(Clone, Debug)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    /// First sample index: renders samples spp_offset .. spp_offset + spp.
    pub spp_offset: u32,
    pub seed: u32,
    /// Path segments including the camera ray (Mitsuba's max_depth): 1 = emitters only, 2 = direct.
    pub max_depth: u32,
    /// Russian roulette from this vertex on (Mitsuba's rr_depth).
    pub rr_depth: u32,
    /// Constant environment radiance.
    pub background: Vec3,
    /// Target device time per dispatch, seconds.
    pub dispatch_seconds: f64,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: 256,
            height: 256,
            spp: 64,
            spp_offset: 0,
            seed: 0,
            max_depth: 8,
            rr_depth: 5,
            background: Vec3::ZERO,
            dispatch_seconds: 0.25,
        }
    }
}

/// Device counters summed over all dispatches.
#[derive(Clone, Copy, Debug, Default)]
pub struct Counters {
    pub camera_rays: u64,
    pub extension_rays: u64,
    pub shadow_rays: u64,
    pub traversal_capped: u64,
    pub nonfinite_samples: u64,
}

pub struct RenderResult {
    pub image: Image,
    /// Samples per pixel actually rendered (less than asked when cancelled).
    pub spp_done: u32,
    pub cancelled: bool,
    pub wall_time: Duration,
    /// Sum of the dispatches' timestamped device time (None without timestamp support).
    pub gpu_time: Option<f64>,
    pub dispatches: usize,
    pub counters: Counters,
    pub shader_compile_time: Duration,
    pub shader_from_cache: bool,
    pub pipeline_creation_time: Duration,
}

/// Check a render request against the device's limits before allocating anything.
pub fn check_limits(ctx: &Context, s: &RenderSettings) -> Result<()> {
    if s.width == 0 || s.height == 0 {
        bail!("resolution {}x{} is empty", s.width, s.height);
    }
    let pixels = s.width as u64 * s.height as u64;
    let accum_bytes = pixels * 16;
    if accum_bytes > ctx.limits.max_storage_buffer_range {
        bail!(
            "resolution {}x{} needs a {} MiB accumulation buffer, beyond this device's {} MiB storage buffer limit (maxStorageBufferRange on {}); render tiles or a lower resolution",
            s.width,
            s.height,
            accum_bytes.div_ceil(1 << 20),
            ctx.limits.max_storage_buffer_range >> 20,
            ctx.info.name
        );
    }
    let groups = [s.width.div_ceil(WORKGROUP_SIZE[0]), s.height.div_ceil(WORKGROUP_SIZE[1])];
    for (axis, (g, max)) in groups.iter().zip(ctx.limits.max_compute_work_group_count).enumerate() {
        if *g > max {
            bail!(
                "resolution {}x{} needs {g} workgroups along axis {axis}, beyond the device limit {max}",
                s.width,
                s.height
            );
        }
    }
    if pixels > u32::MAX as u64 {
        bail!("resolution {}x{} has more pixels than a 32-bit pixel index", s.width, s.height);
    }
    if s.spp_offset as u64 + s.spp as u64 > u32::MAX as u64 {
        bail!("--spp-offset {} + --spp {} exceeds the 32-bit sample index", s.spp_offset, s.spp);
    }
    if s.max_depth == 0 {
        bail!("--max-depth must be at least 1 (1 = emitters seen directly)");
    }
    if !s.background.is_finite() || s.background.min_element() < 0.0 {
        bail!("--background must be finite and non-negative");
    }
    Ok(())
}

pub struct PathTracer {
    ctx: Arc<Context>,
    pipeline: ComputePipeline,
    accum: Buffer,
    stats: Buffer,
    _globals: Buffer,
    timestamps: Option<TimestampPool>,
    settings: RenderSettings,
    pub shader_compile_time: Duration,
    pub shader_from_cache: bool,
}

impl PathTracer {
    pub fn new(ctx: &Arc<Context>, gpu: &GpuScene, scene: &Scene, settings: &RenderSettings) -> Result<PathTracer> {
        check_limits(ctx, settings)?;
        let (cam, _) = scene.camera_frame(settings.width, settings.height);
        let v4 = |v: Vec3| [v.x, v.y, v.z, 0.0];
        let globals = Globals {
            cam_origin: v4(cam.origin),
            cam_right: v4(cam.right),
            cam_up: v4(cam.up),
            cam_forward: v4(cam.forward),
            background: v4(settings.background),
            dims: [settings.width, settings.height, settings.max_depth, settings.rr_depth],
            params: [settings.seed, gpu.emitter_count, gpu.triangle_count, 0],
        };
        let globals_buf = Buffer::storage_with_data(ctx, "globals", bytemuck::bytes_of(&globals))?;
        let pixels = settings.width as u64 * settings.height as u64;
        let accum = Buffer::storage_zeroed(ctx, "accumulation", pixels * 16)?;
        let stats = Buffer::new(
            ctx,
            "device counters",
            (stat::COUNT * 4) as u64,
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;

        let compiled = shaders::compile("pathtrace.comp", &shaders::megakernel_defines(&gpu.features))?;
        let mut bindings: Vec<(u32, &Buffer)> = vec![
            (binding::GLOBALS, &globals_buf),
            (binding::BVH_NODES, &gpu.bvh_nodes),
            (binding::TRI_VERTS, &gpu.tri_verts),
            (binding::MATERIALS, &gpu.materials),
            (binding::ACCUM, &accum),
            (binding::STATS, &stats),
        ];
        if let Some(n) = &gpu.tri_normals {
            bindings.push((binding::TRI_NORMALS, n));
        }
        if let Some(e) = &gpu.emitters {
            bindings.push((binding::EMITTERS, e));
        }
        let pipeline =
            ComputePipeline::new(ctx, "pathtrace", &compiled.spirv, &bindings, std::mem::size_of::<PathPush>() as u32)?;
        Ok(PathTracer {
            ctx: ctx.clone(),
            pipeline,
            accum,
            stats,
            _globals: globals_buf,
            timestamps: TimestampPool::new(ctx)?,
            settings: settings.clone(),
            shader_compile_time: compiled.compile_time,
            shader_from_cache: compiled.from_cache,
        })
    }

    pub fn pipeline_creation_time(&self) -> Duration {
        self.pipeline.creation_time
    }

    /// Render `settings.spp` samples progressively. `on_progress(samples_done)` is called after each
    /// dispatch; `cancel` is checked between dispatches (what has accumulated is kept).
    pub fn render(&mut self, cancel: &AtomicBool, mut on_progress: impl FnMut(u32)) -> Result<RenderResult> {
        let s = self.settings.clone();
        let d = &self.ctx.device;
        let t0 = Instant::now();
        let groups = [s.width.div_ceil(WORKGROUP_SIZE[0]), s.height.div_ceil(WORKGROUP_SIZE[1]), 1];
        let cmd = self.ctx.allocate_command_buffer()?;
        let fence = unsafe { d.create_fence(&vk::FenceCreateInfo::default(), None)? };
        let mut done = 0u32;
        let mut chunk = 1u32;
        let mut counters = Counters::default();
        let mut gpu_time = self.timestamps.as_ref().map(|_| 0.0);
        let mut dispatches = 0usize;
        let mut cancelled = false;

        let result = (|| -> Result<()> {
            while done < s.spp {
                if cancel.load(Ordering::SeqCst) {
                    cancelled = true;
                    break;
                }
                let n = chunk.min(s.spp - done);
                let push = PathPush { sample_base: s.spp_offset + done, sample_count: n };
                unsafe {
                    d.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())?;
                    d.begin_command_buffer(
                        cmd,
                        &vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                    )?;
                    if let Some(ts) = &self.timestamps {
                        ts.record_reset(cmd);
                    }
                    d.cmd_fill_buffer(cmd, self.stats.raw, 0, vk::WHOLE_SIZE, 0);
                    // Previous use: the counter clear (transfer write) and the previous dispatch's
                    // accumulation (shader write). Next use: this dispatch's reads and writes.
                    let barrier = [vk::MemoryBarrier::default()
                        .src_access_mask(vk::AccessFlags::TRANSFER_WRITE | vk::AccessFlags::SHADER_WRITE)
                        .dst_access_mask(vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE)];
                    d.cmd_pipeline_barrier(
                        cmd,
                        vk::PipelineStageFlags::TRANSFER | vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::DependencyFlags::empty(),
                        &barrier,
                        &[],
                        &[],
                    );
                    if let Some(ts) = &self.timestamps {
                        ts.record(cmd, 0, vk::PipelineStageFlags::TOP_OF_PIPE);
                    }
                    self.pipeline.record_dispatch(cmd, bytemuck::bytes_of(&push), groups);
                    if let Some(ts) = &self.timestamps {
                        ts.record(cmd, 1, vk::PipelineStageFlags::BOTTOM_OF_PIPE);
                    }
                    // Previous use: shader writes of the counters. Next use: host reads after the fence.
                    let to_host = [vk::MemoryBarrier::default()
                        .src_access_mask(vk::AccessFlags::SHADER_WRITE)
                        .dst_access_mask(vk::AccessFlags::HOST_READ)];
                    d.cmd_pipeline_barrier(
                        cmd,
                        vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::PipelineStageFlags::HOST,
                        vk::DependencyFlags::empty(),
                        &to_host,
                        &[],
                        &[],
                    );
                    d.end_command_buffer(cmd)?;
                    let cmds = [cmd];
                    let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
                    let wall = Instant::now();
                    d.queue_submit(self.ctx.queue, &submit, fence)
                        .map_err(|e| anyhow!("dispatch submission failed: {e}"))?;
                    d.wait_for_fences(&[fence], true, u64::MAX)
                        .map_err(|e| anyhow!("waiting for the dispatch failed (device lost?): {e}"))?;
                    d.reset_fences(&[fence])?;
                    let wall = wall.elapsed().as_secs_f64();
                    let dt = match &self.timestamps {
                        Some(ts) => {
                            let t = ts.elapsed_seconds()?;
                            *gpu_time.as_mut().unwrap() += t;
                            t
                        }
                        None => wall,
                    };
                    let raw: &[u32] = bytemuck::cast_slice(&self.stats.mapped().unwrap()[..stat::COUNT * 4]);
                    counters.camera_rays += raw[stat::CAMERA_RAYS] as u64;
                    counters.extension_rays += raw[stat::EXTENSION_RAYS] as u64;
                    counters.shadow_rays += raw[stat::SHADOW_RAYS] as u64;
                    counters.traversal_capped += raw[stat::TRAVERSAL_CAPPED] as u64;
                    counters.nonfinite_samples += raw[stat::NONFINITE_SAMPLES] as u64;
                    done += n;
                    dispatches += 1;
                    // Size the next dispatch to the target time (at most doubling, to stay safe).
                    let per_sample = (dt.max(1e-6)) / n as f64;
                    let ideal = (s.dispatch_seconds / per_sample).floor().max(1.0);
                    chunk = (ideal.min(2.0 * n as f64).min(65536.0) as u32).max(1);
                }
                on_progress(done);
            }
            Ok(())
        })();
        unsafe { d.destroy_fence(fence, None) };
        self.ctx.free_command_buffer(cmd);
        result?;

        let bytes = self.accum.read_back(s.width as u64 * s.height as u64 * 16)?;
        let sums: &[[f32; 4]] = bytemuck::cast_slice(&bytes);
        let inv = if done > 0 { 1.0 / done as f32 } else { 0.0 };
        let pixels = sums.iter().map(|p| [p[0] * inv, p[1] * inv, p[2] * inv]).collect();
        Ok(RenderResult {
            image: Image {
                width: s.width,
                height: s.height,
                pixels,
                spp: Some(done as u64),
                spp_offset: Some(s.spp_offset as u64),
                seed: Some(s.seed),
            },
            spp_done: done,
            cancelled,
            wall_time: t0.elapsed(),
            gpu_time,
            dispatches,
            counters,
            shader_compile_time: self.shader_compile_time,
            shader_from_cache: self.shader_from_cache,
            pipeline_creation_time: self.pipeline.creation_time,
        })
    }
}

/// Upload, build and render in one call (the library's simplest entry point).
pub fn render_scene(ctx: &Arc<Context>, scene: &Scene, settings: &RenderSettings) -> Result<RenderResult> {
    check_limits(ctx, settings)?;
    let gpu = GpuScene::upload(ctx, scene, settings.background)?;
    let mut pt = PathTracer::new(ctx, &gpu, scene, settings)?;
    pt.render(&AtomicBool::new(false), |_| {})
}
