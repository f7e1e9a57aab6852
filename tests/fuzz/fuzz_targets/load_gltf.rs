//! Any bytes, as a .gltf or .glb file, through the scene loader in-process. A finding is a panic that
//! escapes the loader, an abort, a hang (libFuzzer's -timeout) or a run past -rss_limit_mb, or an error
//! that does not name the file. Panics the loader itself catches (inside the gltf crates) become
//! errors, as they do for users, and are not findings.
#![no_main]

use ashlight::scene::{load_gltf_bytes, LoadOptions};
use libfuzzer_sys::fuzz_target;

const NAME: &str = "fuzzed-input.glb";

fuzz_target!(|data: &[u8]| {
    if let Err(e) = load_gltf_bytes(data, NAME, None, &LoadOptions::default()) {
        let msg = format!("{e:#}");
        assert!(msg.contains(NAME), "the error does not name the file: {msg}");
    }
});
