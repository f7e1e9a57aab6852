//! Output: linear float32 RGB EXR (with spp, sample offset and seed as header attributes), an sRGB
//! PNG preview, and merging of sample-range shards weighted by their spp.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{anyhow, bail, Context as _, Result};

/// A rendered (or loaded) image: the per-pixel mean over `spp` samples, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f32; 3]>,
    /// Samples per pixel the mean is over (None for images not made by ashlight, e.g. references).
    pub spp: Option<u64>,
    /// First sample index (`--spp-offset`).
    pub spp_offset: Option<u64>,
    pub seed: Option<u32>,
    /// What was rendered: the scene file's name and a hash of the loaded scene's content, as
    /// "NAME:HASH" (`Scene::content_hash`); shards merge only when the hashes agree.
    pub scene: Option<String>,
    /// The estimator settings that change the expected image, e.g.
    /// "maxDepth=8,rrDepth=5,rr=throughput,strategy=light,lightSampler=bvh,integrator=path,background=0/0/0";
    /// shards merge only when these agree.
    pub estimator: Option<String>,
}

/// One header attribute holds ashlight's render record, e.g. "spp=64 sppOffset=0 seed=3
/// scene=cornell.gltf:0123456789abcdef estimator=maxDepth=8,...". One, because
/// the exr crate keeps custom attributes in a HashMap and writes several of them in a random order,
/// which would make two renders of the same samples differ in their bytes.
const ATTR_RENDER: &str = "ashlight";

impl Image {
    pub fn mean(&self) -> [f64; 3] {
        let mut m = [0.0f64; 3];
        for p in &self.pixels {
            for c in 0..3 {
                m[c] += p[c] as f64;
            }
        }
        m.map(|x| x / self.pixels.len().max(1) as f64)
    }

    pub fn write_exr(&self, path: &Path) -> Result<()> {
        self.write_exr_with_layers(path, &[])
    }

    /// Write the image as R, G, B plus extra channels (full EXR channel names such as "bounce1.R"),
    /// each a plane of width * height samples, all in one part.
    pub fn write_exr_with_layers(&self, path: &Path, extra: &[(String, Vec<f32>)]) -> Result<()> {
        use exr::prelude::{
            AnyChannel, AnyChannels, AttributeValue, Encoding, FlatSamples, Layer, LayerAttributes, LineOrder, Text,
            WritableImage,
        };
        let n = self.pixels.len();
        let mut channels: Vec<AnyChannel<FlatSamples>> = (0..3)
            .map(|c| {
                let name = ["R", "G", "B"][c];
                AnyChannel::new(name, FlatSamples::F32(self.pixels.iter().map(|p| p[c]).collect()))
            })
            .collect();
        for (name, plane) in extra {
            if plane.len() != n {
                bail!("layer {name} has {} samples for {n} pixels", plane.len());
            }
            channels.push(AnyChannel::new(name.as_str(), FlatSamples::F32(plane.clone())));
        }
        // Increasing line order: blocks are written in a fixed order, so equal pixels give equal files
        // (the default, unspecified order lets parallel compression write blocks as they finish).
        let encoding = Encoding { line_order: LineOrder::Increasing, ..Encoding::SMALL_LOSSLESS };
        let attributes = LayerAttributes {
            software_name: Some(Text::from(concat!("ashlight ", env!("CARGO_PKG_VERSION")))),
            ..LayerAttributes::default()
        };
        let layer = Layer::new(
            (self.width as usize, self.height as usize),
            attributes,
            encoding,
            AnyChannels::sort(channels.into()),
        );
        let mut image = exr::prelude::Image::from_layer(layer);
        let mut record = Vec::new();
        if let Some(spp) = self.spp {
            record.push(format!("spp={spp}"));
        }
        if let Some(off) = self.spp_offset {
            record.push(format!("sppOffset={off}"));
        }
        if let Some(seed) = self.seed {
            record.push(format!("seed={seed}"));
        }
        if let Some(scene) = &self.scene {
            record.push(format!("scene={}", encode_field(scene)));
        }
        if let Some(estimator) = &self.estimator {
            record.push(format!("estimator={}", encode_field(estimator)));
        }
        if !record.is_empty() {
            image
                .attributes
                .other
                .insert(Text::from(ATTR_RENDER), AttributeValue::Text(Text::from(record.join(" ").as_str())));
        }
        write_atomic(path, |tmp| {
            image.write().to_file(tmp).map_err(|e| anyhow!("cannot write {}: {e}", path.display()))
        })
    }

    /// Every channel of the first part of an EXR, by name, as f32 planes (for tests and tools).
    pub fn read_exr_channels(path: &Path) -> Result<BTreeMap<String, Vec<f32>>> {
        use exr::prelude::{read, ReadChannels, ReadLayers};
        let image = read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .first_valid_layer()
            .all_attributes()
            .from_file(path)
            .map_err(|e| anyhow!("{}: cannot read as an EXR image: {e}", path.display()))?;
        Ok(image
            .layer_data
            .channel_data
            .list
            .iter()
            .map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect()))
            .collect())
    }

    /// Read the R, G, B channels of the first layer, and ashlight's render record when present.
    pub fn read_exr(path: &Path) -> Result<Image> {
        use exr::prelude::{read, AttributeValue, ReadChannels, ReadLayers, ReadSpecificChannel, Text, Vec2};
        let name = path.display();
        let image = read()
            .no_deep_data()
            .largest_resolution_level()
            .specific_channels()
            .required("R")
            .required("G")
            .required("B")
            .collect_pixels(
                |res: Vec2<usize>, _| (res.x(), vec![[0f32; 3]; res.x() * res.y()]),
                |(w, px): &mut (usize, Vec<[f32; 3]>), pos: Vec2<usize>, (r, g, b): (f32, f32, f32)| {
                    px[pos.y() * *w + pos.x()] = [r, g, b];
                },
            )
            .first_valid_layer()
            .all_attributes()
            .from_file(path)
            .map_err(|e| anyhow!("{name}: cannot read as an RGB EXR image: {e}"))?;
        let size = image.layer_data.size;
        // The exr crate reads custom attributes into the layer's map, whichever map wrote them.
        let key = Text::from(ATTR_RENDER);
        let record = match image.layer_data.attributes.other.get(&key).or_else(|| image.attributes.other.get(&key)) {
            Some(AttributeValue::Text(t)) => t.to_string(),
            Some(_) => bail!("{name}: attribute {ATTR_RENDER} has an unexpected type"),
            None => String::new(),
        };
        let text = |key: &str| -> Option<String> {
            record
                .split_whitespace()
                .find_map(|field| field.strip_prefix(key).and_then(|r| r.strip_prefix('=')))
                .map(decode_field)
        };
        let parse = |key: &str| -> Result<Option<u64>> {
            for field in record.split_whitespace() {
                if let Some(v) = field.strip_prefix(key).and_then(|r| r.strip_prefix('=')) {
                    let v = v
                        .parse()
                        .map_err(|_| anyhow!("{name}: {ATTR_RENDER} attribute: {key}={v} is not an integer"))?;
                    return Ok(Some(v));
                }
            }
            Ok(None)
        };
        let spp = parse("spp")?;
        let spp_offset = parse("sppOffset")?;
        let seed = parse("seed")?.map(|s| s as u32);
        Ok(Image {
            width: size.x() as u32,
            height: size.y() as u32,
            pixels: image.layer_data.channel_data.pixels.1,
            spp,
            spp_offset,
            seed,
            scene: text("scene"),
            estimator: text("estimator"),
        })
    }

    /// 8-bit sRGB preview: linear * 2^exposure, clamped, sRGB transfer function.
    pub fn write_png(&self, path: &Path, exposure: f32) -> Result<()> {
        let scale = 2f32.powf(exposure);
        let mut bytes = Vec::with_capacity(self.pixels.len() * 3);
        for p in &self.pixels {
            for c in p {
                bytes.push((linear_to_srgb(c * scale) * 255.0 + 0.5) as u8);
            }
        }
        write_png_rgb8(path, self.width, self.height, &bytes)
    }
}

/// Write 8-bit sRGB RGB pixels (row 0 at the top) as a PNG, atomically.
pub fn write_png_rgb8(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<()> {
    write_atomic(path, |tmp| {
        let file = std::fs::File::create(tmp).with_context(|| format!("cannot create {}", path.display()))?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut writer = enc.write_header().with_context(|| format!("cannot write {}", path.display()))?;
        writer.write_image_data(rgb).with_context(|| format!("cannot write {}", path.display()))?;
        writer.finish().with_context(|| format!("cannot write {}", path.display()))?;
        Ok(())
    })
}

/// The marker in the names of the temporary files [`write_atomic`] writes.
pub const TEMP_MARKER: &str = ".ashlight-tmp-";

/// The temporary file beside `path` that [`write_atomic`] writes first: `.NAME.ashlight-tmp-PID-N.EXT`
/// in the same folder (hidden, and keeping the extension for writers that choose their format by it).
fn temp_path(path: &Path) -> std::path::PathBuf {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    path.with_file_name(format!(".{stem}{TEMP_MARKER}{}-{n}{ext}", std::process::id()))
}

/// Create the folder `path` will be written into (if it has one), with an error naming the folder.
pub fn create_parent_dir(path: &Path) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        // The first ancestor that exists must be a folder ("File exists" would not say which).
        if let Some(blocker) = dir.ancestors().find(|a| a.exists()).filter(|a| !a.is_dir()) {
            bail!("cannot create the folder {}: {} is a file, not a folder", dir.display(), blocker.display());
        }
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create the folder {}", dir.display()))?;
    }
    Ok(())
}

/// Write `path` atomically: `write` fills a temporary file in the same folder (see [`temp_path`]),
/// which is flushed to disk and renamed over `path`. A crash or kill during the write leaves at worst
/// a stray temporary file, never a truncated `path`, and an earlier `path` stays as it was until the
/// new one is complete. On error the temporary file is removed and `path` is untouched.
pub fn write_atomic(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    create_parent_dir(path).with_context(|| format!("cannot write {}", path.display()))?;
    let tmp = temp_path(path);
    let result = write(&tmp).and_then(|()| {
        // Data on disk before the rename makes it visible (a crash after the rename must not expose an
        // empty file on filesystems that reorder the two).
        std::fs::File::open(&tmp)
            .and_then(|f| f.sync_all())
            .with_context(|| format!("cannot flush {}", tmp.display()))?;
        std::fs::rename(&tmp, path)
            .with_context(|| format!("cannot move {} into place as {}", tmp.display(), path.display()))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// [`write_atomic`] for bytes already in memory.
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic(path, |tmp| std::fs::write(tmp, bytes).with_context(|| format!("cannot write {}", path.display())))
}

/// Record values are one whitespace-free token: '%', whitespace and control characters are
/// percent-encoded.
fn encode_field(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c == '%' || c.is_whitespace() || c.is_control() {
            let mut buf = [0u8; 4];
            for b in c.encode_utf8(&mut buf).bytes() {
                out += &format!("%{b:02X}");
            }
        } else {
            out.push(c);
        }
    }
    out
}

fn decode_field(s: &str) -> String {
    String::from_utf8_lossy(&urlencoding::decode_binary(s.as_bytes())).into_owned()
}

/// Auxiliary layers of a render (`--aov`), each per pixel, row 0 at the top.
#[derive(Clone, Debug)]
pub struct AovImages {
    /// Radiance by number of bounces: 0 (emitters seen directly), 1 (direct light), 2, 3, 4 or more.
    /// Their sum is the beauty image (the same samples, summed in a different order).
    pub bounce: Vec<Vec<[f32; 3]>>,
    /// First-hit albedo, averaged over the samples whose camera ray hit (0 where none did).
    pub albedo: Vec<[f32; 3]>,
    /// First-hit shading normal (world space), averaged and renormalised.
    pub normal: Vec<[f32; 3]>,
    /// First-hit distance along the camera ray, averaged over hits (0 where no sample hit).
    pub depth: Vec<f32>,
    /// Variance of the per-pixel mean, from the per-sample second moments: s^2 / n with
    /// s^2 = (sum x^2 - n mean^2) / (n - 1); 0 with fewer than 2 samples.
    pub variance: Vec<[f32; 3]>,
}

impl AovImages {
    pub const BOUNCE_LAYERS: [&'static str; 5] = ["bounce0", "bounce1", "bounce2", "bounce3", "bounce4+"];

    /// From the device's running sums (crate::gpu_types::AOV_* layout) over `n` samples per pixel.
    pub fn from_sums(raw: &[[f32; 4]], beauty: &Image, n: u32) -> AovImages {
        use crate::gpu_types::{AOV_ALBEDO, AOV_BOUNCE_BINS, AOV_NORMAL, AOV_SECOND_MOMENT, AOV_STRIDE};
        let pixels = beauty.pixels.len();
        let nf = n.max(1) as f64;
        let mut out = AovImages {
            bounce: (0..AOV_BOUNCE_BINS).map(|_| Vec::with_capacity(pixels)).collect(),
            albedo: Vec::with_capacity(pixels),
            normal: Vec::with_capacity(pixels),
            depth: Vec::with_capacity(pixels),
            variance: Vec::with_capacity(pixels),
        };
        for p in 0..pixels {
            let v = &raw[p * AOV_STRIDE..(p + 1) * AOV_STRIDE];
            for (k, layer) in out.bounce.iter_mut().enumerate() {
                layer.push([0, 1, 2].map(|c| (v[k][c] as f64 / nf) as f32));
            }
            let hits = v[AOV_NORMAL][3] as f64;
            let inv_hits = if hits > 0.0 { 1.0 / hits } else { 0.0 };
            out.albedo.push([0, 1, 2].map(|c| (v[AOV_ALBEDO][c] as f64 * inv_hits) as f32));
            out.depth.push((v[AOV_ALBEDO][3] as f64 * inv_hits) as f32);
            let nrm = glam::Vec3::new(v[AOV_NORMAL][0], v[AOV_NORMAL][1], v[AOV_NORMAL][2]).normalize_or_zero();
            out.normal.push(nrm.to_array());
            out.variance.push([0, 1, 2].map(|c| {
                if n < 2 {
                    return 0.0;
                }
                let mean = beauty.pixels[p][c] as f64;
                let s2 = ((v[AOV_SECOND_MOMENT][c] as f64 - nf * mean * mean) / (nf - 1.0)).max(0.0);
                (s2 / nf) as f32
            }));
        }
        out
    }

    /// The layers as EXR channels: bounceK.{R,G,B}, albedo.{R,G,B}, normal.{X,Y,Z}, depth.Z,
    /// variance.{R,G,B}.
    pub fn channels(&self) -> Vec<(String, Vec<f32>)> {
        let mut out = Vec::new();
        let mut rgb = |name: &str, names: [&str; 3], v: &[[f32; 3]]| {
            for (c, suffix) in names.iter().enumerate() {
                out.push((format!("{name}.{suffix}"), v.iter().map(|p| p[c]).collect()));
            }
        };
        for (name, layer) in Self::BOUNCE_LAYERS.iter().zip(&self.bounce) {
            rgb(name, ["R", "G", "B"], layer);
        }
        rgb("albedo", ["R", "G", "B"], &self.albedo);
        rgb("normal", ["X", "Y", "Z"], &self.normal);
        rgb("variance", ["R", "G", "B"], &self.variance);
        out.push(("depth.Z".to_string(), self.depth.clone()));
        out
    }
}

/// The sRGB transfer function (IEC 61966-2-1), input clamped to [0, 1]; NaN maps to 0.
pub fn linear_to_srgb(x: f32) -> f32 {
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
    if x <= 0.0031308 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// Combine shards rendered from disjoint sample ranges of the same scene: the mean weighted by spp.
pub fn merge(shards: &[(String, Image)]) -> Result<Image> {
    let Some((first_name, first)) = shards.first() else { bail!("merge needs at least one input") };
    let mut total = 0u64;
    let mut acc = vec![[0f64; 3]; first.pixels.len()];
    let mut ranges: Vec<(u64, u64, &str)> = Vec::new();
    for (name, img) in shards {
        if (img.width, img.height) != (first.width, first.height) {
            bail!("{name} is {}x{} but {first_name} is {}x{}", img.width, img.height, first.width, first.height);
        }
        if img.seed != first.seed {
            let show = |s: Option<u32>| s.map(|s| s.to_string()).unwrap_or_else(|| "none recorded".into());
            bail!(
                "{name} has seed {} but {first_name} has seed {}: shards of one render share the seed",
                show(img.seed),
                show(first.seed)
            );
        }
        for (what, mine, theirs) in
            [("scene", &img.scene, &first.scene), ("estimator settings", &img.estimator, &first.estimator)]
        {
            let same = match (mine, theirs) {
                // The scene record ends in the content hash; the file name may differ between machines.
                (Some(a), Some(b)) if what == "scene" => a.rsplit(':').next() == b.rsplit(':').next(),
                (a, b) => a == b,
            };
            if !same {
                let show = |r: &Option<String>| r.clone().unwrap_or_else(|| "none recorded".into());
                bail!(
                    "{name} was rendered with {what} {} but {first_name} with {}: shards of one render share the scene and the settings",
                    show(mine),
                    show(theirs)
                );
            }
        }
        let spp = img
            .spp
            .ok_or_else(|| anyhow!("{name} has no spp in its {ATTR_RENDER} attribute: not an ashlight render"))?;
        let off = img.spp_offset.unwrap_or(0);
        for &(o, s, other) in &ranges {
            if off < o + s && o < off + spp {
                bail!("{name} (samples {off}..{}) overlaps {other} (samples {o}..{}): the merge would count samples twice", off + spp, o + s);
            }
        }
        ranges.push((off, spp, name));
        total += spp;
        for (a, p) in acc.iter_mut().zip(&img.pixels) {
            for c in 0..3 {
                a[c] += p[c] as f64 * spp as f64;
            }
        }
    }
    let pixels = acc.iter().map(|a| a.map(|x| (x / total as f64) as f32)).collect();
    let offset = ranges.iter().map(|r| r.0).min();
    Ok(Image {
        width: first.width,
        height: first.height,
        pixels,
        spp: Some(total),
        spp_offset: offset,
        seed: first.seed,
        scene: first.scene.clone(),
        estimator: first.estimator.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_endpoints() {
        assert_eq!(linear_to_srgb(0.0), 0.0);
        assert!((linear_to_srgb(1.0) - 1.0).abs() < 1e-6);
        assert_eq!(linear_to_srgb(f32::NAN), 0.0);
        assert!((linear_to_srgb(0.5) - 0.735357).abs() < 1e-4);
    }

    #[test]
    fn merge_rejects_overlap() {
        let img = |off| Image {
            width: 1,
            height: 1,
            pixels: vec![[1.0; 3]],
            spp: Some(4),
            spp_offset: Some(off),
            seed: Some(0),
            scene: Some("a.gltf:0123".into()),
            estimator: Some("maxDepth=8".into()),
        };
        assert!(merge(&[("a".into(), img(0)), ("b".into(), img(2))]).is_err());
        let m = merge(&[("a".into(), img(0)), ("b".into(), img(4))]).unwrap();
        assert_eq!(m.spp, Some(8));
        // The same scene content under another file name merges; another scene or estimator does not.
        let renamed = Image { scene: Some("b.glb:0123".into()), ..img(4) };
        assert!(merge(&[("a".into(), img(0)), ("b".into(), renamed)]).is_ok());
        let other = Image { scene: Some("a.gltf:4567".into()), ..img(4) };
        let e = merge(&[("a".into(), img(0)), ("b".into(), other)]).unwrap_err().to_string();
        assert!(e.contains("scene") && e.contains("a.gltf:4567"), "{e}");
        let deeper = Image { estimator: Some("maxDepth=3".into()), ..img(4) };
        let e = merge(&[("a".into(), img(0)), ("b".into(), deeper)]).unwrap_err().to_string();
        assert!(e.contains("estimator settings") && e.contains("maxDepth=3"), "{e}");
    }

    #[test]
    fn record_fields_round_trip_through_the_encoding() {
        for s in ["plain", "with space", "100%", "tab\there", "ünï cödé %41"] {
            let e = encode_field(s);
            assert!(!e.contains(char::is_whitespace), "{e}");
            assert_eq!(decode_field(&e), s);
        }
    }

    #[test]
    fn atomic_write_keeps_the_old_file_on_error_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("ashlight-atomic-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("file.csv");
        write_file_atomic(&path, b"good").unwrap();
        // A writer that fails half way: the old file stays, the partial temporary is removed.
        let r = write_atomic(&path, |tmp| {
            std::fs::write(tmp, b"trunc").unwrap();
            bail!("disk full")
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"good");
        write_file_atomic(&path, b"better").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"better");
        let names: Vec<String> =
            std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        assert_eq!(names, vec!["file.csv".to_string()]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
