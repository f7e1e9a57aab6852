//! Density grids of heterogeneous media (material `extras.medium.density`), read from OpenVDB float
//! grids with the `vdb-rs` crate, following the project's grid convention:
//!
//! - a scene point x maps to the grid's index space by ijk = vdb_index_from_world(N⁻¹ x), N the world
//!   matrix of the node whose mesh carries the material, vdb_index_from_world the inverse of the grid's
//!   own linear transform (vdb-rs reads `UniformScaleMap`, `ScaleTranslateMap` and
//!   `UniformScaleTranslateMap`; other maps are refused by name);
//! - voxel (i, j, k)'s value sits at index point (i, j, k), the density between is the trilinear
//!   interpolation of the 8 surrounding values (OpenVDB's BoxSampler); inactive voxels are 0 (vdb-rs
//!   does not expose the background value, and root-level tiles are not read by it);
//! - the density is 0 outside the active bounding box grown by one voxel (a zero border).
//!
//! On the GPU a grid is a dense f32 array over that padded box, n = imax − imin + 3 per axis, array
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
        if let Some(v) = values.iter().find(|v| !v.is_finite() || **v < 0.0) {
            bail!("{name}: density {v}: densities must be finite and non-negative");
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
        let grid_from_world = Mat4::from_translation(glam::Vec3::ONE) * index_from_world;
        let mut g = DensityGrid {
            name: name.to_string(),
            dims,
            data,
            grid_from_world,
            cell: 1,
            majorant_dims: UVec3::ONE,
            majorant: vec![],
        };
        g.build_majorant(MajorantMode::Grid, 1.0);
        Ok(g)
    }

    /// Read float grid `grid` of the OpenVDB file at `path`, placed by the node matrix `node_world`.
    /// `what` names the glTF file and material for errors.
    pub fn load(path: &Path, grid: &str, node_world: &DMat4, what: &str) -> Result<DensityGrid> {
        let file = path.display();
        let bytes = std::fs::read(path).map_err(|e| anyhow!("{what}: density grid '{file}': {e}"))?;
        // vdb-rs panics on some inputs it does not support (other transform maps, old versions):
        // caught and reported as errors.
        let read = super::gltf_loader::quiet_panics(|| -> Result<_> {
            let mut reader = vdb_rs::VdbReader::new(std::io::Cursor::new(&bytes))
                .map_err(|e| anyhow!("not an OpenVDB file vdb-rs reads ({e})"))?;
            let Some(desc) = reader.grid_descriptors.get(grid) else {
                let mut names = reader.available_grids();
                names.sort();
                bail!("no grid named '{grid}' (grids: {})", names.join(", "));
            };
            if !desc.grid_type.starts_with("Tree_float_") {
                bail!("grid '{grid}' is a {} grid, not a float grid", desc.grid_type);
            }
            let half = desc.meta_data.is_half_float();
            let g = reader.read_grid::<f32>(grid).map_err(|e| match half {
                // (vdb-rs 0.6 runs past the end of such files written by OpenVDB 10: UnexpectedEof. Its read of
                // the inactive values, 4 bytes, matches OpenVDB's writer as far as we know; cause not found.)
                true => anyhow!(
                    "grid '{grid}' is stored as half floats (saveFloatAsHalf), which vdb-rs 0.6 does not read ({e:?}); save it with full floats"
                ),
                false => anyhow!("grid '{grid}': {e:?}"),
            })?;
            let mut voxels = Vec::new();
            for (p, v, level) in g.iter() {
                let size = level.scale() as i32;
                let o = glam::IVec3::new(p.x as i32, p.y as i32, p.z as i32);
                for dz in 0..size {
                    for dy in 0..size {
                        for dx in 0..size {
                            voxels.push((o + glam::IVec3::new(dx, dy, dz), v));
                        }
                    }
                }
            }
            let (scale, translation) = match g.transform {
                vdb_rs::Map::UniformScaleMap { scale_values: s, .. } => ([s.x, s.y, s.z], [0.0; 3]),
                vdb_rs::Map::ScaleTranslateMap { scale_values: s, translation: t, .. } => {
                    ([s.x, s.y, s.z], [t.x, t.y, t.z])
                }
            };
            Ok((voxels, scale, translation))
        })
        .map_err(|p| anyhow!("{what}: density grid '{file}': vdb-rs could not read it ({p})"))?
        .map_err(|e| anyhow!("{what}: density grid '{file}': {e}"))?;
        let (voxels, scale, translation) = read;
        if voxels.is_empty() {
            bail!("{what}: density grid '{file}': grid '{grid}' has no active voxels");
        }
        let scale = DVec3::from(scale);
        if !(scale.is_finite() && scale.abs().min_element() > 0.0) {
            bail!("{what}: density grid '{file}': grid '{grid}' has a degenerate voxel size {scale}");
        }
        let mut lo = glam::IVec3::MAX;
        let mut hi = glam::IVec3::MIN;
        for (p, _) in &voxels {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let size = (hi - lo + 1).as_uvec3();
        let count = size.x as u64 * size.y as u64 * size.z as u64;
        if count > 1 << 28 {
            bail!("{what}: density grid '{file}': active bounds {size} ({count} voxels) are too large");
        }
        let mut values = vec![0f32; count as usize];
        for (p, v) in &voxels {
            let q = (*p - lo).as_uvec3();
            values[((q.z * size.y + q.y) * size.x + q.x) as usize] = *v;
        }
        // index = (N^-1 x - translation) / scale, then shifted so that voxel lo is element 0 of the box.
        let vdb_world_from_index = DMat4::from_translation(DVec3::from(translation)) * DMat4::from_scale(scale);
        let index_from_world =
            DMat4::from_translation(-lo.as_dvec3()) * vdb_world_from_index.inverse() * node_world.inverse();
        if !index_from_world.is_finite() {
            bail!("{what}: density grid '{file}': the node's transform is not invertible");
        }
        DensityGrid::from_voxels(&format!("{file}"), size, &values, index_from_world.as_mat4())
            .map_err(|e| anyhow!("{what}: {e}"))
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

    #[test]
    fn reads_openvdb_files() {
        let id = DMat4::IDENTITY;
        // Half floats: vdb-rs 0.6 fails on OpenVDB 10's files (a clear error).
        let e = DensityGrid::load(&asset("half.vdb"), "density", &id, "t.gltf: material 'm'").unwrap_err();
        assert!(e.to_string().contains("half floats") && e.to_string().contains("half.vdb"), "{e}");
        {
            let f = "constant.vdb";
            let g = DensityGrid::load(&asset(f), "density", &id, "t.gltf: material 'm'").unwrap();
            assert_eq!(g.dims, UVec3::splat(18), "{f}");
            // Voxel i sits at x = i / 16: inside 1, half-way into the border 0.5, beyond it 0.
            assert_eq!(g.density(glam::Vec3::splat(7.3 / 16.0)), 1.0, "{f}");
            assert!((g.density(glam::Vec3::new(-0.5 / 16.0, 0.2, 0.2)) - 0.5).abs() < 1e-5, "{f}");
            assert_eq!(g.density(glam::Vec3::new(-1.0 / 16.0, 0.2, 0.2)), 0.0, "{f}");
            assert_eq!(g.density(glam::Vec3::new(0.2, 16.0 / 16.0, 0.2)), 0.0, "{f}");
        }
        // The ramp i / 31 at x = i / 32, moved by a node transform (translation 2 in x).
        let node = DMat4::from_translation(DVec3::new(2.0, 0.0, 0.0));
        let g = DensityGrid::load(&asset("ramp.vdb"), "density", &node, "w").unwrap();
        let d = g.density(glam::Vec3::new(2.0 + 10.25 / 32.0, 1.5 / 32.0, 2.0 / 32.0));
        assert!((d - 10.25 / 31.0).abs() < 1e-5, "{d}");
        let e = DensityGrid::load(&asset("vector.vdb"), "density", &id, "t.gltf: material 'm'").unwrap_err();
        assert!(e.to_string().contains("not a float grid") && e.to_string().contains("t.gltf: material 'm'"), "{e}");
        let e = DensityGrid::load(&asset("constant.vdb"), "smoke", &id, "t.gltf: material 'm'").unwrap_err();
        assert!(e.to_string().contains("no grid named 'smoke'") && e.to_string().contains("constant.vdb"), "{e}");
        let e = DensityGrid::load(&asset("missing.vdb"), "density", &id, "t.gltf: material 'm'").unwrap_err();
        assert!(e.to_string().contains("missing.vdb") && e.to_string().contains("material 'm'"), "{e}");
        let e = DensityGrid::load(&asset("make_grids.py"), "density", &id, "t.gltf: material 'm'").unwrap_err();
        assert!(e.to_string().contains("make_grids.py"), "{e}");
    }
}
