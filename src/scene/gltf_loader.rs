//! glTF 2.0 → [`Scene`]: the default scene's node hierarchy flattened to world-space triangles.
//!
//! Every problem is reported as an error naming the file and what is wrong (mesh, primitive, accessor,
//! vertex), never a panic. Features the renderer does not support yet are listed as one warning line
//! each (never silently ignored); features that cannot be rendered at all (non-triangle primitives,
//! required extensions we do not know) are errors.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{anyhow, bail, Result};
use glam::{DMat3, DMat4, DVec3, Vec3};

use super::{Material, PerspectiveCamera, Scene, Texture, TextureRef, Triangle};
use glam::{Vec2, Vec4};

#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// `--camera N`: the N-th perspective camera in depth-first node order.
    pub camera: Option<usize>,
}

/// Extensions whose required use we can honour (the scene renders correctly or with a warning).
/// Extensions rendered as specified, or metadata that changes nothing in the image.
const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
    "KHR_materials_transmission",
    "KHR_materials_volume",
    "KHR_materials_specular",
    "KHR_xmp",
    "KHR_xmp_json_ld",
];

/// Extensions whose use is warned about per material or node below (so no extension-level line).
const WARNED_IN_DETAIL: &[&str] = &["KHR_materials_unlit", "KHR_lights_punctual", "KHR_texture_transform"];

const KNOWN_EXTENSIONS: &[&str] = &[
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
    "KHR_materials_transmission",
    "KHR_materials_volume",
    "KHR_materials_specular",
    "KHR_materials_clearcoat",
    "KHR_materials_sheen",
    "KHR_materials_iridescence",
    "KHR_materials_anisotropy",
    "KHR_materials_dispersion",
    "KHR_materials_unlit",
    "KHR_lights_punctual",
    "KHR_texture_transform",
    "KHR_xmp",
    "KHR_xmp_json_ld",
];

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

/// The most triangles a scene may flatten to (node instancing can repeat a small mesh without bound):
/// 2^26 = 67 M, 3.2 GB of host triangles and beyond the 2 GiB storage buffers of common drivers. Checked
/// from the accessor counts before a primitive is read.
pub const MAX_TRIANGLES: usize = 1 << 26;

/// The file an external uri names, as the gltf crate resolves it ("file:" or a relative,
/// percent-encoded path joined to the scene's folder); other schemes are refused.
fn external_path(base: &Path, uri: &str) -> Result<std::path::PathBuf> {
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
fn read_regular_file(path: &Path, limit: Option<u64>) -> Result<Vec<u8>> {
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

fn load_inner(bytes: &[u8], name: &str, base_dir: Option<&Path>, opts: &LoadOptions) -> Result<Scene> {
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
        if !KNOWN_EXTENSIONS.contains(&ext) {
            bail!("{name}: requires the glTF extension {ext}, which ashlight does not support");
        }
    }
    // gltf::import_buffers, one buffer at a time, so the error says which buffer (and file) failed.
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

    let mut warnings = Warnings::default();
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

    // ---- Materials ----
    let mut materials: Vec<Material> = Vec::new();
    let mut textures = TextureCache::default();
    for m in doc.materials() {
        let mname = m
            .name()
            .map(|s| format!("material '{s}'"))
            .unwrap_or_else(|| format!("material {}", m.index().unwrap_or(0)));
        let pbr = m.pbr_metallic_roughness();
        let bc = pbr.base_color_factor();
        let strength = m.emissive_strength().unwrap_or(1.0);
        let emission = Vec3::from(m.emissive_factor()) * strength;
        if m.occlusion_texture().is_some() {
            // Baked ambient occlusion approximates what path tracing computes; applying it would darken
            // twice (Cycles and Mitsuba ignore it too).
            warnings.add("occlusion textures are ignored: the path tracer computes occlusion itself", mname.clone());
        }
        let transmission = m.transmission().map(|t| t.transmission_factor()).unwrap_or(0.0);
        let (metallic, roughness) = (pbr.metallic_factor(), pbr.roughness_factor());
        if m.transmission().and_then(|t| t.transmission_texture()).is_some() {
            warnings.add("transmission textures are not supported yet: the factor alone is used", mname.clone());
        }
        let volume = m.volume();
        let thin_walled = volume.as_ref().map(|v| v.thickness_factor() <= 0.0).unwrap_or(true);
        // KHR_materials_volume: Beer-Lambert absorption inside solid transmissive meshes.
        let attenuation = match &volume {
            Some(v) if !thin_walled && v.attenuation_distance().is_finite() && v.attenuation_distance() > 0.0 => {
                let c = Vec3::from(v.attenuation_color()).clamp(Vec3::splat(1e-6), Vec3::ONE);
                Vec3::new(-c.x.ln(), -c.y.ln(), -c.z.ln()) / v.attenuation_distance()
            }
            _ => Vec3::ZERO,
        };
        // KHR_materials_specular: the factors; its textures are not read.
        let (specular, specular_color) = match m.specular() {
            None => (1.0, Vec3::ONE),
            Some(sp) => {
                if sp.specular_texture().is_some() || sp.specular_color_texture().is_some() {
                    warnings.add(
                        "KHR_materials_specular textures are not supported yet: the factors alone are used",
                        mname.clone(),
                    );
                }
                (sp.specular_factor(), Vec3::from(sp.specular_color_factor()))
            }
        };
        if !(specular.is_finite()
            && specular >= 0.0
            && specular_color.is_finite()
            && specular_color.min_element() >= 0.0)
        {
            bail!("{name}: {mname} has a non-finite or negative KHR_materials_specular factor");
        }
        if m.alpha_mode() != gltf::material::AlphaMode::Opaque {
            warnings.add("alphaMode MASK/BLEND is not supported yet: surfaces are opaque", mname.clone());
        }
        if m.unlit() {
            warnings.add("KHR_materials_unlit is not supported: rendered as lit Lambertian", mname.clone());
        }
        if !emission.is_finite() || emission.min_element() < 0.0 || !Vec3::from_slice(&bc[..3]).is_finite() {
            bail!("{name}: {mname} has a non-finite or negative factor");
        }
        // A texture slot: its texture (decoded once per texture and colour space) and transform.
        let mut texture_ref = |info: Option<gltf::texture::Info>,
                               srgb: bool,
                               what: &str|
         -> Result<Option<TextureRef>> {
            let Some(info) = info else { return Ok(None) };
            let tt = info.texture_transform();
            let tex_coord = tt.as_ref().and_then(|t| t.tex_coord()).unwrap_or(info.tex_coord());
            if tex_coord != 0 {
                warnings.add(
                    &format!("{what} textures on TEXCOORD_1 and above are not supported yet: the factor alone is used"),
                    mname.clone(),
                );
                return Ok(None);
            }
            let index = textures.index(name, base_dir, &buffers, &info.texture(), srgb)?;
            let transform = match tt {
                None => TextureRef::IDENTITY,
                Some(t) => {
                    // KHR_texture_transform: uv' = T(offset) R(rotation) S(scale) uv.
                    let ([ox, oy], r, [sx, sy]) = (t.offset(), t.rotation(), t.scale());
                    let (s, c) = r.sin_cos();
                    [c * sx, s * sy, ox, -s * sx, c * sy, oy]
                }
            };
            Ok(Some(TextureRef { texture: index, transform }))
        };
        let base_color_texture = texture_ref(pbr.base_color_texture(), true, "baseColor")?;
        let metallic_roughness_texture = texture_ref(pbr.metallic_roughness_texture(), false, "metallicRoughness")?;
        let emissive_texture = texture_ref(m.emissive_texture(), true, "emissive")?;
        let (normal_texture, normal_scale) = match m.normal_texture() {
            None => (None, 1.0),
            Some(nt) if nt.tex_coord() != 0 => {
                warnings.add("normal textures on TEXCOORD_1 and above are not supported yet: ignored", mname.clone());
                (None, 1.0)
            }
            Some(nt) => {
                // NormalTexture is not a texture::Info (and takes no transform): linear data.
                let index = textures.index(name, base_dir, &buffers, &nt.texture(), false)?;
                (Some(TextureRef { texture: index, transform: TextureRef::IDENTITY }), nt.scale())
            }
        };
        let medium =
            super::medium::parse_medium_extras(m.extras().as_deref().map(|r| r.get()), &format!("{name}: {mname}"))?;
        materials.push(Material {
            medium,
            base_color_texture,
            metallic_roughness_texture,
            emissive_texture,
            attenuation,
            normal_texture,
            normal_scale,
            name: m.name().unwrap_or("").to_string(),
            base_color: Vec3::new(bc[0], bc[1], bc[2]).clamp(Vec3::ZERO, Vec3::ONE),
            metallic,
            roughness,
            emission,
            double_sided: m.double_sided(),
            transmission: transmission.clamp(0.0, 1.0),
            ior: m.ior().unwrap_or(1.5),
            thin_walled: thin_walled && medium.is_none(), // a medium fills a solid
            specular: specular.min(1.0),
            specular_color,
        });
    }
    let default_material = materials.len() as u32;
    let mut uses_default_material = false;

    // ---- Node hierarchy of the default scene ----
    let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => s.nodes().collect(),
        None => {
            // No scene: every node that is nobody's child is a root.
            let mut is_child = vec![false; doc.nodes().len()];
            for n in doc.nodes() {
                for c in n.children() {
                    is_child[c.index()] = true;
                }
            }
            doc.nodes().filter(|n| !is_child[n.index()]).collect()
        }
    };
    // The glTF node hierarchy is a forest: no node has two parents and roots have none. Checked here, a
    // traversal visits every node at most once, so a file cannot instance a subtree exponentially
    // often (a DAG) or loop (a cycle).
    let mut parents = vec![0usize; doc.nodes().len()];
    for n in doc.nodes() {
        for c in n.children() {
            parents[c.index()] += 1;
        }
    }
    if let Some((i, &p)) = parents.iter().enumerate().find(|&(_, &p)| p > 1) {
        bail!("{name}: node {i} is listed as a child {p} times; glTF nodes have at most one parent (the hierarchy must be a tree)");
    }
    let mut is_root = vec![false; doc.nodes().len()];
    for r in &roots {
        if parents[r.index()] > 0 || std::mem::replace(&mut is_root[r.index()], true) {
            bail!("{name}: node {} is a root of the scene twice or also another node's child; the hierarchy must be a tree", r.index());
        }
    }
    // Triangles the scene declares (before any is read), against MAX_TRIANGLES: meshes can be
    // instanced by many nodes.
    let mut declared = 0usize;
    let mut pending: Vec<gltf::Node> = roots.clone();
    while let Some(node) = pending.pop() {
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                let count = prim.indices().or_else(|| prim.get(&gltf::Semantic::Positions)).map(|a| a.count() / 3);
                declared = declared.saturating_add(count.unwrap_or(0));
            }
        }
        if declared > MAX_TRIANGLES {
            bail!(
                "{name}: the scene declares more than {MAX_TRIANGLES} triangles (meshes instanced by its nodes); refused before reading them"
            );
        }
        pending.extend(node.children());
    }
    let mut stack: Vec<(gltf::Node, DMat4, usize)> = roots.into_iter().rev().map(|n| (n, DMat4::IDENTITY, 0)).collect();
    let mut triangles: Vec<Triangle> = Vec::new();
    let mut uvs: Vec<[Vec2; 3]> = Vec::new();
    let mut tangents: Vec<[Vec4; 3]> = Vec::new();
    let mut cameras: Vec<PerspectiveCamera> = Vec::new();
    let mut camera_count = 0usize;
    let mut visited = 0usize;
    while let Some((node, parent, depth)) = stack.pop() {
        visited += 1;
        if depth > 256 || visited > 10_000_000 {
            bail!("{name}: the node hierarchy is cyclic or absurdly deep");
        }
        let local = DMat4::from_cols_array_2d(&node.transform().matrix().map(|c| c.map(|x| x as f64)));
        let world = parent * local;
        if !world.is_finite() {
            bail!("{name}: node {} has a non-finite transform", node.index());
        }
        if let Some(cam) = node.camera() {
            camera_count += 1;
            match cam.projection() {
                gltf::camera::Projection::Perspective(p) => {
                    let i = cameras.len();
                    let src = format!(
                        "glTF node {} '{}' camera {} (perspective camera {i} in depth-first order)",
                        node.index(),
                        node.name().unwrap_or(""),
                        cam.index()
                    );
                    if !(p.yfov() > 0.0 && p.yfov() < std::f32::consts::PI) {
                        bail!("{name}: camera {} has an invalid yfov {}", cam.index(), p.yfov());
                    }
                    cameras.push(PerspectiveCamera::from_world(&world, p.yfov(), src));
                }
                gltf::camera::Projection::Orthographic(_) => {
                    warnings.add(
                        "orthographic cameras are not supported and are skipped",
                        format!("camera {}", cam.index()),
                    );
                }
            }
        }
        if node.skin().is_some() {
            warnings.add(
                "skins are not supported: meshes are rendered in their bind pose",
                format!("node {}", node.index()),
            );
        }
        if let Some(mesh) = node.mesh() {
            let mesh_name = mesh
                .name()
                .map(|s| format!("mesh {} '{s}'", mesh.index()))
                .unwrap_or_else(|| format!("mesh {}", mesh.index()));
            if mesh.weights().is_some() || node.weights().is_some() {
                warnings.add("morph targets are not supported: the base mesh is rendered", mesh_name.clone());
            }
            for prim in mesh.primitives() {
                let where_ = format!("{mesh_name} primitive {}", prim.index());
                let material = match prim.material().index() {
                    Some(i) => i as u32,
                    None => {
                        uses_default_material = true;
                        default_material
                    }
                };
                let first = triangles.len();
                let needs_tangents = prim.material().normal_texture().is_some();
                let authored_tangents = load_primitive(
                    name,
                    &where_,
                    &prim,
                    &buffers,
                    &world,
                    material,
                    &mut triangles,
                    &mut uvs,
                    &mut warnings,
                    needs_tangents,
                )?;
                match authored_tangents {
                    Some(t) => tangents.extend(t),
                    None => tangents.extend(primitive_tangents(&triangles[first..], &uvs[first..], needs_tangents)),
                }
            }
        }
        for c in node.children().collect::<Vec<_>>().into_iter().rev() {
            stack.push((c, world, depth + 1));
        }
    }
    if uses_default_material {
        materials.push(Material::default_material());
    }
    if doc.lights().map(|l| l.count() > 0).unwrap_or(false) {
        warnings.add("KHR_lights_punctual lights are not supported yet and are ignored", "lights");
    }

    if triangles.is_empty() {
        bail!("{name}: the scene has no triangles to render");
    }
    let mut bounds_min = Vec3::splat(f32::INFINITY);
    let mut bounds_max = Vec3::splat(f32::NEG_INFINITY);
    for t in &triangles {
        for p in t.p {
            bounds_min = bounds_min.min(p);
            bounds_max = bounds_max.max(p);
        }
    }

    let camera = match opts.camera {
        Some(i) if i >= cameras.len() => {
            bail!(
                "{name}: --camera {i}: the scene has {} perspective camera(s) ({} cameras in all)",
                cameras.len(),
                camera_count
            )
        }
        Some(i) => Some(cameras.swap_remove(i)),
        None if cameras.is_empty() => None,
        None => Some(cameras.swap_remove(0)),
    };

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
        name: name.to_string(),
        triangles,
        materials,
        camera,
        warnings: warnings.lines(name),
        bounds_min,
        bounds_max,
    })
}

/// Check that the accessor's bytes lie inside its buffer view and buffer, so reading it cannot fail
/// half-way (the gltf crate's reader returns None or would index out of range otherwise).
fn check_accessor(
    name: &str,
    where_: &str,
    what: &str,
    acc: &gltf::Accessor,
    buffers: &[gltf::buffer::Data],
) -> Result<()> {
    if acc.count() == 0 {
        bail!("{name}: {where_}: the {what} accessor {} is empty", acc.index());
    }
    if acc.sparse().is_some() {
        bail!("{name}: {where_}: sparse accessors ({what}, accessor {}) are not supported", acc.index());
    }
    let view = acc
        .view()
        .ok_or_else(|| anyhow!("{name}: {where_}: the {what} accessor {} has no buffer view", acc.index()))?;
    // The gltf crate's readers assume these layouts (a mismatch trips its debug assertions, or reads
    // the bytes as the wrong type in release builds).
    use gltf::accessor::{DataType, Dimensions};
    let (layout_ok, expected) = match what {
        "indices" => (
            acc.dimensions() == Dimensions::Scalar
                && matches!(acc.data_type(), DataType::U8 | DataType::U16 | DataType::U32),
            "SCALAR UNSIGNED_BYTE/SHORT/INT",
        ),
        // The glTF spec allows float or normalized unsigned byte/short texture coordinates.
        "TEXCOORD_0" => (
            acc.dimensions() == Dimensions::Vec2
                && (acc.data_type() == DataType::F32
                    || (acc.normalized() && matches!(acc.data_type(), DataType::U8 | DataType::U16))),
            "VEC2 FLOAT or normalized UNSIGNED_BYTE/SHORT",
        ),
        "TANGENT" => (acc.dimensions() == Dimensions::Vec4 && acc.data_type() == DataType::F32, "VEC4 FLOAT"),
        _ => (
            acc.dimensions() == Dimensions::Vec3 && acc.data_type() == DataType::F32,
            "VEC3 FLOAT (quantized attributes are not supported)",
        ),
    };
    if !layout_ok {
        bail!(
            "{name}: {where_}: the {what} accessor {} is {:?} {:?}, but ashlight reads only {expected}",
            acc.index(),
            acc.dimensions(),
            acc.data_type()
        );
    }
    let elem = acc.size();
    let stride = view.stride().unwrap_or(elem);
    // In u128: a hostile count or offset must not overflow (count >= 1 was checked above).
    let needed = acc.offset() as u128 + stride as u128 * (acc.count() as u128 - 1) + elem as u128;
    if needed > view.length() as u128 {
        bail!(
            "{name}: {where_}: the {what} accessor {} needs {needed} bytes but its buffer view {} holds {}",
            acc.index(),
            view.index(),
            view.length()
        );
    }
    let buf = view.buffer();
    let have = buffers.get(buf.index()).map(|b| b.len()).unwrap_or(0);
    let view_end = view.offset() as u128 + view.length() as u128;
    if view_end > have as u128 {
        bail!(
            "{name}: {where_}: buffer view {} reaches byte {view_end} of buffer {}, which has only {have} bytes (truncated or corrupt buffer)",
            view.index(),
            buf.index()
        );
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn load_primitive(
    name: &str,
    where_: &str,
    prim: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
    world: &DMat4,
    material: u32,
    out: &mut Vec<Triangle>,
    out_uvs: &mut Vec<[Vec2; 3]>,
    warnings: &mut Warnings,
    read_tangents: bool,
) -> Result<Option<Vec<[Vec4; 3]>>> {
    use gltf::mesh::Mode;
    match prim.mode() {
        Mode::Triangles => {}
        other => {
            bail!("{name}: {where_}: primitive mode {other:?} is not supported (only TRIANGLES)")
        }
    }
    let pos_acc =
        prim.get(&gltf::Semantic::Positions).ok_or_else(|| anyhow!("{name}: {where_}: has no POSITION attribute"))?;
    check_accessor(name, where_, "POSITION", &pos_acc, buffers)?;
    let normal_acc = prim.get(&gltf::Semantic::Normals);
    if let Some(a) = &normal_acc {
        check_accessor(name, where_, "NORMAL", a, buffers)?;
    }
    if let Some(a) = prim.indices() {
        check_accessor(name, where_, "indices", &a, buffers)?;
    }
    for (sem, _) in prim.attributes() {
        if let gltf::Semantic::Colors(_) = sem {
            warnings.add("vertex colors (COLOR_n) are not supported yet and are ignored", where_.to_string());
        }
    }
    if prim.morph_targets().next().is_some() {
        warnings.add("morph targets are not supported: the base mesh is rendered", where_.to_string());
    }

    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let positions: Vec<[f32; 3]> =
        reader.read_positions().ok_or_else(|| anyhow!("{name}: {where_}: cannot read POSITION"))?.collect();
    if let Some(i) = positions.iter().position(|p| !p.iter().all(|x| x.is_finite())) {
        bail!("{name}: {where_}: vertex {i} has a non-finite position {:?}", positions[i]);
    }
    let mut normals: Option<Vec<[f32; 3]>> = match &normal_acc {
        Some(_) => {
            Some(reader.read_normals().ok_or_else(|| anyhow!("{name}: {where_}: cannot read NORMAL"))?.collect())
        }
        None => None,
    };
    if let Some(n) = &normals {
        if n.len() != positions.len() {
            bail!("{name}: {where_}: NORMAL has {} entries but POSITION has {}", n.len(), positions.len());
        }
        if n.iter().any(|v| !v.iter().all(|x| x.is_finite())) {
            warnings.add("non-finite vertex normals: face normals are used instead", where_.to_string());
            normals = None;
        }
    }
    let tex_coords: Option<Vec<Vec2>> = match prim.get(&gltf::Semantic::TexCoords(0)) {
        None => None,
        Some(acc) => {
            check_accessor(name, where_, "TEXCOORD_0", &acc, buffers)?;
            let t: Vec<Vec2> = reader
                .read_tex_coords(0)
                .ok_or_else(|| anyhow!("{name}: {where_}: cannot read TEXCOORD_0"))?
                .into_f32()
                .map(Vec2::from)
                .collect();
            if t.len() != positions.len() || t.iter().any(|v| !v.is_finite()) {
                bail!(
                    "{name}: {where_}: TEXCOORD_0 has {} entries (POSITION {}) or non-finite values",
                    t.len(),
                    positions.len()
                );
            }
            Some(t)
        }
    };
    // TANGENT (xyz, w = bitangent sign), read when a normal map needs it.
    let tangents: Option<Vec<Vec4>> = match prim.get(&gltf::Semantic::Tangents) {
        Some(acc) if read_tangents => {
            check_accessor(name, where_, "TANGENT", &acc, buffers)?;
            let t: Vec<Vec4> = reader
                .read_tangents()
                .ok_or_else(|| anyhow!("{name}: {where_}: cannot read TANGENT"))?
                .map(Vec4::from)
                .collect();
            if t.len() != positions.len() || t.iter().any(|v| !v.is_finite()) {
                warnings.add(
                    "TANGENT with non-finite values or a wrong count: MikkTSpace tangents are generated instead",
                    where_.to_string(),
                );
                None
            } else {
                Some(t)
            }
        }
        _ => None,
    };
    let indices: Vec<u32> = match reader.read_indices() {
        Some(r) => r.into_u32().collect(),
        None => (0..positions.len() as u32).collect(),
    };
    if !indices.len().is_multiple_of(3) {
        bail!("{name}: {where_}: {} indices is not a multiple of 3 for TRIANGLES", indices.len());
    }
    if let Some((k, &i)) = indices.iter().enumerate().find(|(_, &i)| i as usize >= positions.len()) {
        bail!("{name}: {where_}: index {i} at position {k} is out of range ({} vertices)", positions.len());
    }

    // World transform in f64; normals by the inverse transpose; winding reversed when the transform
    // mirrors, so the face normal stays on glTF's front side.
    let m3 = DMat3::from_mat4(*world);
    let normal_matrix = m3.inverse().transpose();
    let flip = m3.determinant() < 0.0;
    let wp: Vec<Vec3> =
        positions.iter().map(|p| world.transform_point3(DVec3::from(p.map(|x| x as f64))).as_vec3()).collect();
    if let Some(i) = wp.iter().position(|p| !p.is_finite()) {
        bail!("{name}: {where_}: vertex {i} is not finite after the node transform");
    }
    let wn: Option<Vec<Vec3>> = normals.as_ref().map(|ns| {
        ns.iter()
            .map(|n| {
                let v = (normal_matrix * DVec3::from(n.map(|x| x as f64))).normalize_or_zero();
                v.as_vec3()
            })
            .collect()
    });
    // Tangents are surface directions: transformed by the matrix itself; a mirroring transform flips
    // the bitangent's handedness relative to the transformed normal.
    let wt: Option<Vec<Vec4>> = tangents.as_ref().map(|ts| {
        ts.iter()
            .map(|t| {
                let v = (m3 * DVec3::new(t.x as f64, t.y as f64, t.z as f64)).normalize_or_zero().as_vec3();
                let sign = if (t.w < 0.0) != flip { -1.0 } else { 1.0 };
                v.extend(sign)
            })
            .collect()
    });
    let mut out_tangents = wt.as_ref().map(|_| Vec::with_capacity(indices.len() / 3));
    out.reserve(indices.len() / 3);
    for tri in indices.chunks_exact(3) {
        let mut idx = [tri[0] as usize, tri[1] as usize, tri[2] as usize];
        if flip {
            idx.swap(1, 2);
        }
        out.push(Triangle { p: idx.map(|i| wp[i]), n: wn.as_ref().map(|n| idx.map(|i| n[i])), material });
        out_uvs.push(match &tex_coords {
            Some(t) => idx.map(|i| t[i]),
            None => [Vec2::ZERO; 3],
        });
        if let (Some(o), Some(t)) = (out_tangents.as_mut(), wt.as_ref()) {
            o.push(idx.map(|i| t[i]));
        }
    }
    Ok(out_tangents)
}

/// The decoded textures, each glTF texture decoded once per colour space it is used in.
#[derive(Default)]
struct TextureCache {
    textures: Vec<Texture>,
    index_of: std::collections::HashMap<(usize, bool), u32>,
}

impl TextureCache {
    /// The index of `texture` decoded as sRGB or linear data, decoding it on first use.
    fn index(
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

/// Tangents per triangle vertex of the primitive just loaded (zeros when its material has no normal
/// map): MikkTSpace, generated from the world-space triangles, their normals and TEXCOORD_0. The glTF
/// spec asks for MikkTSpace when TANGENT is absent (a TANGENT attribute is used as authored).
fn primitive_tangents(tris: &[Triangle], uvs: &[[Vec2; 3]], needed: bool) -> Vec<[Vec4; 3]> {
    if !needed {
        return vec![[Vec4::ZERO; 3]; tris.len()];
    }
    // MikkTSpace sees only the faces that have area in space and in UV: the mikktspace crate (a
    // translation of the C reference with raw indexing) reads out of bounds, even crashes, on faces
    // with a repeated vertex (seen with mutated files). The others keep a zero tangent, and the shader
    // keeps the interpolated normal there.
    let faces: Vec<usize> = (0..tris.len())
        .filter(|&f| {
            let t = &tris[f];
            let [a, b, c] = uvs[f];
            let uv_area = ((b - a).perp_dot(c - a) as f64).abs();
            let area = t.normal_scaled().as_dvec3().length();
            area.is_finite() && area > 1e-30 && uv_area.is_finite() && uv_area > 1e-30
        })
        .collect();
    struct Geo<'a> {
        tris: &'a [Triangle],
        uvs: &'a [[Vec2; 3]],
        faces: &'a [usize],
        out: Vec<[Vec4; 3]>,
    }
    impl mikktspace::Geometry for Geo<'_> {
        fn num_faces(&self) -> usize {
            self.faces.len()
        }
        fn num_vertices_of_face(&self, _face: usize) -> usize {
            3
        }
        // Requests beyond num_faces read zeros and write nothing (defence in depth; see above).
        fn position(&self, face: usize, vert: usize) -> [f32; 3] {
            let t = self.faces.get(face).and_then(|&f| self.tris.get(f));
            t.and_then(|t| t.p.get(vert)).map_or([0.0; 3], |p| p.to_array())
        }
        fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
            let Some(t) = self.faces.get(face).and_then(|&f| self.tris.get(f)) else { return [0.0; 3] };
            t.n.and_then(|n| n.get(vert).copied()).unwrap_or_else(|| t.normal_scaled().normalize_or_zero()).to_array()
        }
        fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
            let u = self.faces.get(face).and_then(|&f| self.uvs.get(f));
            u.and_then(|u| u.get(vert)).map_or([0.0; 2], |u| u.to_array())
        }
        fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
            if let Some(&f) = self.faces.get(face) {
                if let Some(slot) = self.out.get_mut(f).and_then(|t| t.get_mut(vert)) {
                    *slot = Vec4::from_array(tangent);
                }
            }
        }
    }
    let mut geo = Geo { tris, uvs, faces: &faces, out: vec![[Vec4::ZERO; 3]; tris.len()] };
    let _ = mikktspace::generate_tangents(&mut geo);
    geo.out
}
