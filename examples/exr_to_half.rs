//! Converts an RGB EXR (e.g. a float32 Mitsuba reference) to a compact half-float EXR with lossless
//! ZIP compression, and prints what the conversion cost: the worst relative rounding over all
//! pixel-channels and the change of each channel's image mean.
//!
//! `cargo run --release --example exr_to_half -- IN.exr OUT.exr`
//! (assets/cornell/make_reference.sh runs it on the Mitsuba reference.)

use std::path::PathBuf;

use anyhow::{bail, Result};
use ashlight::output::Image;
use exr::prelude::{f16, Compression, Encoding, LayerAttributes, SpecificChannels, WritableImage};

fn main() -> Result<()> {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let [input, output] = args.as_slice() else { bail!("usage: exr_to_half IN.exr OUT.exr") };
    let img = Image::read_exr(input)?;
    let (w, h) = (img.width as usize, img.height as usize);
    let half: Vec<[f16; 3]> = img.pixels.iter().map(|p| p.map(f16::from_f32)).collect();

    let (mut worst, mut sum_in, mut sum_out) = (0f64, [0f64; 3], [0f64; 3]);
    for (a, b) in img.pixels.iter().zip(&half) {
        for c in 0..3 {
            let (x, y) = (a[c] as f64, b[c].to_f64());
            if !y.is_finite() {
                bail!("{}: {x} does not fit a half float", input.display());
            }
            if x != 0.0 {
                worst = worst.max((x - y).abs() / x.abs());
            }
            sum_in[c] += x;
            sum_out[c] += y;
        }
    }
    let channels = SpecificChannels::rgb(|p: exr::prelude::Vec2<usize>| {
        let v = half[p.y() * w + p.x()];
        (v[0], v[1], v[2])
    });
    let encoding = Encoding { compression: Compression::ZIP16, ..Encoding::SMALL_LOSSLESS };
    let layer = exr::prelude::Layer::new((w, h), LayerAttributes::default(), encoding, channels);
    exr::prelude::Image::from_layer(layer).write().to_file(output)?;
    let bytes = std::fs::metadata(output)?.len();
    println!(
        "{} -> {}: {w}x{h} half float, ZIP, {bytes} bytes; worst relative rounding {worst:.3e}; image mean change {:+.2e} {:+.2e} {:+.2e} (relative)",
        input.display(),
        output.display(),
        sum_out[0] / sum_in[0] - 1.0,
        sum_out[1] / sum_in[1] - 1.0,
        sum_out[2] / sum_in[2] - 1.0
    );
    Ok(())
}
