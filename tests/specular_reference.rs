//! Mirrors and glass against Mitsuba 3 (assets/specular: a Cornell box with a perfect mirror box and a
//! solid glass sphere, each alone and together, and the pair at path lengths 2, 3 and 4 segments):
//! image mean within 5 standard errors of the reference per channel (ours from the variance layer,
//! the reference's from its _var.exr), no non-finite sample, no ray cut by a loop cap. See
//! tests/common/manifest.rs and assets/specular/README.md.

mod common;

use std::path::PathBuf;

fn check(key: &str, spp: u32) {
    let dir: PathBuf = common::repo_root().join("assets/specular");
    common::manifest::check(&dir, key, spp);
}

#[test]
fn mirror_box() {
    check("cornell_mirror", 256);
}

#[test]
fn glass_sphere() {
    check("cornell_glass", 512);
}

#[test]
fn mirror_and_glass() {
    check("cornell_mirror_glass", 512);
}

#[test]
fn mirror_and_glass_at_path_lengths_2_3_4() {
    for d in ["cornell_mirror_glass_d2", "cornell_mirror_glass_d3", "cornell_mirror_glass_d4"] {
        check(d, 256);
    }
}
