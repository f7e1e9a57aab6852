//! `ashlight converge`: error against a reference as a function of time, for estimator variants.
//!
//! Each variant renders a doubling series of spp (1, 2, 4, ...) in one progressive run (the
//! counter-based RNG makes the image after N samples the same as a fresh N-spp render), and each
//! point records the cumulative wall and GPU time of its dispatches (compile and readback excluded)
//! and the error against the reference. Adding a variant is one line in [`VARIANTS`].

use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use anyhow::{anyhow, bail, Context as _, Result};

use crate::gpu_scene::GpuScene;
use crate::integrator::{
    Integrator, LightSampler, PathTracer, RenderSettings, RussianRoulette, Sampler, Strategy, Transmittance,
};
use crate::metrics::{rel_mse, rmse_clamped};
use crate::output::Image;
use crate::scene::density_grid::MajorantMode;
use crate::scene::Scene;
use crate::vk::Context;

/// An estimator variant: a named change to the render settings.
pub struct Variant {
    pub name: &'static str,
    pub description: &'static str,
    pub apply: fn(&mut RenderSettings),
    /// Why the variant converges to something else than the base settings' answer (None: unbiased).
    pub bias: Option<&'static str>,
}

const fn variant(name: &'static str, description: &'static str, apply: fn(&mut RenderSettings)) -> Variant {
    Variant { name, description, apply, bias: None }
}

const fn biased(name: &'static str, description: &'static str, apply: fn(&mut RenderSettings)) -> Variant {
    Variant { name, description, apply, bias: Some(description) }
}

/// Every variant `converge` knows. Later estimators register here, one line each.
#[rustfmt::skip]
pub const VARIANTS: &[Variant] = &[
    variant("default", "NEE + cosine sampling, throughput RR from vertex 5, max depth 8, Sobol' samples", |_| {}),
    variant("independent", "independent random numbers instead of the Sobol' sampler", |s| s.sampler = Sampler::Independent),
    variant("rr-off", "no Russian roulette (paths run to max depth)", |s| s.rr = RussianRoulette::Off),
    variant("rr-const-0.5", "roulette with constant survival 0.5", |s| s.rr = RussianRoulette::Constant(0.5)),
    variant("rr-const-0.8", "roulette with constant survival 0.8", |s| s.rr = RussianRoulette::Constant(0.8)),
    variant("rr-start-1", "throughput roulette from the first vertex", |s| s.rr_depth = 1),
    variant("rr-start-3", "throughput roulette from vertex 3", |s| s.rr_depth = 3),
    biased("max-depth-3", "at most 3 segments (direct light + 1 bounce): biased", |s| s.max_depth = 3),
    biased("max-depth-16", "at most 16 segments: a longer-path answer than depth 8", |s| s.max_depth = 16),
    variant("bsdf-only", "no light sampling: emitters found by BSDF sampling", |s| s.strategy = Strategy::Bsdf),
    variant("mis", "light and BSDF sampling combined by MIS (power heuristic)", |s| s.strategy = Strategy::Mis),
    variant("light-power", "emitters chosen in proportion to power (alias table)", |s| s.light_sampler = LightSampler::Power),
    variant("light-bvh", "emitters chosen by the light BVH (power, distance, orientation)", |s| s.light_sampler = LightSampler::Bvh),
    biased("direct", "direct illumination only (emission + one bounce of direct light)", |s| s.integrator = Integrator::Direct),
    biased("whitted", "Whitted: direct light + mirror/glass recursion, no indirect diffuse", |s| s.integrator = Integrator::Whitted),
    // Heterogeneous media (density grids; elsewhere these change nothing). Steps in scene units: the
    // cloud of assets/media/grids/cornell_cloud.gltf has radius 0.35.
    variant("tr-ratio", "grids: delta tracking free flights, ratio tracking shadow rays", |s| s.transmittance = Transmittance::Ratio),
    variant("tr-track", "grids: delta tracking free flights and 0/1 shadow transmittance", |s| s.transmittance = Transmittance::Track),
    biased("tr-march-0.1", "grids: ray marching with step 0.1 (biased)", |s| s.transmittance = Transmittance::March(0.1)),
    biased("tr-march-0.03", "grids: ray marching with step 0.03 (biased)", |s| s.transmittance = Transmittance::March(0.03)),
    biased("tr-march-0.01", "grids: ray marching with step 0.01 (biased)", |s| s.transmittance = Transmittance::March(0.01)),
    variant("majorant-global", "grids: one global majorant instead of the majorant grid", |s| s.majorant = MajorantMode::Global),
    biased("single-scatter", "media: single scattering only (--max-scatter 1)", |s| s.max_scatter = 1),
];

pub fn find_variant(name: &str) -> Result<&'static Variant> {
    VARIANTS.iter().find(|v| v.name == name).ok_or_else(|| {
        let names: Vec<_> = VARIANTS.iter().map(|v| v.name).collect();
        anyhow!("unknown variant '{name}'; known: {}", names.join(", "))
    })
}

#[derive(Clone, Debug)]
pub struct Point {
    pub variant: String,
    pub spp: u32,
    pub wall_s: f64,
    pub gpu_s: Option<f64>,
    pub relmse: f64,
    pub rmse_clamped: f64,
}

impl Point {
    /// GPU time when timestamps exist, else wall time.
    pub fn time(&self) -> f64 {
        self.gpu_s.unwrap_or(self.wall_s)
    }
    pub fn error(&self, metric: Metric) -> f64 {
        match metric {
            Metric::RelMse => self.relmse,
            Metric::RmseClamped => self.rmse_clamped,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Metric {
    RelMse,
    RmseClamped,
}

impl Metric {
    pub fn name(self) -> &'static str {
        match self {
            Metric::RelMse => "relMSE",
            Metric::RmseClamped => "RMSE (clamped to [0,1])",
        }
    }
    /// Log-log slope of error against time for an unbiased Monte Carlo estimator: MSE-like metrics
    /// fall as 1/t, RMSE-like as 1/sqrt(t).
    pub fn guide_slope(self) -> f64 {
        match self {
            Metric::RelMse => -1.0,
            Metric::RmseClamped => -0.5,
        }
    }
}

pub struct ConvergeOptions {
    /// Largest spp of the doubling series.
    pub max_spp: u32,
    /// Stop a variant's series once its cumulative time passes this many seconds.
    pub time_budget: Option<f64>,
}

/// Run the series for every variant; `on_point` sees each point as it is measured.
pub fn run(
    ctx: &Arc<Context>,
    scene: &Scene,
    reference: &Image,
    base: &RenderSettings,
    variants: &[&Variant],
    opts: &ConvergeOptions,
    mut on_point: impl FnMut(&Point),
) -> Result<Vec<Point>> {
    if (base.width, base.height) != (reference.width, reference.height) {
        bail!(
            "the render is {}x{} but the reference is {}x{}",
            base.width,
            base.height,
            reference.width,
            reference.height
        );
    }
    let gpu = GpuScene::upload(ctx, scene, base.lighting())?;
    let never = AtomicBool::new(false);
    let mut points = Vec::new();
    for v in variants {
        let mut settings = base.clone();
        (v.apply)(&mut settings);
        settings.spp = opts.max_spp;
        let mut pt = PathTracer::new(ctx, &gpu, scene, &settings)?;
        let (mut wall, mut gpu_time) = (0.0, Some(0.0));
        let mut target = 1u32;
        loop {
            for t in pt.render_until(target, &never, |_| {})? {
                wall += t.wall_seconds;
                gpu_time = match (gpu_time, t.gpu_seconds) {
                    (Some(a), Some(b)) => Some(a + b),
                    _ => None,
                };
            }
            let image = pt.image()?;
            let p = Point {
                variant: v.name.to_string(),
                spp: target,
                wall_s: wall,
                gpu_s: gpu_time,
                relmse: rel_mse(&image, reference)?,
                rmse_clamped: rmse_clamped(&image, reference)?,
            };
            on_point(&p);
            let elapsed = p.time();
            points.push(p);
            let done = match opts.time_budget {
                Some(budget) => elapsed >= budget || target >= 1 << 20,
                None => target >= opts.max_spp,
            };
            if done {
                break;
            }
            target = match opts.time_budget {
                Some(_) => target * 2,
                None => (target * 2).min(opts.max_spp),
            };
        }
    }
    Ok(points)
}

pub fn write_csv(points: &[Point], path: &Path) -> Result<()> {
    let mut s = String::from("variant,spp,wall_s,gpu_s,relmse,rmse_clamped\n");
    for p in points {
        s += &format!(
            "{},{},{:.6},{},{:.6e},{:.6e}\n",
            p.variant,
            p.spp,
            p.wall_s,
            p.gpu_s.map(|g| format!("{g:.6}")).unwrap_or_default(),
            p.relmse,
            p.rmse_clamped
        );
    }
    crate::output::write_file_atomic(path, s.as_bytes())
}

/// Series of (time, error) per variant, in variant order.
fn series(points: &[Point], metric: Metric) -> Vec<(String, Vec<(f64, f64)>)> {
    let mut out: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for p in points {
        let xy = (p.time(), p.error(metric));
        match out.iter_mut().find(|(n, _)| *n == p.variant) {
            Some((_, v)) => v.push(xy),
            None => out.push((p.variant.clone(), vec![xy])),
        }
    }
    out
}

/// Log-log interpolation of y at x along a polyline sorted by x; None outside its range.
fn interpolate(xy: &[(f64, f64)], x: f64) -> Option<f64> {
    xy.windows(2).find(|w| w[0].0 <= x && x <= w[1].0).map(|w| {
        let (x0, y0, x1, y1) = (w[0].0.ln(), w[0].1.ln(), w[1].0.ln(), w[1].1.ln());
        let t = if x1 > x0 { (x.ln() - x0) / (x1 - x0) } else { 0.0 };
        (y0 + t * (y1 - y0)).exp()
    })
}

/// Error of each variant at time `at`, by default the largest time every variant reached.
pub fn equal_time_table(points: &[Point], metric: Metric, at: Option<f64>) -> (f64, Vec<(String, Option<f64>)>) {
    let s = series(points, metric);
    let t = at.unwrap_or_else(|| {
        s.iter().map(|(_, v)| v.iter().map(|p| p.0).fold(0.0, f64::max)).fold(f64::INFINITY, f64::min)
    });
    (t, s.iter().map(|(n, v)| (n.clone(), interpolate(v, t))).collect())
}

/// Time each variant needs to reach error `level`, by default the smallest error every variant reached
/// (None if it never does within its series, e.g. a biased variant whose error stalls).
pub fn equal_error_table(points: &[Point], metric: Metric, level: Option<f64>) -> (f64, Vec<(String, Option<f64>)>) {
    let s = series(points, metric);
    let e = level.unwrap_or_else(|| {
        s.iter().map(|(_, v)| v.iter().map(|p| p.1).fold(f64::INFINITY, f64::min)).fold(0.0, f64::max)
    });
    let rows = s
        .iter()
        .map(|(n, v)| {
            // First crossing of the error level, interpolated in log-log between the two points.
            let t = v.windows(2).find(|w| w[0].1 >= e && w[1].1 <= e).map(|w| {
                let (x0, y0, x1, y1) = (w[0].0.ln(), w[0].1.ln(), w[1].0.ln(), w[1].1.ln());
                let f = if y1 != y0 { (e.ln() - y0) / (y1 - y0) } else { 0.0 };
                (x0 + f * (x1 - x0)).exp()
            });
            let t = t.or_else(|| v.first().filter(|p| p.1 <= e).map(|p| p.0));
            (n.clone(), t)
        })
        .collect();
    (e, rows)
}

/// An extra labelled point on the chart, e.g. another renderer's measured time and error.
#[derive(Clone, Debug)]
pub struct ExtraPoint {
    pub label: String,
    pub time: f64,
    pub error: f64,
}

impl std::str::FromStr for ExtraPoint {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let parts: Vec<&str> = s.rsplitn(3, ',').collect();
        if parts.len() != 3 {
            return Err(format!("'{s}': expected \"LABEL,TIME_S,ERROR\""));
        }
        let error: f64 = parts[0].trim().parse().map_err(|_| format!("'{}' is not an error value", parts[0]))?;
        let time: f64 = parts[1].trim().parse().map_err(|_| format!("'{}' is not a time in seconds", parts[1]))?;
        if !(time > 0.0 && error > 0.0 && time.is_finite() && error.is_finite()) {
            return Err("time and error must be finite and positive (the chart is log-log)".into());
        }
        Ok(ExtraPoint { label: parts[2].trim().to_string(), time, error })
    }
}

fn ensure_font() -> Result<()> {
    use std::sync::OnceLock;
    static FONT: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        const CANDIDATES: &[&str] = &[
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/TTF/DejaVuSans.ttf",
            "/usr/share/fonts/dejavu/DejaVuSans.ttf",
        ];
        let bytes = CANDIDATES
            .iter()
            .find_map(|p| std::fs::read(p).ok())
            .ok_or("no DejaVu Sans font found for chart labels (Debian/Ubuntu: apt-get install fonts-dejavu-core)")?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, bytes)
            .map_err(|_| "the DejaVu Sans font file is not a valid font".to_string())
    })
    .clone()
    .map_err(|e| anyhow!(e))
}

/// Draw the log-log error-vs-time chart as PNG and SVG.
pub fn chart(
    points: &[Point],
    extra: &[ExtraPoint],
    metric: Metric,
    title: &str,
    png: &Path,
    svg: &Path,
) -> Result<()> {
    use plotters::prelude::*;
    ensure_font()?;
    let s = series(points, metric);
    let all_x = s.iter().flat_map(|(_, v)| v.iter().map(|p| p.0)).chain(extra.iter().map(|p| p.time));
    let all_y = s.iter().flat_map(|(_, v)| v.iter().map(|p| p.1)).chain(extra.iter().map(|p| p.error));
    let (x0, x1) = all_x.fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
    let (y0, y1) = all_y.fold((f64::INFINITY, 0.0f64), |(a, b), y| (a.min(y), b.max(y)));
    if !(x0 > 0.0 && y0 > 0.0 && x1.is_finite() && y1.is_finite()) {
        bail!("nothing positive to chart");
    }
    let (x0, x1, y0, y1) = (x0 / 1.5, x1 * 1.5, y0 / 1.5, y1 * 1.5);

    fn draw<DB: DrawingBackend>(
        root: DrawingArea<DB, plotters::coord::Shift>,
        s: &[(String, Vec<(f64, f64)>)],
        extra: &[ExtraPoint],
        metric: Metric,
        title: &str,
        range: (f64, f64, f64, f64),
    ) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let (x0, x1, y0, y1) = range;
        root.fill(&WHITE).map_err(|e| anyhow!("{e:?}"))?;
        let mut c = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| anyhow!("{e:?}"))?;
        c.configure_mesh()
            .x_desc("time (s, GPU timestamps)")
            .x_labels(12)
            .y_labels(12)
            .y_desc(metric.name())
            .x_label_formatter(&|x| format!("{x:.3}"))
            .y_label_formatter(&|y| format!("{y:.1e}"))
            .draw()
            .map_err(|e| anyhow!("{e:?}"))?;
        // The 1/sqrt(t) guide (in RMSE terms) through the first variant's last point.
        if let Some((_, v)) = s.first() {
            let (gx, gy) = *v.last().unwrap();
            let slope = metric.guide_slope();
            let f = |x: f64| gy * (x / gx).powf(slope);
            c.draw_series(LineSeries::new(
                (0..=40).map(|i| {
                    let x = x0 * (x1 / x0).powf(i as f64 / 40.0);
                    (x, f(x))
                }),
                BLACK.mix(0.35).stroke_width(1),
            ))
            .map_err(|e| anyhow!("{e:?}"))?
            .label(format!("1/sqrt(t) error (slope {slope} for {})", metric.name()))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.mix(0.35)));
        }
        for (i, (name, v)) in s.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            c.draw_series(LineSeries::new(v.iter().copied(), color.stroke_width(2)))
                .map_err(|e| anyhow!("{e:?}"))?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
            c.draw_series(v.iter().map(|&p| Circle::new(p, 3, color.filled()))).map_err(|e| anyhow!("{e:?}"))?;
        }
        for p in extra {
            c.draw_series(std::iter::once(TriangleMarker::new((p.time, p.error), 7, RED.filled())))
                .map_err(|e| anyhow!("{e:?}"))?
                .label(p.label.as_str())
                .legend(|(x, y)| TriangleMarker::new((x + 9, y), 6, RED.filled()));
        }
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| anyhow!("{e:?}"))?;
        root.present().map_err(|e| anyhow!("{e:?}"))?;
        Ok(())
    }
    let range = (x0, x1, y0, y1);
    // Drawn into temporary files renamed into place (the backends pick the format by the extension,
    // which the temporary name keeps).
    crate::output::write_atomic(png, |tmp| {
        draw(BitMapBackend::new(tmp, (960, 640)).into_drawing_area(), &s, extra, metric, title, range)
            .with_context(|| format!("cannot draw {}", png.display()))
    })?;
    crate::output::write_atomic(svg, |tmp| {
        draw(SVGBackend::new(tmp, (960, 640)).into_drawing_area(), &s, extra, metric, title, range)
            .with_context(|| format!("cannot draw {}", svg.display()))
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(v: &str, t: f64, e: f64) -> Point {
        Point { variant: v.into(), spp: 1, wall_s: t, gpu_s: Some(t), relmse: e, rmse_clamped: e.sqrt() }
    }

    #[test]
    fn equal_time_and_error_interpolate_in_log_log() {
        // a: error 1/t over t in [1, 4]; b: error 2/t over t in [1, 8].
        let pts = vec![pt("a", 1.0, 1.0), pt("a", 4.0, 0.25), pt("b", 1.0, 2.0), pt("b", 8.0, 0.25)];
        let (t, rows) = equal_time_table(&pts, Metric::RelMse, None);
        assert_eq!(t, 4.0);
        assert!((rows[0].1.unwrap() - 0.25).abs() < 1e-12);
        assert!((rows[1].1.unwrap() - 0.5).abs() < 1e-12);
        let (e, rows) = equal_error_table(&pts, Metric::RelMse, None);
        assert_eq!(equal_error_table(&pts, Metric::RelMse, Some(1.0)).1[0].1, Some(1.0));
        assert_eq!(e, 0.25);
        assert!((rows[0].1.unwrap() - 4.0).abs() < 1e-9);
        assert!((rows[1].1.unwrap() - 8.0).abs() < 1e-9);
    }

    #[test]
    fn variant_names_are_unique_and_found() {
        for (i, v) in VARIANTS.iter().enumerate() {
            assert!(VARIANTS[..i].iter().all(|w| w.name != v.name));
            assert_eq!(find_variant(v.name).unwrap().name, v.name);
        }
        assert!(find_variant("nope").is_err());
    }

    #[test]
    fn extra_point_parses_labels_with_commas() {
        let p: ExtraPoint = "Mitsuba 3, llvm,1.02,0.00426".parse().unwrap();
        assert_eq!((p.label.as_str(), p.time, p.error), ("Mitsuba 3, llvm", 1.02, 0.00426));
        assert!("x,0,1".parse::<ExtraPoint>().is_err());
    }
}
