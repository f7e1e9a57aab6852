//! Shared helpers for the integration tests: a validated Vulkan context, image metrics, shared paths.
#![allow(dead_code)]

pub mod manifest;
pub mod media;
pub mod rng;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use ashlight::output::Image;
use ashlight::scene::{Material, PerspectiveCamera, Scene, Triangle};
use ashlight::vk::{Context, ContextDesc};
use glam::Vec3;

/// A context on the default device (lavapipe here) with the validation layer on, and the device's
/// default traversal choices (on a CPU device, scenes of up to 64 triangles are traced inline).
pub fn validated_context() -> Arc<Context> {
    validated_context_inline_max(None)
}

/// [`validated_context`] with everything read from buffers: the CWBVH for every scene, the materials
/// and light records not compiled in (src/inline_scene.rs).
pub fn validated_context_buffers() -> Arc<Context> {
    validated_context_with(Some(0), Some(false))
}

/// [`validated_context`] with scenes of up to `max` triangles traced inline (shaders/bvh/inline.glsl;
/// `Some(0)`: the CWBVH always).
pub fn validated_context_inline_max(max: Option<u32>) -> Arc<Context> {
    validated_context_with(max, None)
}

/// A validated context with the inline traversal's bound and the scene tables' choice
/// (`ContextDesc::inline_triangles_max`, `inline_tables`; None: the device's defaults).
fn validated_context_with(inline_triangles_max: Option<u32>, inline_tables: Option<bool>) -> Arc<Context> {
    Context::new(&ContextDesc {
        validation: true,
        device: None,
        ray_query: false,
        texel_access: None,
        stack_int64: true,
        inline_triangles_max,
        inline_tables,
    })
    .expect("a Vulkan device with validation layers")
}

/// Fail the test if the validation layer said anything.
pub fn assert_no_validation_messages(ctx: &Context) {
    let m = ctx.validation_messages();
    assert!(m.is_empty(), "{} validation messages:\n{}", m.len(), m.join("\n"));
}

pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The external model corpus (Khronos samples, the Stanford bunny...), which is not in the
/// repository: `Some(folder)` when `ASHLIGHT_SCENES` names it (a relative path is taken from the
/// repository root, as `.ci/run` sets it: `../shared/scenes`). When the variable is unset this prints
/// one line saying that `what` was skipped and returns `None`; when it is set but names no folder the
/// test fails: a CI run that asked for the corpus must not pass without it.
pub fn scene_corpus(what: &str) -> Option<PathBuf> {
    let Some(value) = std::env::var_os("ASHLIGHT_SCENES").filter(|v| !v.is_empty()) else {
        // Written to stderr directly, not through eprintln!, so that cargo test shows it on a pass too.
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "skipped: {what} (needs the external model corpus: set ASHLIGHT_SCENES to its folder)"
        );
        return None;
    };
    let path = PathBuf::from(&value);
    let path = if path.is_relative() { repo_root().join(path) } else { path };
    assert!(
        path.is_dir(),
        "ASHLIGHT_SCENES={} names no folder ({} does not exist or is not a directory): the external model \
         corpus was asked for but is missing; unset ASHLIGHT_SCENES to skip the corpus tests",
        value.to_string_lossy(),
        path.display()
    );
    Some(path)
}

/// The committed Cornell reference (`assets/cornell/ref_cornell_256.exr`): Mitsuba 3 at 32768 spp,
/// 256x256, stored as half floats (see `assets/cornell/README.md` and `half_float_rounding_bound`).
pub fn cornell_reference() -> Image {
    Image::read_exr(&repo_root().join("assets/cornell/ref_cornell_256.exr")).unwrap()
}

/// The largest relative rounding error a half float can hide in `img`: a stored value v stands for
/// an original within half a unit in the last place of v, so |original - v| / |v| <= ulp(v) / (2 |v|),
/// 2^-11 for normal half floats (larger for subnormals, whose absolute error is at most 2^-25).
/// Returns (worst relative bound over values >= 2^-14, worst absolute bound over the rest).
pub fn half_float_rounding_bound(img: &Image) -> (f64, f64) {
    let (mut rel, mut abs) = (0f64, 0f64);
    for p in &img.pixels {
        for &v in p {
            let v = v.abs() as f64;
            if v >= 2f64.powi(-14) {
                let ulp = 2f64.powi(v.log2().floor() as i32 - 10);
                rel = rel.max(ulp / 2.0 / v);
            } else {
                abs = abs.max(2f64.powi(-25));
            }
        }
    }
    (rel, abs)
}

/// relMSE as the reference's README defines it (the library's metric).
pub fn rel_mse(test: &Image, reference: &Image) -> f64 {
    ashlight::metrics::rel_mse(test, reference).unwrap()
}

/// Box-downsample by an integer factor: with a box pixel filter, the mean of a k x k block of pixel
/// means is exactly the coarser pixel's box-filtered value, so a reference can be compared at a lower
/// resolution without bias.
pub fn downsample(img: &Image, k: u32) -> Image {
    assert!(img.width.is_multiple_of(k) && img.height.is_multiple_of(k));
    let (w, h) = (img.width / k, img.height / k);
    let mut pixels = vec![[0f32; 3]; (w * h) as usize];
    for y in 0..img.height {
        for x in 0..img.width {
            let p = img.pixels[(y * img.width + x) as usize];
            let q = &mut pixels[((y / k) * w + x / k) as usize];
            for c in 0..3 {
                q[c] += p[c] / (k * k) as f32;
            }
        }
    }
    Image { width: w, height: h, pixels, ..img.clone() }
}

/// Per-channel mean and its standard error from the spread of pixel values (pixels are independent
/// estimates, so the image mean's variance is the pixel variance over the pixel count).
pub fn mean_and_standard_error(img: &Image) -> ([f64; 3], [f64; 3]) {
    let n = img.pixels.len() as f64;
    let mean = img.mean();
    let mut var = [0.0f64; 3];
    for p in &img.pixels {
        for c in 0..3 {
            var[c] += (p[c] as f64 - mean[c]).powi(2);
        }
    }
    let se = var.map(|v| (v / (n - 1.0) / n).sqrt());
    (mean, se)
}

/// The scene rendered by light sampling, BSDF sampling and MIS, with `base`'s size, spp and seed,
/// independent numbers and the variance layer (for `assert_image_means_agree`); no sample may be
/// non-finite.
pub fn render_each_strategy(
    ctx: &Arc<Context>,
    scene: &Scene,
    base: &ashlight::integrator::RenderSettings,
) -> Vec<(ashlight::integrator::Strategy, ashlight::integrator::RenderResult)> {
    use ashlight::integrator::{render_scene, RenderSettings, Sampler, Strategy};
    [Strategy::Light, Strategy::Bsdf, Strategy::Mis]
        .into_iter()
        .map(|strategy| {
            let s = RenderSettings { strategy, aov: true, sampler: Sampler::Independent, ..base.clone() };
            let r = render_scene(ctx, scene, &s).unwrap();
            assert_eq!(r.counters.nonfinite_samples, 0);
            (strategy, r)
        })
        .collect()
}

/// Renders of one scene by several estimators (strategies, ...) estimate the same image: their image
/// means agree pairwise within 5 combined standard errors per channel, each standard error from the
/// render's variance layer (`aov: true`; the image mean's variance is the sum of the pixel means'
/// variances over the pixel count squared).
pub fn assert_image_means_agree<L: std::fmt::Debug>(renders: &[(L, ashlight::integrator::RenderResult)]) {
    let stats: Vec<([f64; 3], [f64; 3])> = renders
        .iter()
        .map(|(_, r)| {
            let var = &r.aov.as_ref().expect("the renders need their variance layer (aov)").variance;
            let n = var.len() as f64;
            let se = [0, 1, 2].map(|c| var.iter().map(|p| p[c] as f64).sum::<f64>().sqrt() / n);
            (r.image.mean(), se)
        })
        .collect();
    for i in 0..renders.len() {
        for j in i + 1..renders.len() {
            for c in 0..3 {
                let z = (stats[i].0[c] - stats[j].0[c]) / (stats[i].1[c].powi(2) + stats[j].1[c].powi(2)).sqrt();
                eprintln!(
                    "{:?} vs {:?} channel {c}: {:.6} vs {:.6}, z {z:+.2}",
                    renders[i].0, renders[j].0, stats[i].0[c], stats[j].0[c]
                );
                assert!(z.abs() < 5.0, "{:?} and {:?} disagree: z = {z}", renders[i].0, renders[j].0);
            }
        }
    }
}

/// A fresh scratch folder for one test, removed when the test passes (kept, and its path printed, when
/// it panics, to look at what the test wrote).
pub struct TestDir(PathBuf);

impl std::ops::Deref for TestDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for TestDir {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("test files kept in {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// `ashlight-test-NAME-PID-N` under the system's temp folder (N counts the folders this process made,
/// so two tests of one binary never share one).
pub fn temp_dir(name: &str) -> TestDir {
    static N: AtomicUsize = AtomicUsize::new(0);
    let n = N.fetch_add(1, Ordering::SeqCst);
    let d = std::env::temp_dir().join(format!("ashlight-test-{name}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    TestDir(d)
}

/// Icosphere of unit radius, `levels` subdivisions, winding facing INWARD (front faces seen from inside).
pub fn inward_icosphere(levels: u32) -> Vec<[Vec3; 3]> {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let v: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let idx = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let mut tris: Vec<[Vec3; 3]> = idx.iter().map(|f| [v[f[0]], v[f[1]], v[f[2]]]).collect();
    for _ in 0..levels {
        let mut next = Vec::new();
        for [a, b, c] in tris {
            let (ab, bc, ca) = ((a + b).normalize(), (b + c).normalize(), (c + a).normalize());
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    // The icosahedron above winds counter-clockwise seen from outside; reverse it to face inward.
    tris.into_iter().map(|[a, b, c]| [a, c, b]).collect()
}

/// A closed unit sphere seen from its centre, faces inward, albedo 0.5, emission 1 (tests/furnace.rs).
pub fn furnace_scene() -> Scene {
    let triangles: Vec<Triangle> =
        inward_icosphere(2).into_iter().map(|p| Triangle { p, n: None, material: 0 }).collect();
    for t in &triangles {
        let centroid = (t.p[0] + t.p[1] + t.p[2]) / 3.0;
        assert!(t.normal_scaled().dot(centroid) < 0.0, "faces must point inward");
    }
    Scene {
        name: "furnace sphere".into(),
        triangles,
        materials: vec![Material { emission: Vec3::ONE, ..Material::lambertian("furnace", Vec3::splat(0.5)) }],
        camera: Some(PerspectiveCamera::look_at(Vec3::ZERO, Vec3::NEG_Z, Vec3::Y, 1.2, "test".into())),
        warnings: vec![],
        uvs: vec![],
        textures: vec![],
        tangents: vec![],
        lights: vec![],
        bounds_min: Vec3::splat(-1.0),
        bounds_max: Vec3::splat(1.0),
        density_grids: vec![],
    }
}

/// Pearson's chi-square statistic with cells of expected count < 5 pooled into one (Mitsuba's and
/// pbrt's practice); returns (statistic, degrees of freedom, p-value). Observations in cells where
/// nothing is expected make the statistic infinite: the routine fails.
pub fn chi_square(observed: &[f64], expected: &[f64]) -> (f64, f64, f64) {
    use statrs::distribution::{ChiSquared, ContinuousCDF};
    let (mut stat, mut cells, mut pool_o, mut pool_e) = (0.0, 0usize, 0.0, 0.0);
    for (&o, &e) in observed.iter().zip(expected) {
        if e < 5.0 {
            pool_o += o;
            pool_e += e;
        } else {
            stat += (o - e).powi(2) / e;
            cells += 1;
        }
    }
    if pool_e > 0.0 || pool_o > 0.0 {
        stat += if pool_e > 0.0 { (pool_o - pool_e).powi(2) / pool_e } else { f64::INFINITY };
        cells += 1;
    }
    let dof = (cells - 1) as f64;
    (stat, dof, 1.0 - ChiSquared::new(dof).unwrap().cdf(stat))
}

/// Run the ashlight binary with validation on and no backtraces; whatever it returns, no panic may
/// reach its stderr.
pub fn run_ashlight(args: &[&str]) -> std::process::Output {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ashlight"))
        .args(args)
        .env("ASHLIGHT_VALIDATION", "1")
        .env_remove("RUST_BACKTRACE")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "ashlight {args:?} panicked:\n{stderr}");
    out
}

/// The GLB container: 12-byte header, a JSON chunk padded with spaces, a BIN chunk padded with zeros.
pub fn glb_bytes(doc: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut json_bytes = serde_json::to_vec(doc).unwrap();
    while !json_bytes.len().is_multiple_of(4) {
        json_bytes.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json_bytes);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}
