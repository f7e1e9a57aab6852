//! Shared helpers for the integration tests: a validated Vulkan context, image metrics, shared paths.
#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::Arc;

use ashlight::output::Image;
use ashlight::vk::{Context, ContextDesc};

/// A context on the default device (lavapipe here) with the validation layer on.
pub fn validated_context() -> Arc<Context> {
    Context::new(&ContextDesc { validation: true, device: None }).expect("a Vulkan device with validation layers")
}

/// Fail the test if the validation layer said anything.
pub fn assert_no_validation_messages(ctx: &Context) {
    let m = ctx.validation_messages();
    assert!(m.is_empty(), "{} validation messages:\n{}", m.len(), m.join("\n"));
}

pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The read-only shared material beside the repository.
pub fn shared() -> PathBuf {
    repo_root().join("..").join("shared")
}

/// relMSE as the reference's README defines it: mean over pixels and channels of
/// (x - ref)^2 / (ref^2 + 0.01).
pub fn rel_mse(test: &Image, reference: &Image) -> f64 {
    assert_eq!((test.width, test.height), (reference.width, reference.height));
    let mut sum = 0.0;
    for (a, b) in test.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            let (x, r) = (a[c] as f64, b[c] as f64);
            sum += (x - r).powi(2) / (r * r + 0.01);
        }
    }
    sum / (3.0 * test.pixels.len() as f64)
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

pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ashlight-test-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}
