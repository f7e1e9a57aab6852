//! Output: linear float32 RGB EXR (with spp, sample offset and seed as header attributes), an sRGB
//! PNG preview, and merging of sample-range shards weighted by their spp.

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
}

const ATTR_SPP: &str = "ashlight.spp";
const ATTR_SPP_OFFSET: &str = "ashlight.sppOffset";
const ATTR_SEED: &str = "ashlight.seed";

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
        use exr::prelude::{AttributeValue, SpecificChannels, Text, Vec2, WritableImage};
        let w = self.width as usize;
        let pixels = &self.pixels;
        let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
            let p = pixels[pos.y() * w + pos.x()];
            (p[0], p[1], p[2])
        });
        let mut image = exr::prelude::Image::from_channels(
            (self.width as usize, self.height as usize),
            channels,
        );
        let other = &mut image.attributes.other;
        if let Some(spp) = self.spp {
            other.insert(
                Text::from(ATTR_SPP),
                AttributeValue::Text(Text::from(spp.to_string().as_str())),
            );
        }
        if let Some(off) = self.spp_offset {
            other.insert(
                Text::from(ATTR_SPP_OFFSET),
                AttributeValue::Text(Text::from(off.to_string().as_str())),
            );
        }
        if let Some(seed) = self.seed {
            other.insert(
                Text::from(ATTR_SEED),
                AttributeValue::Text(Text::from(seed.to_string().as_str())),
            );
        }
        image.layer_data.attributes.software_name =
            Some(Text::from(concat!("ashlight ", env!("CARGO_PKG_VERSION"))));
        if let Some(dir) = path.parent() {
            if !dir.as_os_str().is_empty() {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("cannot create the folder {}", dir.display()))?;
            }
        }
        image
            .write()
            .to_file(path)
            .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))
    }

    /// Read the R, G, B channels of the first layer, and ashlight's attributes when present.
    pub fn read_exr(path: &Path) -> Result<Image> {
        use exr::prelude::{
            read, AttributeValue, ReadChannels, ReadLayers, ReadSpecificChannel, Text, Vec2,
        };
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
                |(w, px): &mut (usize, Vec<[f32; 3]>),
                 pos: Vec2<usize>,
                 (r, g, b): (f32, f32, f32)| {
                    px[pos.y() * *w + pos.x()] = [r, g, b];
                },
            )
            .first_valid_layer()
            .all_attributes()
            .from_file(path)
            .map_err(|e| anyhow!("{name}: cannot read as an RGB EXR image: {e}"))?;
        let size = image.layer_data.size;
        let parse = |key: &str| -> Result<Option<u64>> {
            let v = image
                .attributes
                .other
                .get(&Text::from(key))
                .or_else(|| image.layer_data.attributes.other.get(&Text::from(key)));
            match v {
                Some(AttributeValue::Text(t)) => {
                    Ok(Some(t.to_string().parse::<u64>().map_err(|_| {
                        anyhow!("{name}: attribute {key} = {t} is not an integer")
                    })?))
                }
                Some(_) => bail!("{name}: attribute {key} has an unexpected type"),
                None => Ok(None),
            }
        };
        let spp = parse(ATTR_SPP)?;
        let spp_offset = parse(ATTR_SPP_OFFSET)?;
        let seed = parse(ATTR_SEED)?.map(|s| s as u32);
        Ok(Image {
            width: size.x() as u32,
            height: size.y() as u32,
            pixels: image.layer_data.channel_data.pixels.1,
            spp,
            spp_offset,
            seed,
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
        let file = std::fs::File::create(path)
            .with_context(|| format!("cannot create {}", path.display()))?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut writer = enc
            .write_header()
            .with_context(|| format!("cannot write {}", path.display()))?;
        writer
            .write_image_data(&bytes)
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(())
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
    let Some((first_name, first)) = shards.first() else {
        bail!("merge needs at least one input")
    };
    let mut total = 0u64;
    let mut acc = vec![[0f64; 3]; first.pixels.len()];
    let mut ranges: Vec<(u64, u64, &str)> = Vec::new();
    for (name, img) in shards {
        if (img.width, img.height) != (first.width, first.height) {
            bail!(
                "{name} is {}x{} but {first_name} is {}x{}",
                img.width,
                img.height,
                first.width,
                first.height
            );
        }
        if img.seed != first.seed {
            bail!("{name} has seed {:?} but {first_name} has {:?}: shards of one render share the seed", img.seed, first.seed);
        }
        let spp = img
            .spp
            .ok_or_else(|| anyhow!("{name} has no {ATTR_SPP} attribute: not an ashlight render"))?;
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
    let pixels = acc
        .iter()
        .map(|a| a.map(|x| (x / total as f64) as f32))
        .collect();
    let offset = ranges.iter().map(|r| r.0).min();
    Ok(Image {
        width: first.width,
        height: first.height,
        pixels,
        spp: Some(total),
        spp_offset: offset,
        seed: first.seed,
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
        };
        assert!(merge(&[("a".into(), img(0)), ("b".into(), img(2))]).is_err());
        let m = merge(&[("a".into(), img(0)), ("b".into(), img(4))]).unwrap();
        assert_eq!(m.spp, Some(8));
    }
}
