//! The path-tracing pass: specialises and builds the megakernel for a scene and an estimator variant,
//! then renders samples progressively in dispatches short enough for a GPU watchdog, accumulating on
//! the device.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Result};
use ash::vk;
use glam::Vec3;
use gpu_allocator::MemoryLocation;

use crate::gpu_scene::GpuScene;
use crate::gpu_types::{binding, stat, Globals, PathPush, AOV_STRIDE, PROFILE_SECTIONS};
use crate::light_bvh::LightBvh;
use crate::output::{AovImages, Image};
use crate::scene::Scene;
use crate::shaders::{self, Feature, WORKGROUP_SIZE};
use crate::vk::{Buffer, ComputePipeline, Context, TimestampPool};

/// How direct light is estimated at each vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategy {
    /// BSDF sampling only: emitters count where sampled rays happen to hit them.
    Bsdf,
    /// Light sampling (next-event estimation) only: emitters hit by BSDF-sampled rays are not counted.
    Light,
    /// Both, combined by multiple importance sampling with the power heuristic (Veach 1995).
    Mis,
}

impl Strategy {
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Bsdf => "bsdf",
            Strategy::Light => "light",
            Strategy::Mis => "mis",
        }
    }
}

/// How next-event estimation chooses an emitter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightSampler {
    /// In proportion to emitted power (alias table, O(1)): blind to distance and orientation.
    Power,
    /// By a light BVH (src/light_bvh.rs): importance by power, distance and orientation at the
    /// shading point, O(log n).
    Bvh,
    /// The light BVH from [`LightSampler::AUTO_BVH_EMITTERS`] emitters on (below, its cost per sample
    /// buys nothing: measured 1.2x slower on the Cornell box), power sampling otherwise.
    Auto,
}

impl LightSampler {
    pub const AUTO_BVH_EMITTERS: u32 = 64;

    pub fn name(self) -> &'static str {
        match self {
            LightSampler::Power => "power",
            LightSampler::Bvh => "bvh",
            LightSampler::Auto => "auto",
        }
    }
}

/// Which light transport the megakernel computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrator {
    /// Full path tracing.
    Path,
    /// Direct illumination: emission plus one bounce of direct light (path tracing limited to two
    /// segments).
    Direct,
    /// Whitted (1980): direct light at diffuse vertices, recursion through mirrors and glass up to the
    /// path length limit, no indirect diffuse. Always uses light sampling.
    Whitted,
}

impl Integrator {
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Path => "path",
            Integrator::Direct => "direct",
            Integrator::Whitted => "whitted",
        }
    }
}

/// Russian roulette: how a path decides to stop early (unbiased: survivors are divided by q).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RussianRoulette {
    /// Never: paths run to max_depth.
    Off,
    /// Survive with this constant probability.
    Constant(f32),
    /// Survive with min(max component of the throughput, 0.95) (Mitsuba's and pbrt's rule).
    Throughput,
}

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
    pub rr: RussianRoulette,
    /// Light sampling, BSDF sampling, or both with MIS.
    pub strategy: Strategy,
    /// How light sampling chooses an emitter.
    pub light_sampler: LightSampler,
    pub integrator: Integrator,
    /// Auxiliary layers: per-bounce radiance, albedo, normal, depth, variance.
    pub aov: bool,
    /// Constant environment radiance.
    pub background: Vec3,
    /// An environment map (`--env`, `--env-scale`, `--env-rotate`); excludes `background`.
    pub env: Option<crate::env_map::EnvLight>,
    /// Camera rays do not see the environment (`--hide-env`); it still lights the scene.
    pub hide_env: bool,
    /// Target device time per dispatch, seconds; None: the device's default
    /// ([`default_dispatch_seconds`]).
    pub dispatch_seconds: Option<f64>,
    /// Reuse compiled SPIR-V from the disk cache (benchmarks turn this off to time the compile).
    pub shader_cache: bool,
    /// Compile the in-kernel stage timers (`ashlight profile`; needs VK_KHR_shader_clock).
    pub profile_stages: bool,
    /// Scattering events in media per path (`--max-scatter`; 1 = single scattering; u32::MAX: no
    /// limit). Beyond it a medium only attenuates.
    pub max_scatter: u32,
    /// Transmittance estimator in heterogeneous media (`--transmittance`; density grids only).
    pub transmittance: Transmittance,
    /// The majorant of density grids: the coarse grid, or one global bound (a debug knob).
    pub majorant: crate::scene::density_grid::MajorantMode,
    /// Every majorant times this (>= 1; a debug knob: looser bounds, the same expected image).
    pub majorant_loosen: f32,
    /// How each sample's random numbers are drawn (`--sampler`).
    pub sampler: Sampler,
    /// Path regeneration on or off (None: on below [`PATH_REGENERATION_MAX_TRIANGLES`]); the image is
    /// the same either way, only the time differs.
    pub path_regeneration: Option<bool>,
    /// Draw a path segment's random numbers before its traversal, where the kernel knows how many it
    /// takes (shaders/sampling/rng.glsl, RNG_DRAW_AHEAD); off computes each where it is used. The
    /// numbers, and so the image, are the same either way (a switch for tests).
    pub draw_ahead: bool,
}

/// How the random numbers of a pixel's samples are drawn (shaders/sampling/rng.glsl). Both are keyed by
/// (pixel, sample index, draw number, seed), so any sample range renders on its own and identically.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Sampler {
    /// Padded Owen-scrambled Sobol' (Burley 2020; pbrt-v4's PaddedSobolSampler): each draw of a path is
    /// a 1D or 2D low-discrepancy sequence over the pixel's samples, randomised per pixel and draw.
    /// Unbiased, and stratified: at equal samples the error is lower than independent sampling's.
    #[default]
    Sobol,
    /// Independent uniform numbers (a counter-based hash). The variance layer's formula (sample
    /// variance / spp) is the variance of the pixel mean only for these, so `compare` needs them.
    Independent,
}

impl Sampler {
    pub fn name(self) -> &'static str {
        match self {
            Sampler::Sobol => "sobol",
            Sampler::Independent => "independent",
        }
    }
    /// The shader define that selects this sampler in shaders/sampling/rng.glsl (none: independent).
    pub fn defines(self) -> Vec<(String, String)> {
        match self {
            Sampler::Sobol => vec![("SAMPLER_SOBOL".into(), "1".into())],
            Sampler::Independent => vec![],
        }
    }
    /// The field a render record's estimator settings carry for this sampler (none for independent:
    /// records from before the Sobol' sampler existed are independent).
    pub fn record_field(self) -> Option<&'static str> {
        match self {
            Sampler::Sobol => Some("sampler=sobol"),
            Sampler::Independent => None,
        }
    }
    pub fn parse(s: &str) -> Result<Sampler> {
        match s {
            "sobol" => Ok(Sampler::Sobol),
            "independent" => Ok(Sampler::Independent),
            _ => bail!("sampler '{s}': expected sobol or independent"),
        }
    }
}

/// How heterogeneous media estimate transmittance (shaders/media/heterogeneous.glsl MEDIA_TRANSMITTANCE).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Transmittance {
    /// Ratio tracking (unbiased; free flights by delta tracking).
    Ratio,
    /// Delta tracking's 0/1 estimate (unbiased).
    Track,
    /// Fixed-step ray marching with this step in scene units (biased; free flights invert the marched
    /// optical depth).
    March(f32),
}

impl Transmittance {
    pub fn name(self) -> String {
        match self {
            Transmittance::Ratio => "ratio".into(),
            Transmittance::Track => "track".into(),
            Transmittance::March(h) => format!("march:{h}"),
        }
    }
    /// `ratio`, `track` or `march:STEP`.
    pub fn parse(s: &str) -> Result<Transmittance> {
        match s {
            "ratio" => Ok(Transmittance::Ratio),
            "track" => Ok(Transmittance::Track),
            _ => {
                let step = s
                    .strip_prefix("march:")
                    .and_then(|h| h.parse::<f32>().ok())
                    .filter(|h| h.is_finite() && *h > 0.0)
                    .ok_or_else(|| {
                        anyhow::anyhow!("transmittance '{s}': expected ratio, track or march:STEP with STEP > 0")
                    })?;
                Ok(Transmittance::March(step))
            }
        }
    }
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
            rr: RussianRoulette::Throughput,
            strategy: Strategy::Light,
            light_sampler: LightSampler::Auto,
            integrator: Integrator::Path,
            aov: false,
            background: Vec3::ZERO,
            env: None,
            hide_env: false,
            dispatch_seconds: None,
            shader_cache: true,
            profile_stages: false,
            max_scatter: u32::MAX,
            transmittance: Transmittance::Ratio,
            majorant: crate::scene::density_grid::MajorantMode::Grid,
            majorant_loosen: 1.0,
            sampler: Sampler::Sobol,
            path_regeneration: None,
            draw_ahead: true,
        }
    }
}

impl RenderSettings {
    /// What lights the scene besides its emitters (for [`GpuScene::upload`]).
    pub fn lighting(&self) -> crate::gpu_scene::Lighting {
        crate::gpu_scene::Lighting { background: self.background, env: self.env.clone() }
    }

    /// The path length limit the shader uses: the direct integrator stops after two segments.
    pub fn effective_max_depth(&self) -> u32 {
        match self.integrator {
            Integrator::Direct => self.max_depth.min(2),
            _ => self.max_depth,
        }
    }

    /// The estimator switches as shader defines (see shaders/pathtrace.comp).
    pub fn integrator_defines(&self) -> Vec<(String, String)> {
        let (mode, q) = match self.rr {
            RussianRoulette::Off => (0, 1.0),
            RussianRoulette::Constant(q) => (1, q),
            RussianRoulette::Throughput => (2, 0.95),
        };
        // Whitted's direct light is light sampling alone: there is no BSDF-sampled diffuse ray to share
        // the estimate with.
        let strategy = if self.integrator == Integrator::Whitted { Strategy::Light } else { self.strategy };
        let kind = match self.integrator {
            Integrator::Path | Integrator::Direct => 0,
            Integrator::Whitted => 2,
        };
        let mut d: Vec<(String, String)> = vec![
            ("INTEGRATOR_KIND".into(), kind.to_string()),
            ("INTEGRATOR_STRATEGY".into(), (strategy as u32).to_string()),
            ("INTEGRATOR_RR_MODE".into(), mode.to_string()),
            // A float literal with enough digits to round-trip.
            ("INTEGRATOR_RR_Q".into(), format!("{q:.9e}")),
        ];
        d.extend(self.sampler.defines());
        d
    }
}

/// Device counters summed over dispatches.
#[derive(Clone, Copy, Debug, Default)]
pub struct Counters {
    pub camera_rays: u64,
    pub extension_rays: u64,
    pub shadow_rays: u64,
    pub traversal_capped: u64,
    pub nonfinite_samples: u64,
    /// Medium stack overflows and media loops that hit their bound (FEATURE_MEDIA).
    pub media_capped: u64,
}

impl Counters {
    pub fn add(&mut self, o: &Counters) {
        self.camera_rays += o.camera_rays;
        self.extension_rays += o.extension_rays;
        self.shadow_rays += o.shadow_rays;
        self.traversal_capped += o.traversal_capped;
        self.nonfinite_samples += o.nonfinite_samples;
        self.media_capped += o.media_capped;
    }
    pub fn total_rays(&self) -> u64 {
        self.camera_rays + self.extension_rays + self.shadow_rays
    }
}

/// The direction of `PathTracer::record_sums_copy`.
#[derive(Clone, Copy)]
enum SumsCopy {
    Save,
    Restore,
}

/// What one dispatch did: its timing, or (on a driver with a loop limiter) that it was cut short and
/// undone.
enum Dispatched {
    Done(DispatchTiming),
    Cut { invocations: u32, gpu_seconds: Option<f64>, wall_seconds: f64 },
}

/// One dispatch: its timestamped device time (None without timestamps), wall time around the
/// submission and fence wait, and its counters.
#[derive(Clone, Copy, Debug)]
pub struct DispatchTiming {
    pub samples_per_pixel: u32,
    pub gpu_seconds: Option<f64>,
    pub wall_seconds: f64,
    pub counters: Counters,
}

/// Path regeneration (shaders/pathtrace.comp, PATH_REGENERATION) below this many triangles. Measured
/// (GPU time, alternating pairs, both lavapipes): 7-8 % faster on the default scene and 6-7 % on the
/// fog Cornell box, but 6 % (Mesa 22.3) and 18 % (Mesa 25.0) slower on the 331k-triangle
/// ConferenceRoom, where lanes at different depths break the coherence of the camera rays that a deep
/// BVH's traversal rewards. The 144k-triangle bunny on a floor was within noise; the bound sits below it.
pub const PATH_REGENERATION_MAX_TRIANGLES: u32 = 100_000;

/// The device time a dispatch aims at when `RenderSettings::dispatch_seconds` is None. GPUs: 0.25 s,
/// well under display watchdogs. CPU devices (lavapipe) have no watchdog, and there a dispatch pays
/// for its SIMD groups' tails (every group waits for its slowest lane's last path) and its submission:
/// 2 s. Measured with `dispatch_size`'s balanced last dispatches, default scene 256², GPU time, medians
/// of alternating pairs: 64 spp 0.93× (Mesa 22.3, 12–15 dispatches → 6) and 0.96× (Mesa 25.0);
/// 256 spp 0.78× (Mesa 22.3, 54–66 dispatches → 10); images bit-identical (README "Speed").
pub fn default_dispatch_seconds(info: &crate::vk::DeviceInfo) -> f64 {
    if info.device_type == ash::vk::PhysicalDeviceType::CPU {
        2.0
    } else {
        0.25
    }
}

/// How much larger than the last one the next dispatch may be. Each dispatch is sized from the last
/// one's time, scaled linearly; a render starts with one sample per pixel. GPUs: twice, as display
/// watchdogs end dispatches that overrun. CPU devices have no watchdog, and the linear scaling
/// errs on the long side there (a small dispatch pays more per sample for its groups' tails and its
/// submission), so they may grow to the time target at once: with twice, a 64-spp render of the
/// default scene spent 1 + 2 + 4 + 8 + 16 of its samples in small dispatches (6 dispatches, 3 with
/// 16 times; README "Speed").
pub fn max_dispatch_growth(info: &crate::vk::DeviceInfo) -> f64 {
    if info.device_type == ash::vk::PhysicalDeviceType::CPU {
        16.0
    } else {
        2.0
    }
}

/// The stride, coprime to `n`, nearest to n / phi (golden ratio): i -> i * stride mod n is a
/// permutation of 0..n under which any run of consecutive i lands evenly spread over 0..n (a
/// rank-1 lattice, the Fibonacci one as n grows).
pub fn golden_stride(n: u32) -> u32 {
    if n <= 2 {
        return 1;
    }
    fn gcd(a: u32, b: u32) -> u32 {
        if b == 0 {
            a
        } else {
            gcd(b, a % b)
        }
    }
    let target = (n as f64 / 1.618_033_988_749_895).round() as u32;
    (0..n).flat_map(|d| [target + d, target.saturating_sub(d)]).find(|&p| p > 0 && p < n && gcd(p, n) == 1).unwrap_or(1)
}

/// The megakernel's workgroup-to-tile strides (`Globals::params.w`; shaders/pathtrace.comp
/// `tile_of_workgroup`) for a width x height film in tiles of WORKGROUP_SIZE: x in the low 16 bits,
/// y in the high ones (a grid has at most 65535 workgroups along an axis).
pub fn tile_strides(width: u32, height: u32) -> u32 {
    let tiles_x = width.div_ceil(WORKGROUP_SIZE[0]).min(0xffff);
    let tiles_y = height.div_ceil(WORKGROUP_SIZE[1]).min(0xffff);
    golden_stride(tiles_x) | golden_stride(tiles_y) << 16
}

/// Samples per pixel of the next dispatch, with `remaining` still to render, `chunk` the size that
/// meets the time target and `cap` the driver's bound (`chunk <= cap`). The last dispatches are
/// balanced: what would be left after this one, if less than half of it, joins it (within the cap),
/// and the last two are otherwise split evenly. So a render does not end on a dispatch of a few
/// samples, where the SIMD groups' tails (each waits for its slowest lane's last path) cost the most.
pub fn dispatch_size(remaining: u32, chunk: u32, cap: u32) -> u32 {
    if remaining <= chunk.saturating_add(chunk / 2) && remaining <= cap {
        remaining
    } else if remaining < chunk.saturating_mul(2) {
        remaining.div_ceil(2)
    } else {
        chunk
    }
}

/// Samples per pixel a dispatch may hold on a driver with a loop limiter (lavapipe, see
/// `DeviceInfo::has_loop_limiter`): half the driver's budget of 65535 loop iterations per SIMD group,
/// at an assumed 32 traversal iterations per ray (the default scene needs 13, large scenes 20–40) and
/// the most rays a sample can trace (2 per path segment). The shader's guard turns a dispatch that
/// still overran into an error.
/// With the light BVH, each segment also descends it (light sampling) and may re-walk a bit trail (MIS):
/// `light_bvh_depth` + 1 iterations each.
pub fn max_spp_per_dispatch(info: &crate::vk::DeviceInfo, max_depth: u32, light_bvh_depth: Option<u32>) -> u32 {
    max_spp_per_dispatch_with(info, max_depth, light_bvh_depth, TRAVERSAL_ITERATIONS_PER_RAY)
}

/// The CWBVH traversal loop iterations per ray that [`max_spp_per_dispatch`] assumes.
pub const TRAVERSAL_ITERATIONS_PER_RAY: u64 = 32;

/// [`max_spp_per_dispatch`] at `per_ray` traversal loop iterations per ray: 0 for the inline
/// traversal (shaders/bvh/inline.glsl), which has no loop. Its larger dispatches (the default scene
/// at 256 spp: 3 dispatches instead of 7) took 0.899 of the time (6 pairs, Mesa 22.3; README "Speed").
pub fn max_spp_per_dispatch_with(
    info: &crate::vk::DeviceInfo,
    max_depth: u32,
    light_bvh_depth: Option<u32>,
    per_ray: u64,
) -> u32 {
    if !info.has_loop_limiter() {
        return u32::MAX;
    }
    let light_bvh = light_bvh_depth.map_or(0, |d| 2 * (d as u64 + 1) * max_depth as u64);
    let iterations_per_sample = per_ray * (2 * max_depth as u64 + 1) + max_depth as u64 + 1 + light_bvh;
    (32768 / iterations_per_sample).max(1) as u32
}

pub struct RenderResult {
    pub image: Image,
    /// With `aov`: the auxiliary layers.
    pub aov: Option<AovImages>,
    /// Samples per pixel actually rendered (less than asked when cancelled).
    pub spp_done: u32,
    pub cancelled: bool,
    pub wall_time: Duration,
    /// Sum of the dispatches' timestamped device time (None without timestamp support).
    pub gpu_time: Option<f64>,
    pub dispatches: usize,
    /// Dispatches the driver's loop limiter cut short (not in `dispatches`), undone and retried
    /// with fewer samples (their time is in `gpu_time`).
    pub cut_dispatches: u32,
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
    let per_pixel = if s.aov { 16 * AOV_STRIDE as u64 } else { 16 };
    let bytes = pixels * per_pixel;
    if bytes > ctx.limits.max_storage_buffer_range {
        bail!(
            "resolution {}x{}{} needs a {} MiB accumulation buffer, beyond this device's {} MiB storage buffer limit (maxStorageBufferRange on {}); render tiles or a lower resolution",
            s.width,
            s.height,
            if s.aov { " with --aov" } else { "" },
            bytes.div_ceil(1 << 20),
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
    if let RussianRoulette::Constant(q) = s.rr {
        if !(q > 0.0 && q <= 1.0) {
            bail!("constant Russian roulette survival probability {q} must be in (0, 1]");
        }
    }
    if !s.background.is_finite() || s.background.min_element() < 0.0 {
        bail!("--background must be finite and non-negative");
    }
    if let Some(env) = &s.env {
        if s.background != Vec3::ZERO {
            bail!("--env and --background are exclusive: the environment map is the background");
        }
        if !(env.scale.is_finite() && env.scale >= 0.0) {
            bail!("--env-scale must be finite and non-negative");
        }
        if !env.rotate_deg.is_finite() {
            bail!("--env-rotate must be finite");
        }
    }
    Ok(())
}

/// The density grids' buffers (shaders/media/grid.glsl): GRID_HEADER_TEXELS header texels per grid and
/// one R32F value buffer with every dense array and majorant grid, the majorants rebuilt per
/// `settings.majorant` and loosened by `settings.majorant_loosen`. Refused beyond the device's
/// maxTexelBufferElements (2^27 texels on lavapipe: 512 MiB, more than one 128 MiB storage binding).
fn grid_buffers(ctx: &Arc<Context>, scene: &Scene, settings: &RenderSettings) -> Result<(Buffer, Buffer)> {
    if !(settings.majorant_loosen.is_finite() && settings.majorant_loosen >= 1.0) {
        bail!("majorant loosening {} must be finite and >= 1", settings.majorant_loosen);
    }
    let mut headers: Vec<[u32; 4]> = Vec::new();
    let mut values: Vec<f32> = Vec::new();
    for mg in &scene.density_grids {
        let mut g = mg.grid.clone();
        if settings.majorant != crate::scene::density_grid::MajorantMode::Grid || settings.majorant_loosen != 1.0 {
            g.build_majorant(settings.majorant, settings.majorant_loosen);
        }
        let data = values.len() as u64;
        values.extend_from_slice(&g.data);
        let maj = values.len() as u64;
        values.extend_from_slice(&g.majorant);
        if values.len() as u64 > ctx.limits.max_texel_buffer_elements || maj > u32::MAX as u64 {
            bail!(
                "{}: density grids of {} values in all, more than this device's largest texel buffer ({} texels, maxTexelBufferElements on {})",
                g.name,
                values.len(),
                ctx.limits.max_texel_buffer_elements,
                ctx.info.name
            );
        }
        let m = g.grid_from_world;
        for r in 0..3 {
            headers.push(m.row(r).to_array().map(f32::to_bits));
        }
        headers.push([g.dims.x, g.dims.y, g.dims.z, data as u32]);
        headers.push([g.majorant_dims.x, g.majorant_dims.y, g.majorant_dims.z, maj as u32]);
        headers.push([(g.cell as f32).to_bits(), 0, 0, 0]);
    }
    let h =
        Buffer::texels_with_data(ctx, "grid headers", bytemuck::cast_slice(&headers), vk::Format::R32G32B32A32_UINT)?;
    let v = Buffer::texels_with_data(ctx, "grid values", bytemuck::cast_slice(&values), vk::Format::R32_SFLOAT)?;
    Ok((h, v))
}

/// The accumulation buffer's sums per pixel, and the layers' sums (AOV_STRIDE per pixel) with `aov`.
pub type RawSums = (Vec<[f32; 4]>, Option<Vec<[f32; 4]>>);

pub struct PathTracer {
    ctx: Arc<Context>,
    pipeline: ComputePipeline,
    accum: Buffer,
    aov: Option<Buffer>,
    /// On drivers with a loop limiter: copies of `accum` and `aov` from before the last dispatch, so
    /// a dispatch the driver cut short is undone and retried with fewer samples (`render_until`).
    backup: Option<(Buffer, Option<Buffer>)>,
    /// The most samples per dispatch `render_until` still tries, halved after each cut dispatch.
    loop_cap: u32,
    /// Dispatches the driver cut short, undone and retried with fewer samples.
    pub cut_dispatches: u32,
    _tri_light_pmf: Option<Buffer>,
    _media: Option<Buffer>,
    /// Density grids: headers and values (FEATURE_MEDIA_GRID).
    _grids: Option<(Buffer, Buffer)>,
    /// With the light BVH: its nodes and (for MIS) the bit trail per triangle.
    _light_bvh: Option<(Buffer, Option<Buffer>)>,
    /// Deepest leaf of the light BVH, when it is used (bounds the loop budget of a dispatch).
    light_bvh_depth: Option<u32>,
    /// Lanes start their next sample as soon as their path ends (shaders/pathtrace.comp
    /// PATH_REGENERATION), or wait for their subgroup (large scenes).
    pub path_regeneration: bool,
    stats: Buffer,
    _globals: Buffer,
    /// With `profile_stages`: clock ticks per pixel and stage of the last dispatch.
    profile: Option<Buffer>,
    timestamps: Option<TimestampPool>,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    settings: RenderSettings,
    /// Samples per pixel accumulated so far.
    pub samples_done: u32,
    /// Samples per pixel of the next dispatch of `render_until`, as sized by the previous ones (so a
    /// caller that renders in steps, like `converge`, does not start each step from one sample).
    dispatch_chunk: u32,
    pub features: crate::shaders::FeatureSet,
    pub shader_compile_time: Duration,
    pub shader_from_cache: bool,
    /// The dispatch of one workgroup with no samples that `new` runs, so that a driver compiling the
    /// kernel at its first launch does it there.
    pub driver_warm_up_time: Duration,
    /// The megakernel's SPIR-V as compiled for this scene, settings and device (tests inspect it:
    /// `tests/inline_uniforms.rs`).
    pub kernel_spirv: Vec<u32>,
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
            dims: [settings.width, settings.height, settings.effective_max_depth(), settings.rr_depth],
            params: [
                settings.seed,
                gpu.emitter_count,
                gpu.triangle_count,
                tile_strides(settings.width, settings.height),
            ],
            scene: [scene.ray_offset_scale(), 0.0, 0.0, 0.0],
            bvh_root: gpu.bvh_root,
            env: gpu.env_params,
            env_dims: [
                gpu.env_map.as_ref().map(|e| e.width).unwrap_or(0),
                gpu.env_map.as_ref().map(|e| e.height).unwrap_or(0),
                settings.hide_env as u32,
                0,
            ],
        };
        let globals_buf = Buffer::uniform_with_data(ctx, "globals", bytemuck::bytes_of(&globals))?;
        let pixels = settings.width as u64 * settings.height as u64;
        let accum = Buffer::storage_zeroed(ctx, "accumulation", pixels * 16)?;
        let aov = if settings.aov {
            Some(Buffer::storage_zeroed(ctx, "auxiliary layers", pixels * 16 * AOV_STRIDE as u64)?)
        } else {
            None
        };
        let backup = if ctx.info.has_loop_limiter() {
            let a = Buffer::storage_zeroed(ctx, "accumulation backup", pixels * 16)?;
            let l = match settings.aov {
                true => Some(Buffer::storage_zeroed(ctx, "auxiliary layers backup", pixels * 16 * AOV_STRIDE as u64)?),
                false => None,
            };
            Some((a, l))
        } else {
            None
        };
        let stats = Buffer::new(
            ctx,
            "device counters",
            (stat::COUNT * 4) as u64,
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;

        let mut features = gpu.features.clone();
        if settings.aov {
            features.insert(Feature::Aov);
        }
        let mut defines = shaders::megakernel_defines(&features);
        defines.extend(settings.integrator_defines());
        defines.extend(gpu.inline.defines());
        if ctx.info.has_loop_limiter() {
            defines.push(("LOOP_LIMIT_GUARD".into(), "1".into()));
        }
        let path_regeneration =
            settings.path_regeneration.unwrap_or(gpu.triangle_count < PATH_REGENERATION_MAX_TRIANGLES);
        defines.push(("PATH_REGENERATION".into(), (path_regeneration as u32).to_string()));
        if !settings.draw_ahead {
            defines.push(("RNG_NO_DRAW_AHEAD".into(), "1".into()));
        }
        // Media: the table with the interiors the camera is in, found here where the camera is known.
        let media = if features.contains(&Feature::Media) {
            if settings.max_scatter != u32::MAX {
                defines.push(("MEDIA_MAX_SCATTER".into(), format!("{}u", settings.max_scatter)));
            }
            let stack = crate::scene::medium::interiors_containing(scene, cam.origin);
            let mut head = [[0u32; 4]; 2];
            head[0][0] = stack.len() as u32;
            head[1][..stack.len()].copy_from_slice(&stack);
            let mut texels: Vec<[f32; 4]> = head.iter().map(|h| h.map(f32::from_bits)).collect();
            texels.extend(crate::scene::medium::media_texels(scene));
            Some(Buffer::texels_with_data(ctx, "media", bytemuck::cast_slice(&texels), vk::Format::R32G32B32A32_UINT)?)
        } else {
            None
        };
        let grids = if features.contains(&Feature::MediaGrid) {
            match settings.transmittance {
                Transmittance::Ratio => defines.push(("MEDIA_TRANSMITTANCE".into(), "0".into())),
                Transmittance::Track => defines.push(("MEDIA_TRANSMITTANCE".into(), "1".into())),
                Transmittance::March(h) => {
                    defines.push(("MEDIA_TRANSMITTANCE".into(), "2".into()));
                    defines.push(("MEDIA_MARCH_STEP".into(), format!("{h:.9e}")));
                }
            }
            Some(grid_buffers(ctx, scene, settings)?)
        } else {
            None
        };
        let profile = if settings.profile_stages {
            if !ctx.limits.shader_clock {
                bail!("stage profiling needs VK_KHR_shader_clock (shaderSubgroupClock), which {} lacks", ctx.info.name);
            }
            defines.push(("PROFILE_STAGES".into(), "1".into()));
            Some(Buffer::new(
                ctx,
                "stage profile",
                pixels * 4 * PROFILE_SECTIONS as u64,
                vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC,
                MemoryLocation::GpuToCpu,
            )?)
        } else {
            None
        };
        // The light BVH, built here from the emitters' LightBounds (80-100 ms for 10^4 emitters, release).
        // (Whitted always samples lights, see integrator_defines.)
        let strategy = if settings.integrator == Integrator::Whitted { Strategy::Light } else { settings.strategy };
        // In media too: a medium vertex selects with a zero normal (no receiver cosine, pbrt-v4's
        // medium interactions), and MIS at the next surface re-walks the trail with the same zero.
        let bvh_possible = gpu.emitters.is_some() && strategy != Strategy::Bsdf;
        let use_light_bvh = bvh_possible
            && match settings.light_sampler {
                LightSampler::Power => false,
                LightSampler::Bvh => true,
                LightSampler::Auto => gpu.emitter_count >= LightSampler::AUTO_BVH_EMITTERS,
            };
        let mut light_bvh_depth = None;
        let light_bvh = if use_light_bvh {
            defines.push(("LIGHT_SAMPLER_BVH".into(), "1".into()));
            let tree = LightBvh::build_with_infinite(&gpu.light_bounds);
            defines.extend(tree.infinite_defines());
            light_bvh_depth = Some(tree.depth);
            let nodes = Buffer::texels_with_data(
                ctx,
                "light BVH nodes",
                bytemuck::cast_slice(&tree.gpu_nodes()),
                vk::Format::R32G32B32A32_UINT,
            )?;
            let trails = if strategy == Strategy::Mis {
                // Every slot of an emissive triangle gets its emitter's trail. (Punctual records have
                // no triangle and no MIS: delta lights.)
                let per_tri: Vec<u32> = gpu
                    .emitter_of_slot
                    .iter()
                    .map(|&e| if e == u32::MAX { 0 } else { tree.trails[e as usize] })
                    .collect();
                Some(Buffer::texels_with_data(
                    ctx,
                    "triangle light bit trails",
                    bytemuck::cast_slice(&per_tri),
                    vk::Format::R32_UINT,
                )?)
            } else {
                None
            };
            Some((nodes, trails))
        } else {
            None
        };
        let compiled = shaders::compile_with_cache(ctx, "pathtrace.comp", &defines, settings.shader_cache)?;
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
        if let Some(l) = &gpu.punctual_lights {
            bindings.push((binding::PUNCTUAL_LIGHTS, l));
        }
        if let Some(a) = &aov {
            bindings.push((binding::AOV, a));
        }
        if let Some(p) = &profile {
            bindings.push((binding::PROFILE, p));
        }
        // MIS weighs BSDF-sampled emitter hits by the light-sampling pdf: a per-triangle pmf table,
        // uploaded only for that strategy.
        let tri_light_pmf =
            match (settings.strategy, gpu.features.contains(&Feature::EmissiveTriangles) && !use_light_bvh) {
                (Strategy::Mis, true) => Some(Buffer::texels_with_data(
                    ctx,
                    "triangle light pmf",
                    bytemuck::cast_slice(&gpu.light_pmf_per_triangle),
                    vk::Format::R32_UINT,
                )?),
                _ => None,
            };
        if let Some(p) = &tri_light_pmf {
            bindings.push((binding::TRI_LIGHT_PMF, p));
        }
        if let Some((nodes, trails)) = &light_bvh {
            bindings.push((binding::LIGHT_BVH_NODES, nodes));
            if let Some(t) = trails {
                bindings.push((binding::TRI_LIGHT_TRAIL, t));
            }
        }
        if let Some(c) = &gpu.coat_albedo {
            bindings.push((binding::COAT_ALBEDO, c));
        }
        if let Some(a) = &gpu.accel {
            bindings.push((binding::TLAS, a.tlas()));
        }
        if let Some(m) = &media {
            bindings.push((binding::MEDIA, m));
        }
        if let Some((headers, values)) = &grids {
            bindings.extend([(binding::GRID_HEADERS, headers), (binding::GRID_VALUES, values)]);
        }
        if let Some(e) = &gpu.env_map {
            bindings.extend([(binding::ENV_TEXELS, &e.texels), (binding::ENV_ALIAS, &e.alias)]);
        }
        if let Some((tangents, table, texels, uvs)) = &gpu.textures {
            bindings.extend([(binding::TEXTURES, table), (binding::TEXELS, texels), (binding::TRI_UVS, uvs)]);
            if let Some(t) = tangents {
                bindings.push((binding::TRI_TANGENTS, t));
            }
        }
        let pipeline =
            ComputePipeline::new(ctx, "pathtrace", &compiled.spirv, &bindings, std::mem::size_of::<PathPush>() as u32)?;
        // Some drivers compile a kernel when it is first dispatched, not when its pipeline is created:
        // llvmpipe builds its shader variants at launch, about 0.3 s for this megakernel with a cold
        // Mesa shader cache. The first dispatch would then carry the compile in its time, and the next
        // one be sized from it. One workgroup with no samples compiles it here instead: it reads its
        // 64 pixels' sums and writes them back unchanged.
        let t_warm = Instant::now();
        let no_samples = PathPush { sample_base: 0, sample_count: 0 };
        ctx.one_shot(|cmd| pipeline.record_dispatch(cmd, bytemuck::bytes_of(&no_samples), [1, 1, 1]))?;
        let driver_warm_up_time = t_warm.elapsed();
        let cmd = ctx.allocate_command_buffer()?;
        let fence = unsafe { ctx.device.create_fence(&vk::FenceCreateInfo::default(), None)? };
        Ok(PathTracer {
            ctx: ctx.clone(),
            pipeline,
            accum,
            aov,
            backup,
            loop_cap: u32::MAX,
            cut_dispatches: 0,
            _tri_light_pmf: tri_light_pmf,
            _media: media,
            _grids: grids,
            _light_bvh: light_bvh,
            light_bvh_depth,
            path_regeneration,
            stats,
            _globals: globals_buf,
            profile,
            timestamps: TimestampPool::new(ctx)?,
            cmd,
            fence,
            settings: settings.clone(),
            samples_done: 0,
            dispatch_chunk: 1,
            features,
            shader_compile_time: compiled.compile_time,
            shader_from_cache: compiled.from_cache,
            driver_warm_up_time,
            kernel_spirv: compiled.spirv,
        })
    }

    pub fn pipeline_creation_time(&self) -> Duration {
        self.pipeline.creation_time
    }

    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// With `profile_stages`: the clock ticks of the last dispatch per stage (shaders/integrator/profile.glsl,
    /// in its order), summed over pixels.
    pub fn stage_ticks(&self) -> Option<[u64; PROFILE_SECTIONS]> {
        let buf = self.profile.as_ref()?;
        let raw: &[u32] = bytemuck::cast_slice(buf.mapped()?);
        let mut sums = [0u64; PROFILE_SECTIONS];
        for px in raw.chunks_exact(PROFILE_SECTIONS) {
            for (s, v) in sums.iter_mut().zip(px) {
                *s += *v as u64;
            }
        }
        Some(sums)
    }

    /// Run one dispatch of `count` samples per pixel (the next ones after those already accumulated)
    /// and wait for it.
    pub fn dispatch(&mut self, count: u32) -> Result<DispatchTiming> {
        match self.dispatch_or_undo(count)? {
            Dispatched::Done(t) => Ok(t),
            Dispatched::Cut { invocations, .. } => Err(self.loops_cut_error(count, invocations)),
        }
    }

    fn loops_cut_error(&self, count: u32, invocations: u32) -> anyhow::Error {
        anyhow!(
            "{} cut the loops of {invocations} invocations short in a dispatch of {count} samples per pixel: its compiler \
             ends every loop of an invocation after 65535 iterations in all, so the image would be biased \
             (render with fewer samples per dispatch; `render` retries such a dispatch with fewer)",
            self.ctx.info.name,
        )
    }

    /// Record copying the running sums (and layers) into their backup or back (nothing without a
    /// backup), after a barrier on the previous shader and transfer writes.
    fn record_sums_copy(&self, cmd: vk::CommandBuffer, direction: SumsCopy) {
        let Some((accum_backup, aov_backup)) = &self.backup else { return };
        let d = &self.ctx.device;
        let mut pairs = vec![(&self.accum, accum_backup)];
        if let (Some(aov), Some(aov_backup)) = (&self.aov, aov_backup) {
            pairs.push((aov, aov_backup));
        }
        self.ctx.record_memory_barrier(
            cmd,
            (
                vk::PipelineStageFlags::COMPUTE_SHADER | vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::SHADER_WRITE | vk::AccessFlags::TRANSFER_WRITE,
            ),
            (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_READ | vk::AccessFlags::TRANSFER_WRITE),
        );
        unsafe {
            for (live, backup) in pairs {
                let region = [vk::BufferCopy::default().size(live.size)];
                match direction {
                    SumsCopy::Save => d.cmd_copy_buffer(cmd, live.raw, backup.raw, &region),
                    SumsCopy::Restore => d.cmd_copy_buffer(cmd, backup.raw, live.raw, &region),
                }
            }
        }
    }

    /// One dispatch of `count` samples per pixel; a dispatch the driver's loop limiter cut short is
    /// undone (the sums restored from their backup) and reported as `Cut`.
    fn dispatch_or_undo(&mut self, count: u32) -> Result<Dispatched> {
        let s = &self.settings;
        if s.spp_offset as u64 + self.samples_done as u64 + count as u64 > u32::MAX as u64 {
            bail!("sample index overflow");
        }
        let d = &self.ctx.device;
        let cmd = self.cmd;
        let groups = [s.width.div_ceil(WORKGROUP_SIZE[0]), s.height.div_ceil(WORKGROUP_SIZE[1]), 1];
        let push = PathPush { sample_base: s.spp_offset + self.samples_done, sample_count: count };
        unsafe {
            d.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())?;
            d.begin_command_buffer(
                cmd,
                &vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )?;
            if let Some(ts) = &self.timestamps {
                ts.record_reset(cmd);
            }
            self.record_sums_copy(cmd, SumsCopy::Save);
            d.cmd_fill_buffer(cmd, self.stats.raw, 0, vk::WHOLE_SIZE, 0);
            // Previous use: the counter clear (transfer write) and the previous dispatch's
            // accumulation (shader write). Next use: this dispatch's reads and writes.
            self.ctx.record_memory_barrier(
                cmd,
                (
                    vk::PipelineStageFlags::TRANSFER | vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::TRANSFER_WRITE | vk::AccessFlags::SHADER_WRITE,
                ),
                (vk::PipelineStageFlags::COMPUTE_SHADER, vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE),
            );
            if let Some(ts) = &self.timestamps {
                ts.record(cmd, 0, vk::PipelineStageFlags::TOP_OF_PIPE);
            }
            self.pipeline.record_dispatch(cmd, bytemuck::bytes_of(&push), groups);
            if let Some(ts) = &self.timestamps {
                ts.record(cmd, 1, vk::PipelineStageFlags::BOTTOM_OF_PIPE);
            }
            // Previous use: shader writes of the counters. Next use: host reads after the fence.
            self.ctx.record_memory_barrier(
                cmd,
                (vk::PipelineStageFlags::COMPUTE_SHADER, vk::AccessFlags::SHADER_WRITE),
                (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ),
            );
            d.end_command_buffer(cmd)?;
            let cmds = [cmd];
            let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
            let wall = Instant::now();
            d.queue_submit(self.ctx.queue, &submit, self.fence)
                .map_err(|e| anyhow!("dispatch submission failed: {e}"))?;
            d.wait_for_fences(&[self.fence], true, u64::MAX)
                .map_err(|e| anyhow!("waiting for the dispatch failed (device lost?): {e}"))?;
            d.reset_fences(&[self.fence])?;
            let wall_seconds = wall.elapsed().as_secs_f64();
            let gpu_seconds = match &self.timestamps {
                Some(ts) => Some(ts.elapsed_seconds()?),
                None => None,
            };
            let raw: &[u32] = bytemuck::cast_slice(&self.stats.mapped().unwrap()[..stat::COUNT * 4]);
            let counters = Counters {
                camera_rays: raw[stat::CAMERA_RAYS] as u64,
                extension_rays: raw[stat::EXTENSION_RAYS] as u64,
                shadow_rays: raw[stat::SHADOW_RAYS] as u64,
                traversal_capped: raw[stat::TRAVERSAL_CAPPED] as u64,
                nonfinite_samples: raw[stat::NONFINITE_SAMPLES] as u64,
                media_capped: raw[stat::MEDIA_CAPPED] as u64,
            };
            let invocations = raw[stat::LOOPS_CUT];
            if invocations != 0 {
                if self.backup.is_none() {
                    return Err(self.loops_cut_error(count, invocations));
                }
                // Undo: the sums as they were before this dispatch.
                self.ctx.one_shot(|cmd| self.record_sums_copy(cmd, SumsCopy::Restore))?;
                return Ok(Dispatched::Cut { invocations, gpu_seconds, wall_seconds });
            }
            self.samples_done += count;
            Ok(Dispatched::Done(DispatchTiming { samples_per_pixel: count, gpu_seconds, wall_seconds, counters }))
        }
    }

    /// Render until `target_spp` samples per pixel are accumulated, in dispatches sized to
    /// `dispatch_seconds` of device time. `on_progress(samples_done)` runs after each dispatch;
    /// `cancel` is checked between dispatches. Returns the dispatches run.
    pub fn render_until(
        &mut self,
        target_spp: u32,
        cancel: &AtomicBool,
        mut on_progress: impl FnMut(u32),
    ) -> Result<Vec<DispatchTiming>> {
        let mut chunk = self.dispatch_chunk;
        let mut timings = Vec::new();
        let target_seconds = self.settings.dispatch_seconds.unwrap_or(default_dispatch_seconds(&self.ctx.info));
        let growth = max_dispatch_growth(&self.ctx.info);
        // Lavapipe: keep the SIMD groups' loop iterations below the driver's limit.
        // Media trace more rays per segment (shadow rays in segments through index-matched
        // boundaries, crossings of them along the path): budget four times the segments.
        let depth = self.settings.effective_max_depth();
        // Density grids run tracking loops per segment (bounded by GRID_MAX_EVENTS): sixteen.
        let depth = if self.features.contains(&Feature::MediaGrid) {
            depth.saturating_mul(16)
        } else if self.features.contains(&Feature::Media) {
            depth.saturating_mul(4)
        } else {
            depth
        };
        // The inline traversal (tiny scenes) has no loops: only the path loop's own iterations count.
        let per_ray = if self.features.contains(&Feature::InlineTriangles) { 0 } else { TRAVERSAL_ITERATIONS_PER_RAY };
        let mut cap =
            max_spp_per_dispatch_with(&self.ctx.info, depth, self.light_bvh_depth, per_ray).min(self.loop_cap);
        chunk = chunk.min(cap);
        // Device time of dispatches the driver cut short, counted into the next one's.
        let (mut lost_gpu, mut lost_wall) = (0.0, 0.0);
        while self.samples_done < target_spp {
            if cancel.load(Ordering::SeqCst) {
                break;
            }
            let n = dispatch_size(target_spp - self.samples_done, chunk, cap);
            let mut t = match self.dispatch_or_undo(n)? {
                Dispatched::Done(t) => t,
                // The cap assumes 32 traversal iterations per ray; rays that need more (slivers,
                // deep overlap) meet the driver's loop limit first. The dispatch was undone: retry
                // with half the samples, and keep that bound for the rest of the render.
                Dispatched::Cut { invocations, gpu_seconds, wall_seconds } => {
                    if n == 1 {
                        return Err(self.loops_cut_error(n, invocations));
                    }
                    self.cut_dispatches += 1;
                    lost_gpu += gpu_seconds.unwrap_or(0.0);
                    lost_wall += wall_seconds;
                    self.loop_cap = n / 2;
                    cap = cap.min(self.loop_cap);
                    chunk = chunk.min(cap);
                    continue;
                }
            };
            t.gpu_seconds = t.gpu_seconds.map(|g| g + lost_gpu);
            t.wall_seconds += lost_wall;
            (lost_gpu, lost_wall) = (0.0, 0.0);
            // Size the next dispatch to the target time (growing at most `growth` times).
            let dt = t.gpu_seconds.unwrap_or(t.wall_seconds).max(1e-6);
            let ideal = (target_seconds * n as f64 / dt).floor().max(1.0);
            chunk = (ideal.min(growth * n as f64).min(65536.0) as u32).clamp(1, cap);
            self.dispatch_chunk = chunk;
            timings.push(t);
            on_progress(self.samples_done);
        }
        Ok(timings)
    }

    /// The image of the samples accumulated so far (the per-pixel mean).
    pub fn image(&self) -> Result<Image> {
        let s = &self.settings;
        let bytes = self.accum.read_back(s.width as u64 * s.height as u64 * 16)?;
        let sums: &[[f32; 4]] = bytemuck::cast_slice(&bytes);
        let inv = if self.samples_done > 0 { 1.0 / self.samples_done as f32 } else { 0.0 };
        Ok(Image {
            width: s.width,
            height: s.height,
            pixels: sums.iter().map(|p| [p[0] * inv, p[1] * inv, p[2] * inv]).collect(),
            spp: Some(self.samples_done as u64),
            spp_offset: Some(s.spp_offset as u64),
            seed: Some(s.seed),
            // The caller knows the scene file and records it (see main.rs).
            scene: None,
            estimator: None,
        })
    }

    /// The accumulation buffer's raw running sums per pixel (RGB, w unused) and, with `aov`, the
    /// layers' sums (AOV_STRIDE vec4 per pixel): what a checkpoint stores so that a resumed render
    /// continues bit for bit (the mean times the spp would round differently).
    pub fn raw_sums(&self) -> Result<RawSums> {
        let pixels = self.settings.width as u64 * self.settings.height as u64;
        let sums = bytemuck::cast_slice(&self.accum.read_back(pixels * 16)?).to_vec();
        let aov = match &self.aov {
            Some(buf) => Some(bytemuck::cast_slice(&buf.read_back(pixels * 16 * AOV_STRIDE as u64)?).to_vec()),
            None => None,
        };
        Ok((sums, aov))
    }

    /// Continue from a checkpoint: upload its raw sums (see [`Self::raw_sums`]) and count its
    /// `samples_done` samples as rendered; the next dispatch renders sample `spp_offset + samples_done`.
    pub fn resume(&mut self, sums: &[[f32; 4]], aov: Option<&[[f32; 4]]>, samples_done: u32) -> Result<()> {
        let pixels = self.settings.width as usize * self.settings.height as usize;
        if self.samples_done != 0 {
            bail!("resume must come before the first dispatch");
        }
        if sums.len() != pixels {
            bail!("the checkpoint has {} pixel sums for {pixels} pixels", sums.len());
        }
        self.accum.upload(bytemuck::cast_slice(sums))?;
        match (&self.aov, aov) {
            (Some(buf), Some(a)) if a.len() == pixels * AOV_STRIDE => buf.upload(bytemuck::cast_slice(a))?,
            (None, None) => {}
            (Some(_), Some(a)) => bail!("the checkpoint has {} layer sums for {pixels} pixels", a.len()),
            (Some(_), None) => bail!("the render has layers (--aov) but the checkpoint has no layer sums"),
            (None, Some(_)) => bail!("the checkpoint has layer sums but the render has no layers (add --aov)"),
        }
        self.samples_done = samples_done;
        Ok(())
    }

    /// The auxiliary layers of the samples so far (None without `aov`).
    pub fn aov_images(&self, beauty: &Image) -> Result<Option<AovImages>> {
        let Some(buf) = &self.aov else { return Ok(None) };
        let s = &self.settings;
        let bytes = buf.read_back(s.width as u64 * s.height as u64 * 16 * AOV_STRIDE as u64)?;
        let raw: &[[f32; 4]] = bytemuck::cast_slice(&bytes);
        Ok(Some(AovImages::from_sums(raw, beauty, self.samples_done)))
    }

    /// Render `settings.spp` samples progressively and return the images and figures.
    pub fn render(&mut self, cancel: &AtomicBool, on_progress: impl FnMut(u32)) -> Result<RenderResult> {
        let t0 = Instant::now();
        let timings = self.render_until(self.settings.spp, cancel, on_progress)?;
        let mut counters = Counters::default();
        let mut gpu_time = self.timestamps.as_ref().map(|_| 0.0);
        for t in &timings {
            counters.add(&t.counters);
            if let (Some(total), Some(g)) = (gpu_time.as_mut(), t.gpu_seconds) {
                *total += g;
            }
        }
        let image = self.image()?;
        let aov = self.aov_images(&image)?;
        Ok(RenderResult {
            image,
            aov,
            spp_done: self.samples_done,
            cancelled: self.samples_done < self.settings.spp,
            wall_time: t0.elapsed(),
            gpu_time,
            dispatches: timings.len(),
            cut_dispatches: self.cut_dispatches,
            counters,
            shader_compile_time: self.shader_compile_time,
            shader_from_cache: self.shader_from_cache,
            pipeline_creation_time: self.pipeline.creation_time,
        })
    }
}

impl Drop for PathTracer {
    fn drop(&mut self) {
        unsafe {
            let _ = self.ctx.device.device_wait_idle();
            self.ctx.device.destroy_fence(self.fence, None);
        }
        self.ctx.free_command_buffer(self.cmd);
    }
}

/// Upload, build and render in one call (the library's simplest entry point).
pub fn render_scene(ctx: &Arc<Context>, scene: &Scene, settings: &RenderSettings) -> Result<RenderResult> {
    check_limits(ctx, settings)?;
    let gpu = GpuScene::upload(ctx, scene, settings.lighting())?;
    let mut pt = PathTracer::new(ctx, &gpu, scene, settings)?;
    pt.render(&AtomicBool::new(false), |_| {})
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The megakernel's tile_of_workgroup (shaders/pathtrace.comp), replicated: a permutation of the
    /// tiles, and each thread's share of consecutive workgroups (lavapipe's split) spread over the
    /// film's rows.
    #[test]
    fn workgroups_map_onto_every_tile_once_and_runs_of_them_spread_over_the_rows() {
        for (w, h) in [(8, 8), (9, 9), (37, 61), (256, 256), (1920, 1080), (64, 4096), (4096, 8)] {
            let (nx, ny) = (u32::div_ceil(w, WORKGROUP_SIZE[0]), u32::div_ceil(h, WORKGROUP_SIZE[1]));
            let strides = tile_strides(w, h);
            let (sx, sy) = (strides & 0xffff, strides >> 16);
            let mut seen = vec![false; (nx * ny) as usize];
            let mut rows_of_first_half = Vec::new();
            for wy in 0..ny {
                for wx in 0..nx {
                    let (x, y) = ((wx + wy * sx) % nx, (wy * sy) % ny);
                    assert!(
                        !std::mem::replace(&mut seen[(y * nx + x) as usize], true),
                        "{w}x{h}: tile ({x}, {y}) twice"
                    );
                    if wy * nx + wx < nx * ny / 2 {
                        rows_of_first_half.push(y);
                    }
                }
            }
            assert!(seen.iter().all(|&s| s), "{w}x{h}: a tile left out");
            // Two threads: the first half of the workgroups holds rows from both halves of the film.
            if ny >= 4 {
                let top = rows_of_first_half.iter().filter(|&&y| y < ny / 2).count() as f64;
                let share = top / rows_of_first_half.len() as f64;
                assert!((0.3..=0.7).contains(&share), "{w}x{h}: first thread's share of the top half {share}");
            }
        }
        for n in 1..2000u32 {
            let p = golden_stride(n);
            assert!(p >= 1 && (p < n || n <= 2), "stride {p} for {n}");
            assert_eq!(
                (1..=p.min(n)).filter(|&d| p.is_multiple_of(d) && n.is_multiple_of(d)).max(),
                Some(1),
                "stride {p} for {n} not coprime"
            );
        }
    }

    #[test]
    fn dispatch_sizes_add_up_stay_under_the_cap_and_end_without_a_small_tail() {
        for target in 1..400u32 {
            for chunk in 1..70u32 {
                for cap in [chunk, 59.max(chunk), u32::MAX] {
                    let (mut done, mut sizes) = (0u32, vec![]);
                    while done < target {
                        let n = dispatch_size(target - done, chunk, cap);
                        assert!(n >= 1 && n <= cap, "{target} {chunk} {cap}: {n}");
                        assert!(n <= chunk + chunk / 2, "{target} {chunk} {cap}: {n}");
                        sizes.push(n);
                        done += n;
                    }
                    assert_eq!(done, target);
                    // The last dispatch holds at least a third of a chunk (or everything).
                    let last = *sizes.last().unwrap();
                    assert!(last == target || 3 * last >= chunk, "{target} {chunk} {cap}: {sizes:?}");
                }
            }
        }
    }

    #[test]
    fn transmittance_names_parse_back() {
        for t in [Transmittance::Ratio, Transmittance::Track, Transmittance::March(0.03)] {
            assert_eq!(Transmittance::parse(&t.name()).unwrap(), t);
        }
        for bad in ["march", "march:0", "march:-1", "march:inf", "delta", ""] {
            assert!(Transmittance::parse(bad).unwrap_err().to_string().contains("march:STEP"), "{bad}");
        }
    }

    #[test]
    fn sampler_names_parse_back_and_only_sobol_defines_its_switch() {
        for s in [Sampler::Sobol, Sampler::Independent] {
            assert_eq!(Sampler::parse(s.name()).unwrap(), s);
            let settings = RenderSettings { sampler: s, ..Default::default() };
            let defined = settings.integrator_defines().iter().any(|(k, _)| k == "SAMPLER_SOBOL");
            assert_eq!(defined, s == Sampler::Sobol);
        }
        assert_eq!(RenderSettings::default().sampler, Sampler::Sobol);
        for bad in ["Sobol", "halton", ""] {
            assert!(Sampler::parse(bad).unwrap_err().to_string().contains("expected sobol or independent"), "{bad}");
        }
    }

    /// The shader's INTEGRATOR_STRATEGY and INTEGRATOR_RR_MODE values (shaders/pathtrace.comp).
    #[test]
    fn define_values_match_the_shader() {
        assert_eq!((Strategy::Bsdf as u32, Strategy::Light as u32, Strategy::Mis as u32), (0, 1, 2));
        let s = RenderSettings { rr: RussianRoulette::Constant(0.25), strategy: Strategy::Mis, ..Default::default() };
        let d = s.integrator_defines();
        assert!(d.contains(&("INTEGRATOR_STRATEGY".to_string(), "2".to_string())));
        assert!(d.contains(&("INTEGRATOR_RR_MODE".to_string(), "1".to_string())));
        let src = crate::shaders::source("pathtrace.comp").unwrap();
        assert!(
            src.contains("INTEGRATOR_STRATEGY         0: BSDF sampling only")
                && src.contains("2 survival min(max(beta), 0.95)")
        );
    }
}
