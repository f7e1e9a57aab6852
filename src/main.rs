//! The `ashlight` command line: render, merge shards, list devices.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{anyhow, bail, Context as _, Result};
use clap::{Args, Parser, Subcommand};
use glam::Vec3;

use ashlight::gpu_scene::GpuScene;
use ashlight::integrator::{check_limits, PathTracer, RenderSettings};
use ashlight::output::{merge, Image};
use ashlight::scene::{self, LoadOptions, Scene};
use ashlight::shaders::feature_list;
use ashlight::vk::{list_devices, Context, ContextDesc};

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
        #[arg(long, default_value_t = 0.0)]
        exposure: f32,
    },
    /// List the Vulkan devices with their drivers.
    Devices,
}

#[derive(Args)]
struct RenderArgs {
    /// A .gltf or .glb file; omitted: the built-in Cornell box.
    scene: Option<PathBuf>,
    /// Film resolution, WIDTHxHEIGHT.
    #[arg(long, default_value = "256x256", value_parser = parse_res)]
    res: (u32, u32),
    /// Samples per pixel.
    #[arg(long, default_value_t = 64)]
    spp: u32,
    /// First sample index: renders samples K..K+spp, so shards of one render can be merged.
    #[arg(long = "spp-offset", default_value_t = 0)]
    spp_offset: u32,
    /// Random seed (with the pixel, sample index and dimension, it keys every random number).
    #[arg(long, default_value_t = 0)]
    seed: u32,
    /// Maximum path segments including the camera ray: 1 = emitters seen directly, 2 = direct light.
    #[arg(long = "max-depth", default_value_t = 8)]
    max_depth: u32,
    /// Russian roulette from this path vertex on (survival min(max(throughput), 0.95)).
    #[arg(long = "rr-depth", default_value_t = 5)]
    rr_depth: u32,
    /// Constant environment radiance R,G,B (or one value for grey), linear; default black.
    #[arg(long, value_parser = parse_rgb)]
    background: Option<Vec3>,
    /// Use the N-th perspective camera in depth-first node order.
    #[arg(long)]
    camera: Option<usize>,
    /// Output EXR path (linear float32 RGB); the PNG preview gets the same name with .png.
    #[arg(short, long, default_value = "out/render.exr")]
    out: PathBuf,
    /// PNG preview exposure in stops (the EXR is never scaled).
    #[arg(long, default_value_t = 0.0)]
    exposure: f32,
    /// Device index or name substring (see `ashlight devices`); default prefers discrete GPUs.
    #[arg(long)]
    device: Option<String>,
    /// Print the feature set, timings and counters.
    #[arg(short, long)]
    verbose: bool,
    /// Enable the Vulkan validation layer (also ASHLIGHT_VALIDATION=1).
    #[arg(long)]
    validation: bool,
    /// Target device time per dispatch in seconds (keeps each dispatch under GPU watchdogs).
    #[arg(long = "dispatch-seconds", default_value_t = 0.25)]
    dispatch_seconds: f64,
}

fn parse_res(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("'{s}' is not WIDTHxHEIGHT"))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("'{w}' is not a width"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("'{h}' is not a height"))?;
    if w == 0 || h == 0 {
        return Err("width and height must be positive".into());
    }
    Ok((w, h))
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
        return Err("radiance must be finite and non-negative".into());
    }
    Ok(c)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match cli.command {
        Command::Render(a) => render(a),
        Command::Merge { inputs, out, exposure } => merge_cmd(&inputs, &out, exposure),
        Command::Devices => devices(),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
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

fn merge_cmd(inputs: &[PathBuf], out: &Path, exposure: f32) -> Result<()> {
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

fn render(a: RenderArgs) -> Result<()> {
    let ext = a.out.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if ext != "exr" {
        bail!("--out {}: the output must be an .exr path (the PNG preview is written beside it)", a.out.display());
    }
    let opts = LoadOptions { camera: a.camera };
    let scene = load_scene(a.scene.as_deref(), &opts)?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    let background = a.background.unwrap_or(Vec3::ZERO);
    let settings = RenderSettings {
        width: a.res.0,
        height: a.res.1,
        spp: a.spp,
        spp_offset: a.spp_offset,
        seed: a.seed,
        max_depth: a.max_depth,
        rr_depth: a.rr_depth,
        background,
        dispatch_seconds: a.dispatch_seconds,
    };
    if scene.emissive_triangle_count() == 0 && background.max_element() <= 0.0 {
        eprintln!(
            "warning: {}: the scene has no emitters and the background is black, so the image is black (light it with --background R,G,B)",
            scene.name
        );
    }

    let ctx = Context::new(&ContextDesc { validation: a.validation, device: a.device.clone() })?;
    check_limits(&ctx, &settings)?;
    let (_, camera_source) = scene.camera_frame(settings.width, settings.height);
    eprintln!("camera: {camera_source}");

    let gpu = GpuScene::upload(&ctx, &scene, background)?;
    if a.verbose {
        eprintln!("device: {}", ctx.info);
        eprintln!(
            "scene: {} triangles ({} emissive), {} materials, {} BVH nodes built in {:.1} ms, {:.2} MiB on the device",
            gpu.stats.triangles,
            gpu.stats.emissive_triangles,
            gpu.stats.materials,
            gpu.stats.bvh_nodes,
            gpu.stats.bvh_build_time.as_secs_f64() * 1e3,
            gpu.stats.device_bytes as f64 / (1 << 20) as f64
        );
        eprintln!("megakernel features: {}", feature_list(&gpu.features));
    }
    let mut pt = PathTracer::new(&ctx, &gpu, &scene, &settings)?;
    if a.verbose {
        eprintln!(
            "shader: {} in {:.1} ms, pipeline created in {:.1} ms",
            if pt.shader_from_cache { "SPIR-V from cache" } else { "compiled" },
            pt.shader_compile_time.as_secs_f64() * 1e3,
            pt.pipeline_creation_time().as_secs_f64() * 1e3
        );
    }

    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        ctrlc::set_handler(move || {
            if c.swap(true, Ordering::SeqCst) {
                // Second Ctrl-C: the user really wants out.
                std::process::exit(130);
            }
        })
        .context("cannot install the Ctrl-C handler")?;
    }
    let bar = indicatif::ProgressBar::new(settings.spp as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} spp (eta {eta})")
            .map_err(|e| anyhow!("{e}"))?,
    );
    let result = pt.render(&cancel, |done| bar.set_position(done as u64));
    bar.finish_and_clear();
    let result = result?;

    result.image.write_exr(&a.out)?;
    let png = png_path(&a.out);
    result.image.write_png(&png, a.exposure)?;
    if result.cancelled {
        eprintln!("interrupted: wrote the {} spp accumulated so far (of {} asked)", result.spp_done, settings.spp);
    }
    let wall = result.wall_time.as_secs_f64();
    let samples = settings.width as f64 * settings.height as f64 * result.spp_done as f64;
    println!(
        "rendered {}x{} at {} spp on {} ({} {}) in {:.3} s{}: {:.2} Msamples/s -> {} (+ {})",
        settings.width,
        settings.height,
        result.spp_done,
        ctx.info.name,
        ctx.info.driver_name,
        ctx.info.driver_version_string(),
        wall,
        result.gpu_time.map(|g| format!(" (GPU {g:.3} s)")).unwrap_or_default(),
        samples / wall / 1e6,
        a.out.display(),
        png.display()
    );
    let c = result.counters;
    if a.verbose {
        eprintln!(
            "rays: {} camera, {} extension, {} shadow ({:.2} Mrays/s); {} dispatches",
            c.camera_rays,
            c.extension_rays,
            c.shadow_rays,
            (c.camera_rays + c.extension_rays + c.shadow_rays) as f64 / wall / 1e6,
            result.dispatches
        );
    }
    if c.nonfinite_samples > 0 {
        eprintln!("warning: {} non-finite samples were dropped", c.nonfinite_samples);
    }
    if c.traversal_capped > 0 {
        eprintln!("warning: {} rays hit the BVH traversal cap and were cut short", c.traversal_capped);
    }
    let messages = ctx.validation_messages();
    if !messages.is_empty() {
        bail!("{} Vulkan validation messages (see above)", messages.len());
    }
    Ok(())
}
