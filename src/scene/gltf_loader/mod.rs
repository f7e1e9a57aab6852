//! glTF 2.0 → [`Scene`]: the default scene's node hierarchy flattened to world-space triangles.
//!
//! Every problem is reported as an error naming the file and what is wrong (mesh, primitive, accessor,
//! vertex), never a panic. Features the renderer does not support yet are listed as one warning line
//! each (never silently ignored); features that cannot be rendered at all (non-triangle primitives,
//! required extensions we do not know) are errors.

//!
//! One file per concept: [`buffers`] (buffers and external files), [`materials`], [`textures`],
//! [`meshes`] (primitives to triangles), [`cameras`], [`lights`], and [`nodes`] (the hierarchy walk
//! that hands each node to the collectors). [`load_inner`] only orchestrates them.

mod buffers;
mod cameras;
mod density;
mod lights;
mod materials;
mod meshes;
mod nodes;
mod textures;

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{anyhow, bail, Result};

use super::{Material, Scene};

pub use meshes::MAX_TRIANGLES;

#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// `--camera N`: the N-th perspective camera in depth-first node order.
    pub camera: Option<usize>,
}

/// Extensions whose required use we can honour (the scene renders correctly or with a warning).
/// Extensions rendered as specified, or metadata that changes nothing in the image.
const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
    "KHR_materials_transmission",
    "KHR_materials_volume",
    "KHR_materials_volume_scatter",
    "KHR_materials_specular",
    "KHR_xmp",
    "KHR_xmp_json_ld",
];

/// Extensions whose use is warned about per material or node below (so no extension-level line).
const WARNED_IN_DETAIL: &[&str] = &["KHR_materials_unlit", "KHR_texture_transform"];

/// Extensions ignored with the extension-level warning ("not supported yet"): a scene that requires
/// them still loads, rendered without their effect.
const RENDERED_WITHOUT: &[&str] = &[
    "KHR_materials_clearcoat",
    "KHR_materials_sheen",
    "KHR_materials_iridescence",
    "KHR_materials_anisotropy",
    "KHR_materials_dispersion",
];

/// Whether a scene that requires `ext` can be loaded (every list above).
fn is_known_extension(ext: &str) -> bool {
    [SUPPORTED_EXTENSIONS, WARNED_IN_DETAIL, RENDERED_WITHOUT].iter().any(|list| list.contains(&ext))
}

pub fn load_gltf(path: &Path, opts: &LoadOptions) -> Result<Scene> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| anyhow!("{name}: cannot read the scene file: {e}"))?;
    load_gltf_bytes(&bytes, &name, path.parent(), opts)
}

/// Load from memory. `base_dir` resolves external buffers (None: only embedded/GLB buffers).
pub fn load_gltf_bytes(bytes: &[u8], name: &str, base_dir: Option<&Path>, opts: &LoadOptions) -> Result<Scene> {
    // The gltf crate indexes slices in a few places a hostile file can reach; the explicit checks below
    // should make that impossible, and this turns any case they miss into an error, not a crash. The
    // panic's own message would still print through the panic hook: it is silenced for this call.
    let result = quiet_panics(|| load_inner(bytes, name, base_dir, opts));
    match result {
        Ok(r) => r,
        Err(msg) => {
            bail!("{name}: the glTF file is malformed (the loader hit an internal inconsistency: {msg})")
        }
    }
}

thread_local! {
    /// Set while this thread runs [`quiet_panics`]: the panic hook then prints nothing.
    static QUIET_PANICS: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    /// Where the last quiet panic happened ("gltf-json-1.4.1/src/mesh.rs:151:43").
    static QUIET_PANIC_AT: std::cell::RefCell<String> = const { std::cell::RefCell::new(String::new()) };
}

/// Run `f`, catching a panic as `Err(its message)` without printing it. `std::panic::set_hook` is
/// process-wide, so the hook is installed once and wraps whichever hook was there before: it stays
/// silent only on a thread inside this function (a thread-local flag) and hands every other panic, on
/// any thread, to the previous hook unchanged. `ASHLIGHT_DEBUG_LOADER_PANICS=1` prints them anyway (with
/// `RUST_BACKTRACE=1`, where in the gltf crate they happen).
pub fn quiet_panics<T>(f: impl FnOnce() -> T) -> std::result::Result<T, String> {
    static INSTALL: std::sync::Once = std::sync::Once::new();
    INSTALL.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let quiet = QUIET_PANICS.with(|q| q.get());
            if quiet {
                // The source path from the crate's folder on ("gltf-json-1.4.1/src/..." or "src/...").
                let at = info
                    .location()
                    .map(|l| {
                        let file = l.file();
                        let short =
                            file.rsplit_once("/registry/src/").map(|(_, r)| r.split_once('/').map_or(r, |(_, c)| c));
                        format!("{}:{}:{}", short.unwrap_or(file), l.line(), l.column())
                    })
                    .unwrap_or_default();
                QUIET_PANIC_AT.with(|a| *a.borrow_mut() = at);
            }
            if !quiet || std::env::var_os("ASHLIGHT_DEBUG_LOADER_PANICS").is_some() {
                previous(info);
            }
        }));
    });
    struct Restore(bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            QUIET_PANICS.with(|q| q.set(self.0));
        }
    }
    let _restore = Restore(QUIET_PANICS.with(|q| q.replace(true)));
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|payload| {
        let msg = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic without a message".to_string());
        let at = QUIET_PANIC_AT.with(|a| std::mem::take(&mut *a.borrow_mut()));
        if at.is_empty() {
            msg
        } else {
            format!("{msg}, at {at}")
        }
    })
}

/// Collects one warning line per unsupported feature, with the places it was seen.
#[derive(Default)]
struct Warnings {
    by_feature: BTreeMap<String, Vec<String>>,
}

impl Warnings {
    fn add(&mut self, feature: &str, place: impl Into<String>) {
        let places = self.by_feature.entry(feature.to_string()).or_default();
        let p = place.into();
        if !places.contains(&p) {
            places.push(p);
        }
    }
    fn lines(self, name: &str) -> Vec<String> {
        self.by_feature
            .into_iter()
            .map(|(feature, places)| {
                let shown: Vec<_> = places.iter().take(4).cloned().collect();
                let more = if places.len() > 4 { format!(" and {} more", places.len() - 4) } else { String::new() };
                format!("{name}: {feature} (in {}{more})", shown.join(", "))
            })
            .collect()
    }
}

/// Parse the JSON (and GLB container) and refuse what the rest cannot read: images without a
/// source, required extensions we do not know.
fn parse(bytes: &[u8], name: &str) -> Result<gltf::Gltf> {
    let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| {
        // The gltf crate says "could not completely read the object" for a cut-off GLB; say so.
        let declared = bytes.get(8..12).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
        match declared {
            Some(n) if bytes.starts_with(b"glTF") && n > bytes.len() => anyhow!(
                "{name}: not a valid glTF 2.0 file: the GLB is truncated (its header declares {n} bytes, the file has {}): {e}",
                bytes.len()
            ),
            _ => anyhow!("{name}: not a valid glTF 2.0 file: {e}"),
        }
    })?;
    let doc = &gltf.document;
    // gltf::Image::source unwraps these (the spec requires them); say so instead.
    for (i, image) in doc.as_json().images.iter().enumerate() {
        match (&image.buffer_view, &image.uri, &image.mime_type) {
            (Some(_), _, None) => bail!("{name}: image {i} is in a buffer view but has no mimeType"),
            (None, None, _) => bail!("{name}: image {i} has neither a uri nor a buffer view"),
            _ => {}
        }
    }
    for ext in doc.extensions_required() {
        if !is_known_extension(ext) {
            bail!("{name}: requires the glTF extension {ext}, which ashlight does not support");
        }
    }
    Ok(gltf)
}

/// Document-level warnings: extensions used but not supported, skins, animations.
fn document_warnings(doc: &gltf::Document, warnings: &mut Warnings) {
    for ext in doc.extensions_used() {
        if !SUPPORTED_EXTENSIONS.contains(&ext) && !WARNED_IN_DETAIL.contains(&ext) {
            warnings.add(&format!("extension {ext} is not supported yet and is ignored"), "extensionsUsed");
        }
    }
    if doc.skins().next().is_some() {
        warnings.add("skins are not supported: meshes are rendered in their bind pose", "skins");
    }
    if doc.animations().next().is_some() {
        warnings.add("animations are ignored: the scene is rendered at rest", "animations");
    }
}

fn load_inner(bytes: &[u8], name: &str, base_dir: Option<&Path>, opts: &LoadOptions) -> Result<Scene> {
    let gltf = parse(bytes, name)?;
    let doc = &gltf.document;
    let buffers = buffers::load_buffers(name, &gltf, base_dir)?;
    let mut warnings = Warnings::default();
    document_warnings(doc, &mut warnings);

    let mut textures = textures::TextureCache::default();
    let mut materials = materials::load_materials(name, doc, base_dir, &buffers, &mut textures, &mut warnings)?;

    let roots = nodes::scene_roots(name, doc)?;
    meshes::check_declared_triangles(name, &roots)?;
    let mut meshes = meshes::Meshes::new(materials.len() as u32);
    let mut cameras = cameras::Cameras::default();
    let mut lights = lights::Lights::default();
    nodes::walk(name, roots, |node, world| {
        cameras.visit_node(name, node, world, &mut warnings)?;
        meshes.visit_node(name, node, world, &buffers, &mut warnings)?;
        lights.visit_node(name, doc, node, world)
    })?;
    let meshes::Meshes { triangles, mut uvs, mut tangents, uses_default_material, material_nodes, .. } = meshes;
    let density_grids = density::load_density_grids(name, doc, base_dir, &material_nodes, &triangles)?;
    if uses_default_material {
        materials.push(Material::default_material());
    }

    if triangles.is_empty() {
        bail!("{name}: the scene has no triangles to render");
    }
    let (bounds_min, bounds_max) = super::triangle_bounds(&triangles);

    let camera = cameras.choose(name, opts)?;

    // Keep UVs only where a material samples a texture (buffers hold only what the scene uses).
    if !materials.iter().any(|m| m.texture_slots().iter().any(Option::is_some)) {
        uvs = Vec::new();
    }
    if !materials.iter().any(|m| m.normal_texture.is_some()) {
        tangents = Vec::new();
    }
    Ok(Scene {
        uvs,
        tangents,
        textures: textures.textures,
        lights: lights.lights,
        name: name.to_string(),
        triangles,
        materials,
        camera,
        warnings: warnings.lines(name),
        bounds_min,
        bounds_max,
        density_grids,
    })
}
