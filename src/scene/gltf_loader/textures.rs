//! Textures: each glTF texture's image decoded once per colour space it is used in, with its sampler.

use std::path::Path;

use anyhow::{anyhow, bail, Result};

use super::buffers::external_path;
use crate::scene::Texture;

/// The decoded textures, each glTF texture decoded once per colour space it is used in.
#[derive(Default)]
pub(super) struct TextureCache {
    pub(super) textures: Vec<Texture>,
    index_of: std::collections::HashMap<(usize, bool), u32>,
}

impl TextureCache {
    /// The index of `texture` decoded as sRGB or linear data, decoding it on first use.
    pub(super) fn index(
        &mut self,
        name: &str,
        base_dir: Option<&Path>,
        buffers: &[gltf::buffer::Data],
        texture: &gltf::Texture,
        srgb: bool,
    ) -> Result<u32> {
        let key = (texture.index(), srgb);
        if let Some(&i) = self.index_of.get(&key) {
            return Ok(i);
        }
        self.textures.push(load_texture(name, base_dir, buffers, texture, srgb)?);
        let i = self.textures.len() as u32 - 1;
        self.index_of.insert(key, i);
        Ok(i)
    }
}

/// Decode a glTF texture's image to 8-bit RGBA, with its sampler's wrap modes and filter.
fn load_texture(
    name: &str,
    base_dir: Option<&Path>,
    buffers: &[gltf::buffer::Data],
    texture: &gltf::Texture,
    srgb: bool,
) -> Result<Texture> {
    use gltf::image::Format;
    let image = texture.source();
    let label = image
        .name()
        .map(|n| format!("image {} '{n}'", image.index()))
        .unwrap_or_else(|| format!("image {}", image.index()));
    // External images: only regular files (a uri naming /dev/zero or a FIFO must not exhaust memory
    // or hang); the gltf crate then reads and decodes the file.
    if let (gltf::image::Source::Uri { uri, .. }, Some(base)) = (image.source(), base_dir) {
        if !uri.starts_with("data:") {
            let path = external_path(base, uri).map_err(|e| anyhow!("{name}: cannot load {label}: {e}"))?;
            let meta = std::fs::metadata(&path)
                .map_err(|e| anyhow!("{name}: cannot load {label}: {}: {e}", path.display()))?;
            if !meta.is_file() {
                bail!("{name}: cannot load {label}: {} is not a regular file", path.display());
            }
        }
    }
    let data = gltf::image::Data::from_source(image.source(), base_dir, buffers)
        .map_err(|e| anyhow!("{name}: cannot decode {label}: {e}"))?;
    let (w, h) = (data.width, data.height);
    let n = w as usize * h as usize;
    let px = &data.pixels;
    let get = |i: usize, c: usize, channels: usize, bytes: usize| -> u8 {
        if c >= channels {
            return if c == 3 { 255 } else { 0 };
        }
        let k = (i * channels + c) * bytes;
        match bytes {
            1 => px[k],
            2 => px[k + 1], // little-endian 16-bit: the high byte
            _ => {
                let f = f32::from_le_bytes([px[k], px[k + 1], px[k + 2], px[k + 3]]);
                (f.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
            }
        }
    };
    let (channels, bytes) = match data.format {
        Format::R8 => (1, 1),
        Format::R8G8 => (2, 1),
        Format::R8G8B8 => (3, 1),
        Format::R8G8B8A8 => (4, 1),
        Format::R16 => (1, 2),
        Format::R16G16 => (2, 2),
        Format::R16G16B16 => (3, 2),
        Format::R16G16B16A16 => (4, 2),
        Format::R32G32B32FLOAT => (3, 4),
        Format::R32G32B32A32FLOAT => (4, 4),
    };
    if px.len() < n * channels * bytes {
        bail!("{name}: {label} holds fewer pixels than its size {w}x{h}");
    }
    let texels = (0..n)
        .map(|i| {
            if channels == 1 {
                let g = get(i, 0, 1, bytes);
                [g, g, g, 255]
            } else {
                [
                    get(i, 0, channels, bytes),
                    get(i, 1, channels, bytes),
                    get(i, 2, channels, bytes),
                    get(i, 3, channels, bytes),
                ]
            }
        })
        .collect();
    let sampler = texture.sampler();
    let wrap = |m: gltf::texture::WrappingMode| match m {
        gltf::texture::WrappingMode::Repeat => 0,
        gltf::texture::WrappingMode::ClampToEdge => 1,
        gltf::texture::WrappingMode::MirroredRepeat => 2,
    };
    Ok(Texture {
        name: label,
        width: w,
        height: h,
        texels,
        srgb,
        wrap: [wrap(sampler.wrap_s()), wrap(sampler.wrap_t())],
        nearest: sampler.mag_filter() == Some(gltf::texture::MagFilter::Nearest),
    })
}
