//! Meshes: primitives read (accessors checked first) and flattened to world-space triangles with
//! their UVs and tangents (authored, or MikkTSpace).

use anyhow::{anyhow, bail, Result};
use glam::{DMat3, DMat4, DVec3, Vec2, Vec3, Vec4};

use super::Warnings;
use crate::scene::Triangle;

/// The most triangles a scene may flatten to (node instancing can repeat a small mesh without bound):
/// 2^26 = 67 M, 3.2 GB of host triangles and beyond the 2 GiB storage buffers of common drivers. Checked
/// from the accessor counts before a primitive is read.
pub const MAX_TRIANGLES: usize = 1 << 26;

/// Triangles the scene declares (before any is read), against MAX_TRIANGLES: meshes can be
/// instanced by many nodes.
pub(super) fn check_declared_triangles(name: &str, roots: &[gltf::Node]) -> Result<()> {
    let mut declared = 0usize;
    let mut pending: Vec<gltf::Node> = roots.to_vec();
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
    Ok(())
}

/// The world-space triangles of the nodes visited so far, with their UVs and tangents.
pub(super) struct Meshes {
    /// The index the glTF default material gets (after the document's materials).
    default_material: u32,
    pub(super) uses_default_material: bool,
    pub(super) triangles: Vec<Triangle>,
    pub(super) uvs: Vec<[Vec2; 3]>,
    pub(super) tangents: Vec<[Vec4; 3]>,
    /// Per material, the world matrices of the nodes whose meshes use it (density grids are placed
    /// by them).
    pub(super) material_nodes: Vec<Vec<DMat4>>,
}

impl Meshes {
    pub(super) fn new(default_material: u32) -> Meshes {
        Meshes {
            default_material,
            uses_default_material: false,
            triangles: Vec::new(),
            uvs: Vec::new(),
            tangents: Vec::new(),
            material_nodes: vec![Vec::new(); default_material as usize + 1],
        }
    }

    pub(super) fn visit_node(
        &mut self,
        name: &str,
        node: &gltf::Node,
        world: &DMat4,
        buffers: &[gltf::buffer::Data],
        warnings: &mut Warnings,
    ) -> Result<()> {
        if node.skin().is_some() {
            warnings.add(
                "skins are not supported: meshes are rendered in their bind pose",
                format!("node {}", node.index()),
            );
        }
        let Some(mesh) = node.mesh() else { return Ok(()) };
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
                    self.uses_default_material = true;
                    self.default_material
                }
            };
            let nodes = &mut self.material_nodes[material as usize];
            if !nodes.contains(world) {
                nodes.push(*world);
            }
            let first = self.triangles.len();
            let needs_tangents = prim.material().normal_texture().is_some();
            let authored_tangents = load_primitive(
                name,
                &where_,
                &prim,
                buffers,
                world,
                material,
                &mut self.triangles,
                &mut self.uvs,
                warnings,
                needs_tangents,
            )?;
            match authored_tangents {
                Some(t) => self.tangents.extend(t),
                None => self.tangents.extend(primitive_tangents(
                    &self.triangles[first..],
                    &self.uvs[first..],
                    needs_tangents,
                )),
            }
        }
        Ok(())
    }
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
