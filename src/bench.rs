//! `ashlight bench`: frame-time benchmark. A frame is one dispatch of `spp_per_frame` samples per
//! pixel, timed by GPU timestamps around the dispatch and by the wall clock around submit + wait.
//! Warm-up frames are run first and excluded. The report is a table on stdout and, with --json, the
//! JSON document described in the README (schema "ashlight-bench/1").

use std::sync::Arc;

use anyhow::Result;
use serde::Serialize;

use crate::gpu_scene::GpuScene;
use crate::integrator::{Counters, PathTracer, RenderSettings};
use crate::metrics::percentile;
use crate::scene::Scene;
use crate::vk::Context;

pub const SCHEMA: &str = "ashlight-bench/1";

#[derive(Serialize, Debug, Clone)]
pub struct Summary {
    pub min: f64,
    pub median: f64,
    pub mean: f64,
    pub p95: f64,
    pub p99: f64,
    pub max: f64,
}

impl Summary {
    pub fn of(values: &[f64]) -> Summary {
        let mut v = values.to_vec();
        v.sort_by(|a, b| a.total_cmp(b));
        Summary {
            min: *v.first().unwrap_or(&f64::NAN),
            median: percentile(&v, 50.0),
            mean: v.iter().sum::<f64>() / v.len().max(1) as f64,
            p95: percentile(&v, 95.0),
            p99: percentile(&v, 99.0),
            max: *v.last().unwrap_or(&f64::NAN),
        }
    }
}

#[derive(Serialize, Debug, Clone)]
pub struct DeviceReport {
    pub name: String,
    pub device_type: String,
    pub driver_name: String,
    pub driver_info: String,
    pub driver_version: String,
    pub vulkan_version: String,
    pub timestamps: bool,
    /// How the kernel read the scene data: "storage" (storage texel buffers) or "sampled" (uniform
    /// texel buffers); see `TexelAccess`.
    pub texel_access: String,
    /// Traversal stack entries in one 64-bit word (the device has shaderInt64; `Limits::shader_int64`).
    pub stack_int64: bool,
}

#[derive(Serialize, Debug, Clone)]
pub struct SceneReport {
    pub name: String,
    pub triangles: usize,
    pub emissive_triangles: usize,
    pub materials: usize,
    pub bvh_nodes: usize,
    pub bvh_references: usize,
    pub bvh_build_ms: f64,
    pub device_bytes: u64,
    /// Each scene buffer on the device.
    pub device_buffers: Vec<BufferReport>,
    pub features: Vec<String>,
    /// How rays found the scene: "cwbvh", "inline" or "ray-query" (`GpuScene::traversal_name`).
    pub traversal: String,
    /// The scene data compiled into the kernel: "triangles", "materials", "light records"
    /// (src/inline_scene.rs).
    pub inlined: Vec<String>,
    pub glsl_compile_ms: f64,
    pub pipeline_creation_ms: f64,
    pub driver_warm_up_ms: f64,
}

#[derive(Serialize, Debug, Clone)]
pub struct BufferReport {
    pub name: String,
    pub bytes: u64,
}

/// Peak resident memory of this process so far (Linux VmHWM), in bytes; None where unknown.
pub fn peak_host_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[derive(Serialize, Debug, Clone)]
pub struct SettingsReport {
    pub width: u32,
    pub height: u32,
    pub spp_per_frame: u32,
    pub frames: u32,
    pub warmup: u32,
    pub max_depth: u32,
    pub rr_depth: u32,
    pub seed: u32,
    /// The estimator: `--sampler`, `--strategy`, `--light-sampler`, `--integrator`.
    pub sampler: String,
    pub strategy: String,
    pub light_sampler: String,
    pub integrator: String,
}

#[derive(Serialize, Debug, Clone)]
pub struct FrameReport {
    pub index: u32,
    /// null without timestamp support
    pub gpu_ms: Option<f64>,
    pub wall_ms: f64,
    pub camera_rays: u64,
    pub extension_rays: u64,
    pub shadow_rays: u64,
}

#[derive(Serialize, Debug, Clone)]
pub struct RaysReport {
    pub camera: u64,
    pub extension: u64,
    pub shadow: u64,
    pub total: u64,
    pub per_sample: f64,
}

#[derive(Serialize, Debug, Clone)]
pub struct BenchReport {
    pub schema: String,
    pub ashlight_version: String,
    pub git_revision: String,
    pub device: DeviceReport,
    pub scene: SceneReport,
    pub settings: SettingsReport,
    pub frames: Vec<FrameReport>,
    /// Over the measured frames; null without timestamps.
    pub gpu_ms: Option<Summary>,
    pub wall_ms: Summary,
    /// Samples (and rays) of all measured frames over their summed GPU time (wall time without
    /// timestamps).
    pub msamples_per_s: f64,
    pub mrays_per_s: f64,
    pub rays: RaysReport,
    pub nonfinite_samples: u64,
    pub traversal_capped: u64,
    /// Peak resident host memory of the process at the end of the run (bytes; null where unknown).
    pub peak_host_bytes: Option<u64>,
}

pub struct BenchOptions {
    pub frames: u32,
    pub warmup: u32,
    pub spp_per_frame: u32,
}

pub fn run(ctx: &Arc<Context>, scene: &Scene, settings: &RenderSettings, opts: &BenchOptions) -> Result<BenchReport> {
    let mut settings = settings.clone();
    settings.shader_cache = false; // time the real GLSL compile
    settings.spp = (opts.warmup + opts.frames).saturating_mul(opts.spp_per_frame);
    let gpu = GpuScene::upload(ctx, scene, settings.lighting())?;
    let mut pt = PathTracer::new(ctx, &gpu, scene, &settings)?;
    for _ in 0..opts.warmup {
        pt.dispatch(opts.spp_per_frame)?;
    }
    let mut frames = Vec::new();
    let mut counters = Counters::default();
    for i in 0..opts.frames {
        let t = pt.dispatch(opts.spp_per_frame)?;
        counters.add(&t.counters);
        frames.push(FrameReport {
            index: i,
            gpu_ms: t.gpu_seconds.map(|s| s * 1e3),
            wall_ms: t.wall_seconds * 1e3,
            camera_rays: t.counters.camera_rays,
            extension_rays: t.counters.extension_rays,
            shadow_rays: t.counters.shadow_rays,
        });
    }
    let gpu_ms: Option<Vec<f64>> = frames.iter().map(|f| f.gpu_ms).collect();
    let wall_ms: Vec<f64> = frames.iter().map(|f| f.wall_ms).collect();
    let time_s = gpu_ms.as_ref().unwrap_or(&wall_ms).iter().sum::<f64>() * 1e-3;
    let samples = settings.width as f64 * settings.height as f64 * opts.spp_per_frame as f64 * opts.frames as f64;
    let info = &ctx.info;
    Ok(BenchReport {
        schema: SCHEMA.into(),
        ashlight_version: env!("CARGO_PKG_VERSION").into(),
        git_revision: env!("ASHLIGHT_GIT_REVISION").into(),
        device: DeviceReport {
            name: info.name.clone(),
            device_type: info.type_name().into(),
            driver_name: info.driver_name.clone(),
            driver_info: info.driver_info.clone(),
            driver_version: info.driver_version_string(),
            vulkan_version: info.api_version_string(),
            timestamps: ctx.limits.timestamp_period_ns.is_some(),
            texel_access: ctx.limits.texel_access.id().into(),
            stack_int64: ctx.limits.shader_int64,
        },
        scene: SceneReport {
            name: scene.name.clone(),
            triangles: gpu.stats.triangles,
            emissive_triangles: gpu.stats.emissive_triangles,
            materials: gpu.stats.materials,
            bvh_nodes: gpu.stats.bvh_nodes,
            bvh_references: gpu.stats.bvh_references,
            bvh_build_ms: gpu.stats.bvh_build_time.as_secs_f64() * 1e3,
            device_bytes: gpu.stats.device_bytes,
            device_buffers: gpu.buffer_sizes().into_iter().map(|(name, bytes)| BufferReport { name, bytes }).collect(),
            features: pt.features.iter().map(|f| f.name().to_string()).collect(),
            traversal: gpu.traversal_name().into(),
            inlined: gpu.inline.parts().into_iter().map(String::from).collect(),
            glsl_compile_ms: pt.shader_compile_time.as_secs_f64() * 1e3,
            pipeline_creation_ms: pt.pipeline_creation_time().as_secs_f64() * 1e3,
            driver_warm_up_ms: pt.driver_warm_up_time.as_secs_f64() * 1e3,
        },
        settings: SettingsReport {
            width: settings.width,
            height: settings.height,
            spp_per_frame: opts.spp_per_frame,
            frames: opts.frames,
            warmup: opts.warmup,
            max_depth: settings.max_depth,
            rr_depth: settings.rr_depth,
            seed: settings.seed,
            sampler: settings.sampler.name().into(),
            strategy: settings.strategy.name().into(),
            light_sampler: settings.light_sampler.name().into(),
            integrator: settings.integrator.name().into(),
        },
        gpu_ms: gpu_ms.as_deref().map(Summary::of),
        wall_ms: Summary::of(&wall_ms),
        msamples_per_s: samples / time_s / 1e6,
        mrays_per_s: counters.total_rays() as f64 / time_s / 1e6,
        rays: RaysReport {
            camera: counters.camera_rays,
            extension: counters.extension_rays,
            shadow: counters.shadow_rays,
            total: counters.total_rays(),
            per_sample: counters.total_rays() as f64 / samples.max(1.0),
        },
        nonfinite_samples: counters.nonfinite_samples,
        traversal_capped: counters.traversal_capped,
        peak_host_bytes: peak_host_bytes(),
        frames,
    })
}

impl BenchReport {
    /// The human-readable table.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let d = &self.device;
        s += &format!(
            "device    {} ({}), driver {} {} ({}), Vulkan {}; scene data as {} texel buffers\n",
            d.name, d.device_type, d.driver_name, d.driver_version, d.driver_info, d.vulkan_version, d.texel_access
        );
        let sc = &self.scene;
        s += &format!(
            "scene     {}: {} triangles ({} emissive), {} BVH nodes over {} triangle references built in {:.1} ms; features {}; traversal {}\n",
            sc.name,
            sc.triangles,
            sc.emissive_triangles,
            sc.bvh_nodes,
            sc.bvh_references,
            sc.bvh_build_ms,
            if sc.features.is_empty() { "(none)".to_string() } else { sc.features.join(", ") },
            sc.traversal
        );
        s += &format!(
            "shaders   GLSL compile {:.1} ms, pipeline creation {:.1} ms, first (empty) dispatch {:.1} ms\n",
            sc.glsl_compile_ms, sc.pipeline_creation_ms, sc.driver_warm_up_ms
        );
        let st = &self.settings;
        s += &format!(
            "frames    {} x {} spp at {}x{} after {} warm-up frames (ashlight {} {})\n",
            st.frames, st.spp_per_frame, st.width, st.height, st.warmup, self.ashlight_version, self.git_revision
        );
        s += &format!(
            "{:<10}{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}\n",
            "ms", "min", "median", "mean", "p95", "p99", "max"
        );
        let row = |name: &str, x: &Summary| {
            format!(
                "{name:<10}{:>10.3}{:>10.3}{:>10.3}{:>10.3}{:>10.3}{:>10.3}\n",
                x.min, x.median, x.mean, x.p95, x.p99, x.max
            )
        };
        if let Some(g) = &self.gpu_ms {
            s += &row("gpu", g);
        }
        s += &row("wall", &self.wall_ms);
        s += &format!(
            "throughput {:.3} Msamples/s, {:.3} Mrays/s ({:.2} rays/sample: {} camera, {} extension, {} shadow)\n",
            self.msamples_per_s,
            self.mrays_per_s,
            self.rays.per_sample,
            self.rays.camera,
            self.rays.extension,
            self.rays.shadow
        );
        s += &format!(
            "guards    {} non-finite samples dropped, {} rays hit the traversal cap\n",
            self.nonfinite_samples, self.traversal_capped
        );
        s
    }
}
