//! Density grids of heterogeneous media (material `extras.medium.density`), read from OpenVDB float
//! grids with the `vdb-rs` crate (patched: src/vendor/vdb-rs/PATCHES.md), following the project's
//! grid convention:
//!
//! - a scene point x maps to the grid's index space by ijk = vdb_index_from_world(N⁻¹ x), N the world
//!   matrix of the node whose mesh carries the material, vdb_index_from_world the inverse of the grid's
//!   own linear transform (uniform and non-uniform scale, scale + translation, translation, affine and
//!   unitary maps; a frustum map is refused by name);
//! - voxel (i, j, k)'s value sits at index point (i, j, k), the density between is the trilinear
//!   interpolation of the 8 surrounding values (OpenVDB's BoxSampler), and a voxel's value is what
//!   OpenVDB's getValue() returns: the leaf's value, active or not, else the value of the tile that
//!   covers it (internal node or root, active or not), else the grid's background;
//! - the array spans the active voxels and tiles grown by one voxel (the border interpolation reads)
//!   and, when the background is not 0, the bounds of the medium's mesh as well (the background fills
//!   the medium); outside the array the density is 0.
//!
//! On the GPU a grid is a dense f32 array over that box, n = imax − imin + 3 per axis, array
//! element g holding voxel imin − 1 + g, and `grid_from_world` maps a scene point to array
//! coordinates. The majorant grid is coarse: cell c covers array coordinates [cC, (c+1)C] per axis and
//! holds the largest value of the voxels that interpolation reads there (array elements cC ..= (c+1)C),
//! so it bounds the density everywhere in the cell.

use std::path::Path;

use anyhow::{anyhow, bail, Result};
use glam::{DMat4, DVec3, Mat4, UVec3};

/// Majorant cells per axis at most (the DDA then crosses at most 3 × this many cells).
pub const MAJORANT_CELLS_MAX: u32 = 32;
/// Voxels per majorant cell at least.
pub const MAJORANT_CELL_MIN: u32 = 2;

#[derive(Clone, Debug, PartialEq)]
pub struct DensityGrid {
    /// Where the grid came from, for messages.
    pub name: String,
    /// Array dimensions (the active bounds plus the zero border).
    pub dims: UVec3,
    /// x fastest, then y, then z.
    pub data: Vec<f32>,
    /// Scene point to array coordinates (element g's value sits at g).
    pub grid_from_world: Mat4,
    /// Voxels per majorant cell (per axis).
    pub cell: u32,
    pub majorant_dims: UVec3,
    pub majorant: Vec<f32>,
    /// The OpenVDB grid's background value (0 for grids built in code) and transform map, for
    /// `render --verbose`.
    pub background: f32,
    pub map: &'static str,
}

/// How the majorant is built (a debug knob for tests and benchmarks).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MajorantMode {
    /// The coarse majorant grid.
    Grid,
    /// One cell: the grid's maximum everywhere.
    Global,
}

impl DensityGrid {
    /// A grid from a dense array of voxel values over the index box [imin, imin + size), placed by
    /// `index_from_world` (scene point to voxel index space): what tests build in code. The zero
    /// border is added here.
    pub fn from_voxels(name: &str, size: UVec3, values: &[f32], index_from_world: Mat4) -> Result<DensityGrid> {
        if size.min_element() == 0 || values.len() != (size.x * size.y * size.z) as usize {
            bail!("{name}: {} values for a {size} grid", values.len());
        }
        let dims = size + 2;
        let mut data = vec![0f32; (dims.x * dims.y * dims.z) as usize];
        for z in 0..size.z {
            for y in 0..size.y {
                for x in 0..size.x {
                    data[(((z + 1) * dims.y + y + 1) * dims.x + x + 1) as usize] =
                        values[((z * size.y + y) * size.x + x) as usize];
                }
            }
        }
        // Array element 0 is voxel -1 of the box.
        DensityGrid::from_dense(name, dims, data, Mat4::from_translation(glam::Vec3::ONE) * index_from_world)
    }

    /// A grid from its dense array (`dims` elements, x fastest; element g's value sits at array
    /// coordinates g), placed by `grid_from_world`.
    pub fn from_dense(name: &str, dims: UVec3, data: Vec<f32>, grid_from_world: Mat4) -> Result<DensityGrid> {
        if dims.min_element() < 3 || data.len() != (dims.x * dims.y * dims.z) as usize {
            bail!("{name}: {} values for a {dims} array", data.len());
        }
        if let Some(v) = data.iter().find(|v| !v.is_finite() || **v < 0.0) {
            bail!("{name}: density {v}: densities must be finite and non-negative");
        }
        let mut g = DensityGrid {
            name: name.to_string(),
            dims,
            data,
            grid_from_world,
            cell: 1,
            majorant_dims: UVec3::ONE,
            majorant: vec![],
            background: 0.0,
            map: "none (built in code)",
        };
        g.build_majorant(MajorantMode::Grid, 1.0);
        Ok(g)
    }

    /// Read float grid `grid` of the OpenVDB file at `path`, placed by the node matrix `node_world`.
    /// `medium_bounds` are the scene-space bounds of the medium's bounding mesh: a grid whose
    /// background is not 0 fills them. `what` names the glTF file and material for errors.
    pub fn load(
        path: &Path,
        grid: &str,
        node_world: &DMat4,
        medium_bounds: (glam::Vec3, glam::Vec3),
        what: &str,
    ) -> Result<DensityGrid> {
        let bytes = std::fs::read(path).map_err(|e| anyhow!("{what}: density grid '{}': {e}", path.display()))?;
        DensityGrid::from_vdb_bytes(&bytes, path, grid, node_world, medium_bounds, what)
    }

    /// [`DensityGrid::load`] of the file's bytes; `path` names it in errors.
    pub fn from_vdb_bytes(
        bytes: &[u8],
        path: &Path,
        grid: &str,
        node_world: &DMat4,
        medium_bounds: (glam::Vec3, glam::Vec3),
        what: &str,
    ) -> Result<DensityGrid> {
        let file = path.display();
        // The patched vdb-rs returns errors for the corrupt and unsupported files it used to panic
        // on; a panic left anywhere is still caught and reported as an error.
        let g = super::gltf_loader::quiet_panics(|| -> Result<_> {
            let mut reader = vdb_rs::VdbReader::new(std::io::Cursor::new(bytes))
                .map_err(|e| anyhow!("not an OpenVDB file vdb-rs reads ({e})"))?;
            let Some(desc) = reader.grid_descriptors.get(grid) else {
                let mut names = reader.available_grids();
                names.sort();
                bail!("no grid named '{grid}' (grids: {})", names.join(", "));
            };
            if !desc.grid_type.starts_with("Tree_float_") {
                bail!("grid '{grid}' is a {} grid, not a float grid", desc.grid_type);
            }
            reader.read_grid::<f32>(grid).map_err(|e| anyhow!("grid '{grid}': {e}"))
        })
        .map_err(|p| anyhow!("{what}: density grid '{file}': vdb-rs could not read it ({p})"))?
        .map_err(|e| anyhow!("{what}: density grid '{file}': {e}"))?;
        let fail = |m: String| anyhow!("{what}: density grid '{file}': grid '{grid}' {m}");
        let (world_from_index, map) = match g.transform {
            vdb_rs::Map::UniformScaleMap { scale_values: s, .. } => (DMat4::from_scale(s), "scale"),
            vdb_rs::Map::ScaleTranslateMap { scale_values: s, translation: t, .. } => {
                (DMat4::from_translation(t) * DMat4::from_scale(s), "scale + translation")
            }
            vdb_rs::Map::TranslationMap { translation: t } => (DMat4::from_translation(t), "translation"),
            vdb_rs::Map::AffineMap { matrix } => (matrix, "affine"),
        };
        if !(world_from_index.is_finite() && world_from_index.determinant().abs() > 0.0) {
            return Err(fail(format!("has a degenerate transform {world_from_index}")));
        }
        let index_from_world = (*node_world * world_from_index).inverse();
        if !index_from_world.is_finite() {
            bail!("{what}: density grid '{file}': the node's transform is not invertible");
        }
        // The active voxels and tiles bound the array; a background fills the medium's mesh too.
        let (mut lo, mut hi) = (glam::IVec3::MAX, glam::IVec3::MIN);
        for (p, _, level) in g.iter() {
            let o = p.as_ivec3();
            lo = lo.min(o);
            hi = hi.max(o + (level.scale() as i32 - 1));
        }
        if lo.cmpgt(hi).any() {
            return Err(fail("has no active voxels".into()));
        }
        let background = g.tree.background;
        if !(background.is_finite() && background >= 0.0) {
            return Err(fail(format!("has background {background}: densities must be finite and non-negative")));
        }
        if background > 0.0 {
            let (bmin, bmax) = medium_bounds;
            let mut mlo = DVec3::INFINITY;
            let mut mhi = DVec3::NEG_INFINITY;
            for c in 0..8 {
                let pick = |bit: u32, a: f32, b: f32| if c & bit == 0 { a as f64 } else { b as f64 };
                let corner = DVec3::new(pick(1, bmin.x, bmax.x), pick(2, bmin.y, bmax.y), pick(4, bmin.z, bmax.z));
                let q = index_from_world.transform_point3(corner);
                mlo = mlo.min(q);
                mhi = mhi.max(q);
            }
            let count = (mhi - mlo + 3.0).max(DVec3::ZERO).element_product();
            if !(mlo.is_finite() && mhi.is_finite()) || count > (1u64 << 28) as f64 {
                return Err(fail(format!(
                    "has background {background}, which fills the medium's bounding mesh: {count:.3e} voxels at this voxel size are too many"
                )));
            }
            lo = lo.min(mlo.floor().as_ivec3());
            hi = hi.max(mhi.ceil().as_ivec3());
        }
        // Padded by one voxel per side (the border interpolation reads).
        let (lo, hi) = (lo - 1, hi + 1);
        let dims = (hi - lo + 1).as_uvec3();
        let count = dims.x as u64 * dims.y as u64 * dims.z as u64;
        if count > 1 << 28 {
            return Err(fail(format!("has active bounds {} ({count} voxels with the border): too large", dims - 2)));
        }
        let data = dense_values(&g, lo, dims);
        // Array element 0 is voxel lo.
        let grid_from_world = DMat4::from_translation(-lo.as_dvec3()) * index_from_world;
        let mut dg = DensityGrid::from_dense(&format!("{file}"), dims, data, grid_from_world.as_mat4())
            .map_err(|e| anyhow!("{what}: {e}"))?;
        dg.background = background;
        dg.map = map;
        Ok(dg)
    }

    /// Rebuild the majorant: the coarse grid or one global cell, each value times `loosen` (>= 1; a
    /// looser bound for tests of the estimators' unbiasedness).
    pub fn build_majorant(&mut self, mode: MajorantMode, loosen: f32) {
        let d = self.dims;
        // Array coordinates span [0, n - 1] per axis: cells of `cell` voxels cover them.
        let span = (d - 1).max(UVec3::ONE);
        let (cell, mdims) = match mode {
            MajorantMode::Global => (span.max_element(), UVec3::ONE),
            MajorantMode::Grid => {
                let cell = MAJORANT_CELL_MIN.max(span.max_element().div_ceil(MAJORANT_CELLS_MAX));
                (cell, (span + cell - 1) / cell)
            }
        };
        let mut maj = vec![0f32; (mdims.x * mdims.y * mdims.z) as usize];
        for z in 0..d.z {
            for y in 0..d.y {
                for x in 0..d.x {
                    let v = self.data[((z * d.y + y) * d.x + x) as usize];
                    if v <= 0.0 {
                        continue;
                    }
                    // Voxel x is read by cells whose closed range [cC, (c+1)C] contains x.
                    let range = |x: u32, n: u32| {
                        let hi = (x / cell).min(n - 1);
                        let lo = if x.is_multiple_of(cell) && x > 0 { x / cell - 1 } else { hi };
                        lo..=hi
                    };
                    for cz in range(z, mdims.z) {
                        for cy in range(y, mdims.y) {
                            for cx in range(x, mdims.x) {
                                let m = &mut maj[((cz * mdims.y + cy) * mdims.x + cx) as usize];
                                *m = m.max(v);
                            }
                        }
                    }
                }
            }
        }
        for m in &mut maj {
            *m *= loosen;
        }
        self.cell = cell;
        self.majorant_dims = mdims;
        self.majorant = maj;
    }

    /// The density at scene point p (trilinear, 0 outside): the host's copy of the shader's lookup.
    pub fn density(&self, p: glam::Vec3) -> f32 {
        let g = self.grid_from_world.transform_point3(p);
        let n = self.dims.as_vec3() - 1.0;
        if g.cmplt(glam::Vec3::ZERO).any() || g.cmpgt(n).any() {
            return 0.0;
        }
        let i = g.floor().min(n - 1.0).max(glam::Vec3::ZERO);
        let f = g - i;
        let i = i.as_uvec3();
        let at = |x: u32, y: u32, z: u32| {
            let (x, y, z) = (x.min(self.dims.x - 1), y.min(self.dims.y - 1), z.min(self.dims.z - 1));
            self.data[((z * self.dims.y + y) * self.dims.x + x) as usize]
        };
        let mut v = 0.0;
        for (dz, wz) in [(0, 1.0 - f.z), (1, f.z)] {
            for (dy, wy) in [(0, 1.0 - f.y), (1, f.y)] {
                for (dx, wx) in [(0, 1.0 - f.x), (1, f.x)] {
                    v += wx * wy * wz * at(i.x + dx, i.y + dy, i.z + dz);
                }
            }
        }
        v
    }

    pub fn max_density(&self) -> f32 {
        self.data.iter().copied().fold(0.0, f32::max)
    }
}

/// The values of OpenVDB grid `g` (what its sampler reads, active or not) over the voxel box
/// [lo, lo + dims): the background, overwritten by root tiles, then by the internal nodes' tiles,
/// then by the leaves' voxels.
fn dense_values(g: &vdb_rs::Grid<f32>, lo: glam::IVec3, dims: UVec3) -> Vec<f32> {
    use vdb_rs::Node;
    let mut data = vec![g.tree.background; (dims.x * dims.y * dims.z) as usize];
    let hi = lo + dims.as_ivec3(); // exclusive
    let mut fill = |o: glam::IVec3, size: i32, v: f32| {
        let (a, b) = (o.max(lo), (o + size).min(hi));
        if a.cmpge(b).any() {
            return;
        }
        for z in a.z..b.z {
            for y in a.y..b.y {
                let row = (((z - lo.z) as u32 * dims.y + (y - lo.y) as u32) * dims.x) as usize;
                data[row + (a.x - lo.x) as usize..row + (b.x - lo.x) as usize].fill(v);
            }
        }
    };
    for t in &g.tree.root_tiles {
        fill(t.origin, 4096, t.value);
    }
    // Before file version 222 an internal node stored only its tiles' values, in order.
    let compact = g.descriptor.file_version < vdb_rs::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION;
    // (slot, value) of the slots of an internal node that hold a tile, not a child.
    let tile_values = |child_mask: &mut dyn Iterator<Item = bool>, data: &[f32]| -> Vec<(u32, f32)> {
        let mut k = 0;
        let mut out = Vec::new();
        for (idx, child) in child_mask.enumerate() {
            if !child {
                out.push((idx as u32, data.get(if compact { k } else { idx }).copied().unwrap_or(0.0)));
                k += 1;
            }
        }
        out
    };
    for n5 in &g.tree.root_nodes {
        for (idx, v) in tile_values(&mut n5.child_mask.iter().by_vals(), &n5.data) {
            fill(n5.offset_to_global_coord(vdb_rs::Index(idx)).0, 128, v);
        }
        for n4 in n5.nodes.values() {
            for (idx, v) in tile_values(&mut n4.child_mask.iter().by_vals(), &n4.data) {
                fill(n4.offset_to_global_coord(vdb_rs::Index(idx)).0, 8, v);
            }
            for n3 in n4.nodes.values() {
                for (idx, v) in n3.buffer.iter().enumerate() {
                    fill(n3.offset_to_global_coord(vdb_rs::Index(idx as u32)).0, 1, *v);
                }
            }
        }
    }
    data
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn majorant_bounds_the_interpolated_density() {
        let size = UVec3::new(9, 5, 3);
        let values: Vec<f32> = (0..size.x * size.y * size.z).map(|i| ((i * 37) % 11) as f32).collect();
        let g = DensityGrid::from_voxels("t", size, &values, Mat4::IDENTITY).unwrap();
        let mut seed = 1u32;
        for _ in 0..20000 {
            let mut r = || {
                seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
                (seed >> 8) as f32 / (1 << 24) as f32
            };
            let p = glam::Vec3::new(r() * 12.0 - 2.0, r() * 8.0 - 2.0, r() * 6.0 - 2.0);
            let d = g.density(p);
            let q = g.grid_from_world.transform_point3(p);
            let c = (q / g.cell as f32).floor();
            if c.cmplt(glam::Vec3::ZERO).any() || c.cmpge(g.majorant_dims.as_vec3()).any() {
                assert_eq!(d, 0.0, "{p}");
                continue;
            }
            let c = c.as_uvec3();
            let m = g.majorant[((c.z * g.majorant_dims.y + c.y) * g.majorant_dims.x + c.x) as usize];
            assert!(d <= m * (1.0 + 1e-6), "{p}: density {d} above majorant {m}");
        }
        // Voxel values are reproduced at their index points.
        assert_eq!(g.density(glam::Vec3::new(2.0, 3.0, 1.0)), values[((5 + 3) * 9 + 2) as usize]);
    }

    fn asset(f: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/media/grids").join(f)
    }

    /// Bounds for grids without a background (unused by the loader then).
    const NO_MESH: (glam::Vec3, glam::Vec3) = (glam::Vec3::ZERO, glam::Vec3::ZERO);

    #[test]
    fn reads_openvdb_files() {
        let id = DMat4::IDENTITY;
        let load = |f: &str| DensityGrid::load(&asset(f), "density", &id, NO_MESH, "t.gltf: material 'm'");
        for f in ["constant.vdb", "half.vdb"] {
            let g = load(f).unwrap();
            assert_eq!(g.dims, UVec3::splat(18), "{f}");
            // Voxel i sits at x = i / 16: inside 1, half-way into the border 0.5, beyond it 0.
            assert_eq!(g.density(glam::Vec3::splat(7.3 / 16.0)), 1.0, "{f}");
            assert!((g.density(glam::Vec3::new(-0.5 / 16.0, 0.2, 0.2)) - 0.5).abs() < 1e-5, "{f}");
            assert_eq!(g.density(glam::Vec3::new(-1.0 / 16.0, 0.2, 0.2)), 0.0, "{f}");
            assert_eq!(g.density(glam::Vec3::new(0.2, 16.0 / 16.0, 0.2)), 0.0, "{f}");
        }
        // The ramp i / 31 at x = i / 32, moved by a node transform (translation 2 in x).
        let node = DMat4::from_translation(DVec3::new(2.0, 0.0, 0.0));
        let g = DensityGrid::load(&asset("ramp.vdb"), "density", &node, NO_MESH, "w").unwrap();
        let d = g.density(glam::Vec3::new(2.0 + 10.25 / 32.0, 1.5 / 32.0, 2.0 / 32.0));
        assert!((d - 10.25 / 31.0).abs() < 1e-5, "{d}");
        let e = load("vector.vdb").unwrap_err();
        assert!(e.to_string().contains("not a float grid") && e.to_string().contains("t.gltf: material 'm'"), "{e}");
        let e = DensityGrid::load(&asset("constant.vdb"), "smoke", &id, NO_MESH, "t.gltf: material 'm'").unwrap_err();
        assert!(e.to_string().contains("no grid named 'smoke'") && e.to_string().contains("constant.vdb"), "{e}");
        let e = load("missing.vdb").unwrap_err();
        assert!(e.to_string().contains("missing.vdb") && e.to_string().contains("material 'm'"), "{e}");
        let e = load("make_grids.py").unwrap_err();
        assert!(e.to_string().contains("make_grids.py"), "{e}");
        // An active root tile is 4096^3 voxels: refused as too large, not expanded.
        let e = load("root_tile.vdb").unwrap_err();
        assert!(e.to_string().contains("too large") && e.to_string().contains("root_tile.vdb"), "{e}");
    }

    /// Transform maps, half floats, backgrounds and tiles against OpenVDB itself: oracle.json holds
    /// scene points with the density OpenVDB reads from the same file there (make_grids.py). The
    /// tolerance is float rounding: points go through an f32 matrix (index error ~1e-5 voxels) and
    /// neighbouring voxels differ by at most 2, so 1e-4 absolute.
    #[test]
    fn densities_match_openvdb() {
        let oracle: serde_json::Map<String, serde_json::Value> =
            serde_json::from_str(&std::fs::read_to_string(asset("oracle.json")).unwrap()).unwrap();
        assert_eq!(oracle.len(), 6);
        for (file, points) in &oracle {
            // background.vdb fills its medium's mesh, [-0.5, 1]^3 here.
            let mesh = (glam::Vec3::splat(-0.5), glam::Vec3::ONE);
            let g = DensityGrid::load(&asset(file), "density", &DMat4::IDENTITY, mesh, "oracle").unwrap();
            let points = points.as_array().unwrap();
            assert_eq!(points.len(), 100, "{file}");
            let mut worst = 0f32;
            for p in points {
                let p: Vec<f32> = p.as_array().unwrap().iter().map(|v| v.as_f64().unwrap() as f32).collect();
                let d = g.density(glam::Vec3::new(p[0], p[1], p[2]));
                worst = worst.max((d - p[3]).abs());
                assert!((d - p[3]).abs() < 1e-4, "{file}: density {d} at {p:?}, OpenVDB reads {}", p[3]);
            }
            eprintln!("{file}: {} points, worst difference {worst:.1e}", points.len());
        }
    }
}
