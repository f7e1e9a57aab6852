//! Density grids of heterogeneous media: `extras.medium.density` of each material, read from its
//! OpenVDB file and placed by the one node whose mesh carries the material.

use std::path::Path;

use anyhow::{bail, Result};
use glam::DMat4;

use crate::scene::density_grid::DensityGrid;
use crate::scene::medium::parse_density_extras;
use crate::scene::{triangle_bounds, MaterialGrid, Triangle};

pub(super) fn load_density_grids(
    name: &str,
    doc: &gltf::Document,
    base_dir: Option<&Path>,
    material_nodes: &[Vec<DMat4>],
    triangles: &[Triangle],
) -> Result<Vec<MaterialGrid>> {
    let mut grids = Vec::new();
    for m in doc.materials() {
        let index = m.index().unwrap_or(0);
        let what = match m.name() {
            Some(s) => format!("{name}: material '{s}'"),
            None => format!("{name}: material {index}"),
        };
        let Some(spec) = parse_density_extras(m.extras().as_deref().map(|r| r.get()), &what)? else { continue };
        let nodes = material_nodes.get(index).map(Vec::as_slice).unwrap_or(&[]);
        let world = match nodes {
            [] => continue, // no mesh uses the material: nothing to fill
            [w] => w,
            _ => bail!(
                "{what}: extras.medium.density: the material is used by {} nodes with different transforms; a density grid is placed by one node",
                nodes.len()
            ),
        };
        let Some(dir) = base_dir else {
            bail!(
                "{what}: extras.medium.density: '{}' is relative to the glTF file, which has no directory here",
                spec.uri
            );
        };
        let uri = urlencoding::decode(&spec.uri).map(|u| u.into_owned()).unwrap_or(spec.uri.clone());
        // The bounding mesh: the triangles with this material.
        let mesh = triangle_bounds(triangles.iter().filter(|t| t.material == index as u32));
        let grid = DensityGrid::load(&dir.join(uri), &spec.grid, world, mesh, &what)?;
        grids.push(MaterialGrid { material: index as u32, grid });
    }
    Ok(grids)
}
