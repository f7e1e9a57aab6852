//! Buffers and external files: the glTF buffers read one at a time (so an error names the buffer),
//! external uris resolved and read as regular files only.

use std::path::Path;

use anyhow::{anyhow, bail, Result};

/// The file an external uri names, as the gltf crate resolves it ("file:" or a relative,
/// percent-encoded path joined to the scene's folder); other schemes are refused.
pub(super) fn external_path(base: &Path, uri: &str) -> Result<std::path::PathBuf> {
    if let Some(rest) = uri.strip_prefix("file://").or_else(|| uri.strip_prefix("file:")) {
        return Ok(std::path::PathBuf::from(rest));
    }
    if uri.contains(':') {
        bail!("the uri '{uri}' has a scheme ashlight cannot read (only data:, file: and relative paths)");
    }
    let decoded = String::from_utf8(urlencoding::decode_binary(uri.as_bytes()).into_owned())
        .map_err(|_| anyhow!("the uri '{uri}' is not UTF-8 after decoding"))?;
    Ok(base.join(decoded))
}

/// Read a regular file (refusing devices, FIFOs and folders, which could be endless or block), at
/// most `limit` bytes of it.
pub(super) fn read_regular_file(path: &Path, limit: Option<u64>) -> Result<Vec<u8>> {
    use std::io::Read as _;
    let meta = std::fs::metadata(path).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    if !meta.is_file() {
        bail!("{} is not a regular file", path.display());
    }
    let file = std::fs::File::open(path).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let limit = limit.unwrap_or(u64::MAX).min(meta.len());
    let mut bytes = Vec::with_capacity(limit.min(1 << 30) as usize);
    file.take(limit).read_to_end(&mut bytes).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    Ok(bytes)
}

/// gltf::import_buffers, one buffer at a time, so the error says which buffer (and file) failed.
pub(super) fn load_buffers(name: &str, gltf: &gltf::Gltf, base_dir: Option<&Path>) -> Result<Vec<gltf::buffer::Data>> {
    let doc = &gltf.document;
    let mut blob = gltf.blob.clone();
    let mut buffers = Vec::new();
    for b in doc.buffers() {
        let what = match b.source() {
            gltf::buffer::Source::Bin => format!("buffer {} (the GLB BIN chunk)", b.index()),
            gltf::buffer::Source::Uri(u) if u.starts_with("data:") => {
                format!("buffer {} (embedded data URI)", b.index())
            }
            gltf::buffer::Source::Uri(u) => format!("buffer {} '{u}'", b.index()),
        };
        let data = match (b.source(), base_dir) {
            // An external file is read by us: only a regular file, and only its first byteLength
            // bytes (a uri naming /dev/zero, a FIFO or a huge file must not exhaust memory or hang).
            (gltf::buffer::Source::Uri(u), Some(base)) if !u.starts_with("data:") => {
                let path = external_path(base, u).map_err(|e| anyhow!("{name}: cannot load {what}: {e}"))?;
                let mut bytes = read_regular_file(&path, Some(b.length() as u64))
                    .map_err(|e| anyhow!("{name}: cannot load {what}: {e}"))?;
                while !bytes.len().is_multiple_of(4) {
                    bytes.push(0);
                }
                gltf::buffer::Data(bytes)
            }
            _ => gltf::buffer::Data::from_source_and_blob(b.source(), base_dir, &mut blob)
                .map_err(|e| anyhow!("{name}: cannot load {what}: {e}"))?,
        };
        if data.len() < b.length() {
            bail!(
                "{name}: {what} has {} bytes but its byteLength is {} (truncated or corrupt buffer)",
                data.len(),
                b.length()
            );
        }
        buffers.push(data);
    }
    Ok(buffers)
}
