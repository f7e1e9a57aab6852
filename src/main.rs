//! The `ashlight` command line: render, merge shards, compare renders, list devices, measure.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{anyhow, bail, Context as _, Result};
use clap::{Args, Parser, Subcommand};
use glam::Vec3;

use ashlight::bench::{self, BenchOptions};
use ashlight::checkpoint::Checkpoint;
use ashlight::compare::{self, Criteria, RenderWithVariance};
use ashlight::converge::{self, ConvergeOptions, ExtraPoint, Metric, VARIANTS};
use ashlight::gpu_scene::GpuScene;
use ashlight::integrator::{
    check_limits, Counters, Integrator, LightSampler, PathTracer, RenderSettings, RussianRoulette, Sampler, Strategy,
    Transmittance,
};
use ashlight::output::{self, merge, AovImages, Image};
use ashlight::scene::density_grid::MajorantMode;
use ashlight::scene::{self, LoadOptions, Scene};
use ashlight::shaders::{feature_list, Feature};
use ashlight::vk::{list_devices, Context, ContextDesc, TexelAccess, INLINE_TRIANGLES_LIMIT};

#[derive(Parser)]
#[command(name = "ashlight", version, about = "A headless, physically based Vulkan compute path tracer")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a glTF scene (default: the built-in Cornell box) to EXR, with a PNG preview beside it.
    Render(RenderArgs),
    /// Combine EXR shards rendered from disjoint sample ranges (--spp-offset), weighted by their spp.
    Merge {
        /// Shards to combine (EXR files written by `ashlight render`).
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// The merged EXR (a PNG preview is written beside it).
        #[arg(short, long)]
        out: PathBuf,
        /// PNG preview exposure in stops.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = parse_exposure)]
        exposure: f32,
    },
    /// Portability verdict: are two renders (with --aov variance layers) estimates of one image?
    /// Exit 0: pass, 1: fail, 2: error.
    Compare(CompareArgs),
    /// Render one scene on two Vulkan devices (seeds S and S+1) and give the `compare` verdict.
    /// Exit 0: pass, 1: fail, 2: error.
    Crosscheck(CrosscheckArgs),
    /// List the Vulkan devices with their drivers.
    Devices,
    /// Frame-time benchmark: GPU-timestamped frames, throughput, optional JSON report.
    Bench(BenchArgs),
    /// Error against a reference as a function of time, per estimator variant: CSV + chart.
    Converge(ConvergeArgs),
    /// Where device time goes: memory-access microbenchmarks and the megakernel's stages.
    Profile(ProfileArgs),
}

#[derive(Args)]
struct ProfileArgs {
    #[command(flatten)]
    common: Common,
    /// Film resolution of the megakernel stage runs, WIDTHxHEIGHT.
    #[arg(long, default_value = "256x256", value_parser = parse_res)]
    res: (u32, u32),
    /// Timed repetitions per measurement (the median is reported).
    #[arg(long, default_value_t = 5)]
    repeats: u32,
    /// Samples per pixel per dispatch of the stage profile.
    #[arg(long = "spp-per-frame", default_value_t = 4)]
    spp_per_frame: u32,
}

/// Scene, film and estimator options shared by render, bench and converge.
#[derive(Args, Clone)]
struct Common {
    /// A .gltf or .glb file; omitted: the built-in Cornell box.
    scene: Option<PathBuf>,
    /// Random seed (with the pixel, sample index and dimension, it keys every random number).
    #[arg(long, default_value_t = 0)]
    seed: u32,
    /// Maximum path segments including the camera ray: 1 = emitters seen directly, 2 = direct light.
    #[arg(long = "max-depth", default_value_t = 8)]
    max_depth: u32,
    /// Russian roulette from this path vertex on.
    #[arg(long = "rr-depth", default_value_t = 5)]
    rr_depth: u32,
    /// Russian roulette: "throughput" (survive with min(max(beta), 0.95)), "off", or a constant survival
    /// probability such as "0.5".
    #[arg(long, default_value = "throughput", value_parser = parse_rr)]
    rr: RussianRoulette,
    /// Direct-light strategy: "light" (next-event estimation), "bsdf" (BSDF sampling only) or "mis"
    /// (both, weighted by the power heuristic).
    #[arg(long, default_value = "light", value_parser = parse_strategy)]
    strategy: Strategy,
    /// How light sampling chooses an emitter: "bvh" (light BVH: power, distance and orientation),
    /// "power" (in proportion to emitted power alone), or "auto" (bvh from 64 emitters on, where it
    /// pays for its cost per sample; power below).
    #[arg(long = "light-sampler", default_value = "auto", value_parser = parse_light_sampler)]
    light_sampler: LightSampler,
    /// Light transport: "path" (path tracing), "direct" (direct illumination only) or "whitted"
    /// (direct light + mirror/glass recursion up to --max-depth, no indirect diffuse).
    #[arg(long, default_value = "path", value_parser = parse_integrator)]
    integrator: Integrator,
    /// Scattering events in participating media per path: 1 = single scattering, 0 = none (media
    /// only attenuate); default unlimited.
    #[arg(long = "max-scatter")]
    max_scatter: Option<u32>,
    /// Transmittance in heterogeneous media (density grids): "ratio" (ratio tracking; free flights by
    /// delta tracking), "track" (delta tracking's 0/1 estimate) or "march:STEP" (fixed-step ray
    /// marching, STEP in scene units: biased).
    #[arg(long, default_value = "ratio", value_parser = parse_transmittance)]
    transmittance: Transmittance,
    /// Majorant of density grids: "grid" (the coarse majorant grid) or "global" (one bound for the
    /// whole grid); optionally ":K" loosens it K times (debugging: the same expected image).
    #[arg(long, default_value = "grid", value_parser = parse_majorant, hide = true)]
    majorant: (MajorantMode, f32),
    /// How each sample's random numbers are drawn: "sobol" (padded Owen-scrambled Sobol': stratified
    /// over the pixel's samples, lower error at equal spp) or "independent" (what the variance layer's
    /// formula, and so `compare`, assume).
    #[arg(long, default_value = "sobol", value_parser = parse_sampler)]
    sampler: Sampler,
    /// Constant environment radiance R,G,B (or one value for grey), linear; default black.
    #[arg(long, value_parser = parse_rgb, allow_hyphen_values = true)]
    background: Option<Vec3>,
    /// Environment map: a lat-long .hdr (Radiance RGBE) or .exr of linear RGB radiance, importance
    /// sampled; oriented as the Mitsuba peer's default (the image centre looks along +X, top row +Y).
    #[arg(long, value_name = "FILE")]
    env: Option<PathBuf>,
    /// Multiplier of the environment map's radiance.
    #[arg(long = "env-scale", default_value_t = 1.0, allow_hyphen_values = true)]
    env_scale: f32,
    /// Rotate the environment map by DEG degrees about +Y (right-handed): looking along d shows what
    /// was at rot_y(-DEG) d.
    #[arg(long = "env-rotate", default_value_t = 0.0, allow_hyphen_values = true)]
    env_rotate: f32,
    /// Camera rays do not see the environment (black there); it still lights the scene.
    #[arg(long = "hide-env")]
    hide_env: bool,
    /// Use the N-th perspective camera in depth-first node order.
    #[arg(long)]
    camera: Option<usize>,
    /// Device index or name substring (see `ashlight devices`); default prefers discrete GPUs.
    #[arg(long)]
    device: Option<String>,
    /// Enable the Vulkan validation layer (also ASHLIGHT_VALIDATION=1).
    #[arg(long)]
    validation: bool,
    /// Scene traversal: "cwbvh" (the software compressed wide BVH, every device), "inline" (every
    /// triangle tested, compiled into the kernel: scenes of up to 512 triangles), "ray-query" (the
    /// driver's, through VK_KHR_ray_query, where the device has it) or "auto" (inline on CPU devices
    /// for scenes of up to 64 triangles, else the CWBVH). The image is the same either way up to
    /// which of two triangles hit at exactly the same distance is reported; `--verbose` says which ran.
    #[arg(long, value_enum, default_value_t = Traversal::Auto)]
    traversal: Traversal,
    /// How the kernel reads the read-only scene data: "storage" (readonly storage texel buffers,
    /// imageLoad), "sampled" (uniform texel buffers, texelFetch) or "auto" (storage on CPU devices,
    /// sampled on GPUs). The image is the same bit for bit; `--verbose` says which ran.
    #[arg(long = "texel-access", value_enum, default_value_t = TexelAccessArg::Auto)]
    texel_access: TexelAccessArg,
    /// Where the kernel reads the scene's materials and light-sampling records: "inline" (compiled
    /// into the kernel where there are at most 8 of each), "buffers", or "auto" (inline on CPU
    /// devices, buffers on GPUs). The image is the same bit for bit; `--verbose` says which ran.
    #[arg(long = "scene-tables", value_enum, default_value_t = SceneTablesArg::Auto)]
    scene_tables: SceneTablesArg,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum SceneTablesArg {
    Auto,
    Inline,
    Buffers,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum TexelAccessArg {
    Auto,
    Sampled,
    Storage,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Traversal {
    Auto,
    Cwbvh,
    Inline,
    RayQuery,
}

#[derive(Args)]
struct BenchArgs {
    #[command(flatten)]
    common: Common,
    /// Film resolution, WIDTHxHEIGHT.
    #[arg(long, default_value = "256x256", value_parser = parse_res)]
    res: (u32, u32),
    /// Measured frames.
    #[arg(long, default_value_t = 20)]
    frames: u32,
    /// Samples per pixel per frame (one dispatch).
    #[arg(long = "spp-per-frame", default_value_t = 1)]
    spp_per_frame: u32,
    /// Warm-up frames, run first and excluded.
    #[arg(long, default_value_t = 3)]
    warmup: u32,
    /// Also write the report as JSON (schema in the README).
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Args)]
struct ConvergeArgs {
    #[command(flatten)]
    common: Common,
    /// The reference EXR; its resolution is the render's.
    #[arg(long = "ref")]
    reference: PathBuf,
    /// Variants to compare (comma-separated), or "all"; see --list-variants.
    #[arg(long, default_value = "default,independent,rr-off,rr-const-0.5,rr-start-1,max-depth-3,bsdf-only,mis")]
    variants: String,
    /// Print the known variants and exit.
    #[arg(long = "list-variants")]
    list_variants: bool,
    /// Largest spp of the doubling series 1, 2, 4, ...
    #[arg(long = "max-spp", default_value_t = 256)]
    max_spp: u32,
    /// Instead of --max-spp: double each variant's spp until its time passes this many seconds.
    #[arg(long = "time-budget")]
    time_budget: Option<f64>,
    /// Error on the chart's y axis: relmse or rmse (RMSE of both images clamped to [0,1]).
    #[arg(long, default_value = "relmse")]
    metric: String,
    /// An extra point "LABEL,TIME_S,ERROR" for the chart (repeatable), e.g. another renderer's figures.
    #[arg(long = "point")]
    points: Vec<ExtraPoint>,
    /// Time for the equal-time table (default: the largest time every variant reached).
    #[arg(long = "equal-time")]
    equal_time: Option<f64>,
    /// Error level for the equal-error table (default: the smallest error every variant reached).
    #[arg(long = "equal-error")]
    equal_error: Option<f64>,
    /// Output folder for converge.csv, converge.png, converge.svg.
    #[arg(short, long, default_value = "out/converge")]
    out: PathBuf,
}

#[derive(Args)]
struct RenderArgs {
    #[command(flatten)]
    common: Common,
    /// Film resolution, WIDTHxHEIGHT.
    #[arg(long, default_value = "256x256", value_parser = parse_res)]
    res: (u32, u32),
    /// Samples per pixel.
    #[arg(long, default_value_t = 64)]
    spp: u32,
    /// First sample index: renders samples K..K+spp, so shards of one render can be merged.
    #[arg(long = "spp-offset", default_value_t = 0)]
    spp_offset: u32,
    /// Output EXR path (linear float32 RGB); the PNG preview gets the same name with .png.
    #[arg(short, long, default_value = "out/render.exr")]
    out: PathBuf,
    /// PNG preview exposure in stops (the EXR is never scaled).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = parse_exposure)]
    exposure: f32,
    /// Print the feature set, timings and counters.
    #[arg(short, long)]
    verbose: bool,
    /// Also write auxiliary layers into the EXR: per-bounce radiance (bounce0..bounce3, bounce4+),
    /// albedo, normal, depth, and the variance of the pixel mean.
    #[arg(long)]
    aov: bool,
    /// Target device time per dispatch in seconds; default 0.25 on GPUs (under display watchdogs), 2 on
    /// CPU devices (fewer, longer dispatches idle less).
    #[arg(long = "dispatch-seconds")]
    dispatch_seconds: Option<f64>,
    /// Every SECONDS, write the samples so far to --out (atomically, with the raw sums --resume needs;
    /// the final file keeps them too).
    #[arg(long, value_parser = parse_positive)]
    checkpoint: Option<f64>,
    /// Continue the partial render in this EXR (written with --checkpoint) up to --spp samples in all;
    /// the result is bit-identical to an uninterrupted render. Scene, seed, size, --spp-offset,
    /// --aov and the estimator options must be the same as the partial render's.
    #[arg(long)]
    resume: Option<PathBuf>,
}

/// The comparison thresholds shared by compare and crosscheck (see src/compare.rs).
#[derive(Args, Clone)]
struct CriteriaArgs {
    /// A pixel-channel agrees when |z| <= this.
    #[arg(long = "z-max", default_value_t = 3.0, value_parser = parse_positive)]
    z_max: f64,
    /// Pass when at least this fraction of the pixel-channels with variance > 0 agrees.
    #[arg(long = "min-fraction", default_value_t = Criteria::default().min_fraction, value_parser = parse_fraction)]
    min_fraction: f64,
    /// Pass when every channel's image means differ by at most this many standard errors.
    #[arg(long = "mean-sigmas", default_value_t = 5.0, value_parser = parse_positive)]
    mean_sigmas: f64,
}

impl CriteriaArgs {
    fn criteria(&self) -> Criteria {
        Criteria { z_max: self.z_max, min_fraction: self.min_fraction, mean_sigmas: self.mean_sigmas, tile: 8 }
    }
}

#[derive(Args)]
struct CompareArgs {
    /// First render (EXR with a variance layer: `ashlight render --aov`).
    a: PathBuf,
    /// Second render, of the same size, from independent samples (another seed or device).
    b: PathBuf,
    /// Where to write the z-score heat map (blue z <= -4, white 0, red z >= 4); default A.zscore.png.
    #[arg(long)]
    heatmap: Option<PathBuf>,
    #[command(flatten)]
    criteria: CriteriaArgs,
}

#[derive(Args)]
struct CrosscheckArgs {
    #[command(flatten)]
    common: Common,
    /// The two devices, "A,B": indices or name substrings as for --device (see `ashlight devices`).
    #[arg(long)]
    devices: String,
    /// Film resolution, WIDTHxHEIGHT.
    #[arg(long, default_value = "64x64", value_parser = parse_res)]
    res: (u32, u32),
    /// Samples per pixel of each render.
    #[arg(long, default_value_t = 64, value_parser = parse_spp)]
    spp: u32,
    /// Also keep both renders and the heat map in this folder (a.exr, b.exr, zscore.png).
    #[arg(short, long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    criteria: CriteriaArgs,
}

fn parse_spp(s: &str) -> Result<u32, String> {
    match s.trim().parse::<u32>() {
        Ok(0) => Err("must be at least 1 sample per pixel".into()),
        Ok(n) => Ok(n),
        Err(_) => Err(format!("'{s}' is not a whole number of samples per pixel")),
    }
}

fn parse_exposure(s: &str) -> Result<f32, String> {
    let x: f32 = s.trim().parse().map_err(|_| format!("'{s}' is not a number of stops"))?;
    // 2^±64 already saturates or blacks out any radiance a render holds; beyond ±127 2^x is not a
    // finite non-zero f32.
    if !x.is_finite() || x.abs() > 64.0 {
        return Err(format!("{s} stops: the exposure must be a finite number of stops in [-64, 64]"));
    }
    Ok(x)
}

fn parse_positive(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("'{s}' is not a finite positive number")),
    }
}

fn parse_fraction(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if (0.0..=1.0).contains(&x) => Ok(x),
        _ => Err(format!("'{s}' is not a fraction in [0, 1]")),
    }
}

fn parse_res(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("'{s}' is not WIDTHxHEIGHT"))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("'{w}' is not a width"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("'{h}' is not a height"))?;
    if w == 0 || h == 0 {
        return Err(format!("'{s}': width and height must be positive"));
    }
    Ok((w, h))
}

fn parse_rr(s: &str) -> Result<RussianRoulette, String> {
    match s {
        "throughput" => Ok(RussianRoulette::Throughput),
        "off" => Ok(RussianRoulette::Off),
        q => match q.parse::<f32>() {
            Ok(q) if q > 0.0 && q <= 1.0 => Ok(RussianRoulette::Constant(q)),
            _ => Err(format!("'{s}': expected throughput, off, or a survival probability in (0, 1]")),
        },
    }
}

fn parse_integrator(s: &str) -> Result<Integrator, String> {
    match s {
        "path" => Ok(Integrator::Path),
        "direct" => Ok(Integrator::Direct),
        "whitted" => Ok(Integrator::Whitted),
        _ => Err(format!("'{s}': expected path, direct or whitted")),
    }
}

fn parse_sampler(s: &str) -> Result<Sampler, String> {
    Sampler::parse(s).map_err(|e| e.to_string())
}

fn parse_transmittance(s: &str) -> Result<Transmittance, String> {
    Transmittance::parse(s).map_err(|e| e.to_string())
}

fn parse_majorant(s: &str) -> Result<(MajorantMode, f32), String> {
    let (mode, k) = s.split_once(':').unwrap_or((s, "1"));
    let mode = match mode {
        "grid" => MajorantMode::Grid,
        "global" => MajorantMode::Global,
        _ => return Err(format!("'{s}': expected grid or global, optionally :K")),
    };
    match k.parse::<f32>() {
        Ok(k) if k.is_finite() && k >= 1.0 => Ok((mode, k)),
        _ => Err(format!("'{s}': the loosening K must be a number >= 1")),
    }
}

fn parse_strategy(s: &str) -> Result<Strategy, String> {
    match s {
        "light" => Ok(Strategy::Light),
        "bsdf" => Ok(Strategy::Bsdf),
        "mis" => Ok(Strategy::Mis),
        _ => Err(format!("'{s}': expected light, bsdf or mis")),
    }
}

fn parse_light_sampler(s: &str) -> Result<LightSampler, String> {
    match s {
        "power" => Ok(LightSampler::Power),
        "bvh" => Ok(LightSampler::Bvh),
        "auto" => Ok(LightSampler::Auto),
        _ => Err(format!("'{s}': expected auto, power or bvh")),
    }
}

fn parse_rgb(s: &str) -> Result<Vec3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>().map_err(|_| format!("'{x}' is not a number")))
        .collect::<Result<_, _>>()?;
    let c = match v.as_slice() {
        [g] => Vec3::splat(*g),
        [r, g, b] => Vec3::new(*r, *g, *b),
        _ => return Err("expected R,G,B or a single value".into()),
    };
    if !c.is_finite() || c.min_element() < 0.0 {
        return Err(format!("'{s}': radiance must be finite and non-negative"));
    }
    Ok(c)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match cli.command {
        Command::Render(a) => render(a),
        Command::Merge { inputs, out, exposure } => merge_cmd(&inputs, &out, exposure),
        // A verdict: 0 pass, 1 fail, 2 error (so a script can tell a failed check from a broken one).
        Command::Compare(a) => return verdict_exit(compare_cmd(a)),
        Command::Crosscheck(a) => return verdict_exit(crosscheck_cmd(a)),
        Command::Devices => devices(),
        Command::Bench(a) => bench_cmd(a),
        Command::Converge(a) => converge_cmd(a),
        Command::Profile(a) => profile_cmd(a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn verdict_exit(r: Result<bool>) -> ExitCode {
    match r {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn devices() -> Result<()> {
    let list = list_devices()?;
    if list.is_empty() {
        bail!("no Vulkan device found");
    }
    for d in list {
        println!("{d}");
    }
    Ok(())
}

fn png_path(exr: &Path) -> PathBuf {
    exr.with_extension("png")
}

/// The output must be an .exr path in a folder that exists or can be created; checked before any work.
fn check_exr_output(out: &Path) -> Result<()> {
    let ext = out.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if ext != "exr" {
        bail!("--out {}: the output must be an .exr path (the PNG preview is written beside it)", out.display());
    }
    output::create_parent_dir(out).with_context(|| format!("--out {}", out.display()))
}

fn merge_cmd(inputs: &[PathBuf], out: &Path, exposure: f32) -> Result<()> {
    check_exr_output(out)?;
    let shards =
        inputs.iter().map(|p| Ok((p.display().to_string(), Image::read_exr(p)?))).collect::<Result<Vec<_>>>()?;
    let merged = merge(&shards)?;
    merged.write_exr(out)?;
    merged.write_png(&png_path(out), exposure)?;
    eprintln!("merged {} shards: {} spp -> {}", shards.len(), merged.spp.unwrap_or(0), out.display());
    Ok(())
}

fn load_scene(path: Option<&Path>, opts: &LoadOptions) -> Result<Scene> {
    match path {
        Some(p) => scene::load_gltf(p, opts),
        None => scene::default_scene(opts),
    }
}

/// Load the scene, open the device, and build the render settings from the shared options
/// (`customise` fills in the command's own); prints the scene's warnings and the camera.
fn prepare(
    c: &Common,
    res: (u32, u32),
    customise: impl FnOnce(&mut RenderSettings),
) -> Result<(Scene, std::sync::Arc<Context>, RenderSettings)> {
    let scene = load_scene(c.scene.as_deref(), &LoadOptions { camera: c.camera })?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    let mut settings = RenderSettings {
        width: res.0,
        height: res.1,
        seed: c.seed,
        max_depth: c.max_depth,
        rr_depth: c.rr_depth,
        max_scatter: c.max_scatter.unwrap_or(u32::MAX),
        transmittance: c.transmittance,
        majorant: c.majorant.0,
        majorant_loosen: c.majorant.1,
        sampler: c.sampler,
        rr: c.rr,
        strategy: c.strategy,
        light_sampler: c.light_sampler,
        integrator: c.integrator,
        background: c.background.unwrap_or(Vec3::ZERO),
        hide_env: c.hide_env,
        ..RenderSettings::default()
    };
    if c.env.is_none() && (c.env_scale != 1.0 || c.env_rotate != 0.0 || c.hide_env) {
        bail!("--env-scale, --env-rotate and --hide-env need --env FILE");
    }
    if let Some(path) = &c.env {
        if c.background.is_some() {
            bail!("--env and --background are exclusive: the environment map is the background");
        }
        if !(c.env_scale.is_finite() && c.env_scale >= 0.0) {
            bail!("--env-scale {}: must be finite and non-negative", c.env_scale);
        }
        if !c.env_rotate.is_finite() {
            bail!("--env-rotate {}: must be a finite number of degrees", c.env_rotate);
        }
        let map = ashlight::env_map::EnvMap::load(path)?;
        settings.env = Some(ashlight::env_map::EnvLight {
            map: std::sync::Arc::new(map),
            scale: c.env_scale,
            rotate_deg: c.env_rotate,
        });
    }
    customise(&mut settings);
    if scene.emissive_triangle_count() == 0
        && scene.lights.is_empty()
        && settings.background.max_element() <= 0.0
        && settings.env.is_none()
    {
        eprintln!(
            "warning: {}: the scene has no emitters and the background is black, so the image is black (light it with --background R,G,B)",
            scene.name
        );
    }
    let ray_query = c.traversal == Traversal::RayQuery;
    let texel_access = match c.texel_access {
        TexelAccessArg::Auto => None,
        TexelAccessArg::Sampled => Some(TexelAccess::Sampled),
        TexelAccessArg::Storage => Some(TexelAccess::Storage),
    };
    let ctx = Context::new(&ContextDesc {
        validation: c.validation,
        device: c.device.clone(),
        ray_query,
        texel_access,
        stack_int64: true,
        inline_triangles_max: match c.traversal {
            Traversal::Auto => None,
            Traversal::Inline => Some(INLINE_TRIANGLES_LIMIT),
            Traversal::Cwbvh | Traversal::RayQuery => Some(0),
        },
        inline_tables: match c.scene_tables {
            SceneTablesArg::Auto => None,
            SceneTablesArg::Inline => Some(true),
            SceneTablesArg::Buffers => Some(false),
        },
    })?;
    if ray_query && !ctx.limits.ray_query {
        bail!(
            "--traversal ray-query: {} has no VK_KHR_ray_query with VK_KHR_acceleration_structure (use --traversal cwbvh)",
            ctx.info.name
        );
    }
    if c.traversal == Traversal::Inline && scene.triangles.len() > INLINE_TRIANGLES_LIMIT as usize {
        bail!(
            "--traversal inline: {} has {} triangles; at most {INLINE_TRIANGLES_LIMIT} are compiled into the kernel (its compile grows with them; use --traversal cwbvh)",
            scene.name,
            scene.triangles.len()
        );
    }
    check_limits(&ctx, &settings)?;
    let (_, camera_source) = scene.camera_frame(settings.width, settings.height);
    eprintln!("camera: {camera_source}");
    Ok((scene, ctx, settings))
}

/// The render record's scene field: the file name (the built-in scene: "default") and the content hash.
fn scene_record(c: &Common, scene: &Scene) -> String {
    let name = match &c.scene {
        Some(p) => p.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_else(|| p.display().to_string()),
        None => "default".to_string(),
    };
    format!("{name}:{}", scene.content_hash())
}

/// The render record's estimator field: the settings that change the expected image.
fn estimator_record(s: &RenderSettings, scene_has_grids: bool) -> String {
    let rr = match s.rr {
        RussianRoulette::Off => "off".to_string(),
        RussianRoulette::Throughput => "throughput".to_string(),
        RussianRoulette::Constant(q) => q.to_string(),
    };
    let b = s.background;
    // (maxScatter only where set: records of renders without it stay as they were.)
    let max_scatter = if s.max_scatter == u32::MAX { String::new() } else { format!(",maxScatter={}", s.max_scatter) };
    let mut r = format!(
        "maxDepth={},rrDepth={},rr={rr},strategy={},lightSampler={},integrator={},background={}/{}/{}{max_scatter}",
        s.effective_max_depth(),
        s.rr_depth,
        s.strategy.name(),
        s.light_sampler.name(),
        s.integrator.name(),
        b.x,
        b.y,
        b.z
    );
    // Only where a density grid is rendered (the records of other renders are unchanged): the
    // transmittance estimator changes the expected image in march mode, and the majorant the noise.
    if scene_has_grids {
        r += &format!(",transmittance={},majorant={:?}x{}", s.transmittance.name(), s.majorant, s.majorant_loosen);
    }
    // The sampler does not change the expected image, but its samples are others (a shard or checkpoint
    // must continue with the same). Named only for Sobol: records from before it existed are independent.
    if let Some(field) = s.sampler.record_field() {
        r += &format!(",{field}");
    }
    // Only with an environment map, so the records of other renders are unchanged.
    if let Some(env) = &s.env {
        r += &format!(
            ",env={},envScale={},envRotate={},hideEnv={}",
            env.map.content_hash(),
            env.scale,
            env.rotate_deg,
            s.hide_env as u8
        );
    }
    r
}

fn fail_on_validation(ctx: &Context) -> Result<()> {
    let messages = ctx.validation_messages();
    if !messages.is_empty() {
        bail!("{} Vulkan validation messages (see above)", messages.len());
    }
    Ok(())
}

fn bench_cmd(a: BenchArgs) -> Result<()> {
    if a.frames == 0 {
        bail!("--frames 0: at least one measured frame is needed");
    }
    if a.spp_per_frame == 0 {
        bail!("--spp-per-frame 0: each frame needs at least 1 sample per pixel");
    }
    if let Some(path) = &a.json {
        output::create_parent_dir(path).with_context(|| format!("--json {}", path.display()))?;
    }
    let (scene, ctx, settings) = prepare(&a.common, a.res, |_| {})?;
    let opts = BenchOptions { frames: a.frames, warmup: a.warmup, spp_per_frame: a.spp_per_frame };
    let report = bench::run(&ctx, &scene, &settings, &opts)?;
    print!("{}", report.table());
    if let Some(path) = &a.json {
        let json = serde_json::to_string_pretty(&report)?;
        output::write_file_atomic(path, (json + "\n").as_bytes())?;
        eprintln!("wrote {}", path.display());
    }
    fail_on_validation(&ctx)
}

fn profile_cmd(a: ProfileArgs) -> Result<()> {
    if a.repeats == 0 || a.spp_per_frame == 0 {
        bail!("--repeats and --spp-per-frame must be at least 1");
    }
    let (scene, ctx, settings) = prepare(&a.common, a.res, |_| {})?;
    println!("device    {}", ctx.info);
    println!(
        "memory access: chains of dependent loads of uvec4, 32768 invocations x 256 loads, median of {}",
        a.repeats
    );
    println!("{:<30} {:>10} {:>12} {:>12}", "access", "index", "dispatch ms", "ns/load");
    for r in ashlight::profile::load_microbenchmarks(&ctx, a.repeats as usize)? {
        let index = if r.divergent { "per-lane" } else { "uniform" };
        println!("{:<30} {:>10} {:>12.3} {:>12.3}", r.kind, index, r.ms, r.ns_per_load);
    }
    println!();
    if ctx.limits.shader_clock {
        let p = ashlight::profile::stage_profile(&ctx, &scene, &settings, a.repeats, a.spp_per_frame)?;
        println!(
            "megakernel stages ({}x{}, {} dispatches of {} spp; shares of the SIMD groups' time; features {}):",
            settings.width, settings.height, a.repeats, a.spp_per_frame, p.features
        );
        for (name, share, part) in p.shares() {
            let indent = if part { "    " } else { "" };
            println!("  {:<82} {:>6.1} %", format!("{indent}{name}"), share * 100.0);
        }
        if p.features.contains(Feature::InlineTriangles.name()) {
            println!("  traversal per ray: every triangle tested, compiled into the kernel (--traversal inline: no node visits, no loops)");
        } else {
            let (node_occ, tri_occ) = p.occupancy(ctx.limits.subgroup_size);
            let (visits, tests) = p.per_ray();
            println!(
                "  traversal per ray: {visits:.2} node visits, {tests:.2} triangle tests; SIMD occupancy ({} lanes): node loop {:.0} %, triangle loop {:.0} %",
                ctx.limits.subgroup_size,
                node_occ * 100.0,
                tri_occ * 100.0
            );
        }
        println!("  dispatch: {:.2} ms with the stage timers, {:.2} ms without (median)", p.profiled_ms, p.plain_ms);
    } else {
        println!("megakernel stages: skipped ({} has no VK_KHR_shader_clock)", ctx.info.name);
    }
    fail_on_validation(&ctx)
}

fn converge_cmd(a: ConvergeArgs) -> Result<()> {
    if a.list_variants {
        for v in VARIANTS {
            println!("{:<14} {}", v.name, v.description);
        }
        return Ok(());
    }
    let metric = match a.metric.as_str() {
        "relmse" => Metric::RelMse,
        "rmse" => Metric::RmseClamped,
        m => bail!("--metric {m}: expected relmse or rmse"),
    };
    let variants: Vec<_> = if a.variants == "all" {
        VARIANTS.iter().collect()
    } else {
        a.variants.split(',').map(|n| converge::find_variant(n.trim())).collect::<Result<_>>()?
    };
    if a.max_spp == 0 {
        bail!("--max-spp 0: the series needs at least 1 sample per pixel");
    }
    for (name, v) in
        [("--time-budget", a.time_budget), ("--equal-time", a.equal_time), ("--equal-error", a.equal_error)]
    {
        if let Some(v) = v {
            if !(v.is_finite() && v > 0.0) {
                bail!("{name} {v}: must be a finite positive number");
            }
        }
    }
    output::create_parent_dir(&a.out.join("converge.csv")).with_context(|| format!("--out {}", a.out.display()))?;
    let reference = Image::read_exr(&a.reference)?;
    let (scene, ctx, settings) = prepare(&a.common, (reference.width, reference.height), |_| {})?;
    let opts = ConvergeOptions { max_spp: a.max_spp, time_budget: a.time_budget };
    let points = converge::run(&ctx, &scene, &reference, &settings, &variants, &opts, |p| {
        eprintln!(
            "{:<14} {:>7} spp  {:>9.3} s (GPU {})  relMSE {:.5}  RMSE-clamped {:.5}",
            p.variant,
            p.spp,
            p.wall_s,
            p.gpu_s.map(|g| format!("{g:.3} s")).unwrap_or("n/a".into()),
            p.relmse,
            p.rmse_clamped
        )
    })?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display()))?;
    let (csv, png, svg) = (a.out.join("converge.csv"), a.out.join("converge.png"), a.out.join("converge.svg"));
    converge::write_csv(&points, &csv)?;
    let short = match &a.common.scene {
        Some(p) => p.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
        None => "default Cornell box".to_string(),
    };
    let title = format!("{short} {}x{}: {} vs time", settings.width, settings.height, metric.name());
    converge::chart(&points, &a.points, metric, &title, &png, &svg)?;

    let (t, rows) = converge::equal_time_table(&points, metric, a.equal_time);
    println!("equal time ({t:.3} s): {}", metric.name());
    for (name, e) in rows {
        println!("  {name:<14} {}", e.map(|e| format!("{e:.5}")).unwrap_or("-".into()));
    }
    let (e, rows) = converge::equal_error_table(&points, metric, a.equal_error);
    println!("equal error ({} = {e:.5}): time", metric.name());
    for (name, t) in rows {
        println!("  {name:<14} {}", t.map(|t| format!("{t:.3} s")).unwrap_or("not reached".into()));
    }
    for p in &a.points {
        println!("  point {:<22} {:.3} s, {} {:.5}", p.label, p.time, metric.name(), p.error);
    }
    eprintln!("wrote {}, {}, {}", csv.display(), png.display(), svg.display());
    fail_on_validation(&ctx)
}

fn render(a: RenderArgs) -> Result<()> {
    if a.spp == 0 {
        bail!("--spp 0: a render needs at least 1 sample per pixel");
    }
    if let Some(d) = a.dispatch_seconds {
        if !(d.is_finite() && d > 0.0) {
            bail!("--dispatch-seconds {d}: must be a finite positive number of seconds");
        }
    }
    // Before any work: a render that cannot be written is not started.
    check_exr_output(&a.out)?;
    let t_start = std::time::Instant::now();
    let (scene, ctx, settings) = prepare(&a.common, a.res, |s| {
        s.spp = a.spp;
        s.spp_offset = a.spp_offset;
        s.aov = a.aov;
        s.dispatch_seconds = a.dispatch_seconds;
    })?;
    let scene_rec = scene_record(&a.common, &scene);
    let estimator_rec = estimator_record(&settings, !scene.density_grids.is_empty());
    // A checkpoint is checked against this render before anything is built.
    let resume = match &a.resume {
        Some(p) => Some(read_resume(p, &settings, &scene_rec, &estimator_rec)?),
        None => None,
    };
    let t_loaded = t_start.elapsed();

    let gpu = GpuScene::upload(&ctx, &scene, settings.lighting())?;
    let t_uploaded = t_start.elapsed();
    if a.verbose {
        eprintln!("device: {}", ctx.info);
        eprintln!(
            "scene: {} triangles ({} emissive), {} materials, {} BVH nodes over {} triangle references built in {:.1} ms, {:.2} MiB on the device",
            gpu.stats.triangles,
            gpu.stats.emissive_triangles,
            gpu.stats.materials,
            gpu.stats.bvh_nodes,
            gpu.stats.bvh_references,
            gpu.stats.bvh_build_time.as_secs_f64() * 1e3,
            gpu.stats.device_bytes as f64 / (1 << 20) as f64
        );
        if !scene.lights.is_empty() {
            use ashlight::scene::LightKind;
            let kinds: Vec<String> = scene
                .lights
                .iter()
                .map(|l| {
                    let kind = match l.kind {
                        LightKind::Point => "point",
                        LightKind::Spot { .. } => "spot",
                        LightKind::Directional => "directional",
                    };
                    format!("{kind} {}", l.source)
                })
                .collect();
            eprintln!("punctual lights: {}: {}", scene.lights.len(), kinds.join(", "));
        }
        for mg in &scene.density_grids {
            let g = &mg.grid;
            eprintln!(
                "density grid: material {}: {}: {}x{}x{} voxels (with the border), densities up to {}, background {}, {} map, majorant {}x{}x{} cells of {} voxels, {:.2} MiB",
                mg.material,
                g.name,
                g.dims.x,
                g.dims.y,
                g.dims.z,
                g.max_density(),
                g.background,
                g.map,
                g.majorant_dims.x,
                g.majorant_dims.y,
                g.majorant_dims.z,
                g.cell,
                (g.data.len() + g.majorant.len()) as f64 * 4.0 / (1 << 20) as f64
            );
        }
        eprintln!("megakernel features: {}", feature_list(&gpu.features));
    }
    let mut pt = PathTracer::new(&ctx, &gpu, &scene, &settings)?;
    if a.verbose {
        eprintln!(
            "scene data: {}{}",
            ctx.limits.texel_access.name(),
            if a.common.texel_access == TexelAccessArg::Auto { " (--texel-access auto)" } else { "" }
        );
        let auto = if a.common.traversal == Traversal::Auto { " (--traversal auto)" } else { "" };
        if gpu.features.contains(&Feature::InlineTriangles) {
            eprintln!(
                "traversal: every triangle tested, its data compiled into the kernel ({} triangles; at most {} on this device){auto}",
                gpu.triangle_count, ctx.limits.inline_triangles_max
            );
        } else if ctx.limits.ray_query {
            eprintln!("traversal: the driver's, through VK_KHR_ray_query");
        } else {
            eprintln!("traversal: the CWBVH ({} nodes){auto}", gpu.stats.bvh_nodes);
        }
        let tables: Vec<&str> = gpu.inline.parts().into_iter().filter(|p| *p != "triangles").collect();
        eprintln!(
            "scene tables: {}{}",
            if tables.is_empty() {
                "materials and light records read from buffers".to_string()
            } else {
                format!("{} compiled into the kernel", tables.join(" and "))
            },
            if a.common.scene_tables == SceneTablesArg::Auto { " (--scene-tables auto)" } else { "" }
        );
        if !ctx.limits.ray_query && !gpu.features.contains(&Feature::InlineTriangles) {
            eprintln!(
                "traversal stack: {}",
                if ctx.limits.shader_int64 {
                    "one 64-bit word per entry (shaderInt64)"
                } else {
                    "two 32-bit words per entry (no shaderInt64)"
                }
            );
        }
        eprintln!(
            "path regeneration: {} (on below {} triangles)",
            if pt.path_regeneration { "on" } else { "off" },
            ashlight::integrator::PATH_REGENERATION_MAX_TRIANGLES
        );
        eprintln!(
            "shader: {} in {:.1} ms, pipeline created in {:.1} ms, first (empty) dispatch {:.1} ms (drivers that compile at first launch do it there)",
            if pt.shader_from_cache { "SPIR-V from cache" } else { "compiled" },
            pt.shader_compile_time.as_secs_f64() * 1e3,
            pt.pipeline_creation_time().as_secs_f64() * 1e3,
            pt.driver_warm_up_time.as_secs_f64() * 1e3
        );
        let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
        eprintln!(
            "start-up: {:.1} ms to the first dispatch: glTF load + Vulkan device {:.1} ms, BVH build + upload {:.1} ms, shader + pipeline {:.1} ms",
            ms(t_start.elapsed()),
            ms(t_loaded),
            ms(t_uploaded - t_loaded),
            ms(t_start.elapsed() - t_uploaded)
        );
    }

    if let Some(cp) = &resume {
        pt.resume(&cp.sums, cp.aov_sums.as_deref(), cp.image.spp.unwrap_or(0) as u32)?;
    }
    let resumed = pt.samples_done;

    // `stop` ends a run of dispatches: Ctrl-C (which also sets `cancel`) or a checkpoint falling due.
    let cancel = Arc::new(AtomicBool::new(false));
    let stop = Arc::new(AtomicBool::new(false));
    {
        let (c, st) = (cancel.clone(), stop.clone());
        ctrlc::set_handler(move || {
            if c.swap(true, Ordering::SeqCst) {
                // Second Ctrl-C: the user really wants out.
                std::process::exit(130);
            }
            st.store(true, Ordering::SeqCst);
        })
        .context("cannot install the Ctrl-C handler")?;
    }
    let keep_sums = a.checkpoint.is_some() || a.resume.is_some();
    let records = (scene_rec.as_str(), estimator_rec.as_str());
    let bar = indicatif::ProgressBar::new(settings.spp as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} spp (eta {eta})")
            .map_err(|e| anyhow!("{e}"))?,
    );
    bar.set_position(resumed as u64);
    let t0 = Instant::now();
    let mut timings = Vec::new();
    let mut last_checkpoint = Instant::now();
    loop {
        let run = pt.render_until(settings.spp, &stop, |done| {
            bar.set_position(done as u64);
            if a.checkpoint.is_some_and(|s| last_checkpoint.elapsed().as_secs_f64() >= s) {
                stop.store(true, Ordering::SeqCst);
            }
        });
        match run {
            Ok(t) => timings.extend(t),
            Err(e) => {
                bar.finish_and_clear();
                return Err(e);
            }
        }
        if pt.samples_done >= settings.spp || cancel.load(Ordering::SeqCst) {
            break;
        }
        write_render(&pt, &a.out, a.exposure, records, true)?;
        bar.println(format!("checkpoint: {} spp -> {}", pt.samples_done, a.out.display()));
        last_checkpoint = Instant::now();
        stop.store(false, Ordering::SeqCst);
        if cancel.load(Ordering::SeqCst) {
            stop.store(true, Ordering::SeqCst);
        }
    }
    bar.finish_and_clear();
    let wall_time = t0.elapsed();
    let mut counters = Counters::default();
    let mut gpu_time: Option<f64> = None;
    for t in &timings {
        counters.add(&t.counters);
        if let Some(g) = t.gpu_seconds {
            *gpu_time.get_or_insert(0.0) += g;
        }
    }
    write_render(&pt, &a.out, a.exposure, records, keep_sums)?;
    let png = png_path(&a.out);
    let spp_done = pt.samples_done;
    if spp_done < settings.spp {
        eprintln!("interrupted: wrote the {spp_done} spp accumulated so far (of {} asked)", settings.spp);
    }
    if resumed > 0 {
        eprintln!("resumed from {} spp", resumed);
    }
    let wall = wall_time.as_secs_f64();
    let samples = settings.width as f64 * settings.height as f64 * (spp_done - resumed) as f64;
    println!(
        "rendered {}x{} at {} spp on {} ({} {}) in {:.3} s{}: {:.2} Msamples/s -> {} (+ {})",
        settings.width,
        settings.height,
        spp_done,
        ctx.info.name,
        ctx.info.driver_name,
        ctx.info.driver_version_string(),
        wall,
        gpu_time.map(|g| format!(" (GPU {g:.3} s)")).unwrap_or_default(),
        samples / wall / 1e6,
        a.out.display(),
        png.display()
    );
    let dispatches = timings.len();
    let c = counters;
    if a.verbose {
        eprintln!(
            "rays: {} camera, {} extension, {} shadow ({:.2} Mrays/s); {} dispatches",
            c.camera_rays,
            c.extension_rays,
            c.shadow_rays,
            (c.camera_rays + c.extension_rays + c.shadow_rays) as f64 / wall / 1e6,
            dispatches
        );
    }
    eprintln!(
        "guards: {} non-finite samples dropped, {} rays cut by the traversal cap",
        c.nonfinite_samples, c.traversal_capped
    );
    if c.nonfinite_samples > 0 {
        eprintln!("warning: {} non-finite samples were dropped", c.nonfinite_samples);
    }
    if c.traversal_capped > 0 {
        eprintln!("warning: {} rays hit the BVH traversal cap and were cut short", c.traversal_capped);
    }
    if c.media_capped > 0 {
        eprintln!(
            "warning: {} medium stack overflows or media loops at their bound (more than 4 nested interiors, 16 index-matched boundaries in a row, 8 along a shadow ray)",
            c.media_capped
        );
    }
    fail_on_validation(&ctx)
}

/// Write the render so far to `out` (EXR with its layers, PNG preview), atomically; with `sums`, the
/// raw running sums go into the EXR too (what --resume reads).
fn write_render(
    pt: &PathTracer,
    out: &Path,
    exposure: f32,
    (scene, estimator): (&str, &str),
    sums: bool,
) -> Result<()> {
    let mut image = pt.image()?;
    image.scene = Some(scene.to_string());
    image.estimator = Some(estimator.to_string());
    let aov: Option<AovImages> = pt.aov_images(&image)?;
    let mut layers = aov.as_ref().map(|a| a.channels()).unwrap_or_default();
    if sums {
        let (s, a) = pt.raw_sums()?;
        layers.extend(ashlight::checkpoint::sum_channels(&s, a.as_deref()));
    }
    image.write_exr_with_layers(out, &layers)?;
    image.write_png(&png_path(out), exposure)
}

/// Read a checkpoint for --resume and check it is a partial render of this very render.
fn read_resume(path: &Path, s: &RenderSettings, scene: &str, estimator: &str) -> Result<Checkpoint> {
    let cp = Checkpoint::read(path)?;
    let (name, img) = (path.display(), &cp.image);
    let differs = |what: &str, theirs: String, ours: String| -> Result<()> {
        if theirs != ours {
            bail!("--resume {name}: the partial render has {what} {theirs} but this render {ours}; resume with the options it was started with");
        }
        Ok(())
    };
    differs("resolution", format!("{}x{}", img.width, img.height), format!("{}x{}", s.width, s.height))?;
    let shown = |v: Option<u64>| v.map_or("none recorded".to_string(), |v| v.to_string());
    differs("seed", shown(img.seed.map(u64::from)), s.seed.to_string())?;
    differs("--spp-offset", shown(img.spp_offset), s.spp_offset.to_string())?;
    let hash = |r: &str| r.rsplit(':').next().unwrap_or("").to_string();
    differs("scene", img.scene.clone().unwrap_or_default(), scene.to_string()).or_else(|e| {
        if img.scene.as_deref().map(hash) == Some(hash(scene)) {
            Ok(())
        } else {
            Err(e)
        }
    })?;
    differs("estimator settings", img.estimator.clone().unwrap_or_default(), estimator.to_string())?;
    differs("layers (--aov)", cp.aov_sums.is_some().to_string(), s.aov.to_string())?;
    let done = img.spp.unwrap_or(0);
    if done >= s.spp as u64 {
        bail!("--resume {name}: it already holds {done} spp, not fewer than --spp {}", s.spp);
    }
    eprintln!("resuming {name} at {done} of {} spp", s.spp);
    Ok(cp)
}

fn compare_cmd(a: CompareArgs) -> Result<bool> {
    let ra = RenderWithVariance::read_exr(&a.a)?;
    let rb = RenderWithVariance::read_exr(&a.b)?;
    let (na, nb) = (a.a.display().to_string(), a.b.display().to_string());
    if let (Some(x), Some(y)) = (&ra.image.scene, &rb.image.scene) {
        if x.rsplit(':').next() != y.rsplit(':').next() {
            eprintln!("note: {na} records scene {x} and {nb} scene {y}: different scene content");
        }
    }
    if ra.image.seed.is_some() && ra.image.seed == rb.image.seed && ra.image.spp_offset == rb.image.spp_offset {
        eprintln!(
            "warning: {na} and {nb} record the same seed and sample range: on one driver their samples are the same, not independent, so the verdict is too lenient"
        );
    }
    let verdict = compare::compare(&ra, &rb, (&na, &nb), &a.criteria.criteria())?;
    print!("{}", verdict.report(&na, &nb));
    let heatmap = a.heatmap.unwrap_or_else(|| compare::default_heatmap_path(&a.a));
    compare::write_heatmap(&heatmap, &verdict)?;
    eprintln!("wrote {}", heatmap.display());
    Ok(verdict.pass())
}

/// Render with the variance layer on a prepared device: the image and its variance.
fn render_with_variance(
    c: &Common,
    (scene, ctx, settings): &(Scene, Arc<Context>, RenderSettings),
) -> Result<RenderWithVariance> {
    let gpu = GpuScene::upload(ctx, scene, settings.lighting())?;
    let mut pt = PathTracer::new(ctx, &gpu, scene, settings)?;
    let mut result = pt.render(&AtomicBool::new(false), |_| {})?;
    fail_on_validation(ctx)?;
    let aov = result.aov.take().ok_or_else(|| anyhow!("the render returned no variance layer"))?;
    result.image.scene = Some(scene_record(c, scene));
    result.image.estimator = Some(estimator_record(settings, !scene.density_grids.is_empty()));
    Ok(RenderWithVariance { image: result.image, variance: aov.variance })
}

fn crosscheck_cmd(a: CrosscheckArgs) -> Result<bool> {
    let wanted: Vec<&str> = a.devices.split(',').map(str::trim).filter(|d| !d.is_empty()).collect();
    if wanted.len() != 2 {
        bail!(
            "--devices {:?}: crosscheck needs exactly two devices, \"A,B\" ({} listed); see `ashlight devices`",
            a.devices,
            wanted.len()
        );
    }
    if a.common.device.is_some() {
        bail!("crosscheck takes its devices from --devices, not --device");
    }
    if let Some(dir) = &a.out {
        output::create_parent_dir(&dir.join("a.exr")).with_context(|| format!("--out {}", dir.display()))?;
    }
    // Both devices are opened before anything renders, so a wrong pair fails at once.
    let mut prepared = Vec::new();
    let mut commons = Vec::new();
    for (k, want) in wanted.iter().enumerate() {
        let c = Common {
            device: Some(want.to_string()),
            // Independent samples on the two devices, and within each pixel: the z-scores assume them.
            seed: a.common.seed.wrapping_add(k as u32),
            sampler: Sampler::Independent,
            ..a.common.clone()
        };
        prepared.push(
            prepare(&c, a.res, |s| {
                s.spp = a.spp;
                s.aov = true;
            })
            .with_context(|| format!("--devices {}: device {} ({want})", a.devices, ["A", "B"][k]))?,
        );
        commons.push(c);
    }
    let describe = |ctx: &Context| {
        format!("[{}] {} ({} {})", ctx.info.index, ctx.info.name, ctx.info.driver_name, ctx.info.driver_info)
    };
    let names: Vec<String> = prepared.iter().map(|p| describe(&p.1)).collect();
    if prepared[0].1.info.index == prepared[1].1.info.index {
        bail!(
            "--devices {}: both name the same device, {}; crosscheck needs two different ones (see `ashlight devices`)",
            a.devices,
            names[0]
        );
    }
    let mut renders = Vec::new();
    for (k, (c, p)) in commons.iter().zip(&prepared).enumerate() {
        eprintln!("device {}: {}, seed {}", ["A", "B"][k], names[k], c.seed);
        renders.push(render_with_variance(c, p)?);
    }
    let (na, nb) = (format!("device A {}", names[0]), format!("device B {}", names[1]));
    let verdict = compare::compare(&renders[0], &renders[1], (&na, &nb), &a.criteria.criteria())?;
    print!("{}", verdict.report(&na, &nb));
    if let Some(dir) = &a.out {
        for (r, name) in renders.iter().zip(["a.exr", "b.exr"]) {
            let variance: Vec<(String, Vec<f32>)> = compare::VARIANCE_CHANNELS
                .iter()
                .enumerate()
                .map(|(c, n)| (n.to_string(), r.variance.iter().map(|v| v[c]).collect()))
                .collect();
            r.image.write_exr_with_layers(&dir.join(name), &variance)?;
        }
        compare::write_heatmap(&dir.join("zscore.png"), &verdict)?;
        eprintln!("wrote a.exr, b.exr and zscore.png in {}", dir.display());
    }
    Ok(verdict.pass())
}
