//! Cameras: the perspective cameras of the node tree in depth-first order, and the one `--camera`
//! chooses.

use anyhow::{bail, Result};
use glam::DMat4;

use super::{LoadOptions, Warnings};
use crate::scene::PerspectiveCamera;

#[derive(Default)]
pub(super) struct Cameras {
    /// The perspective cameras, in depth-first node order.
    cameras: Vec<PerspectiveCamera>,
    /// Cameras of every projection.
    count: usize,
}

impl Cameras {
    pub(super) fn visit_node(
        &mut self,
        name: &str,
        node: &gltf::Node,
        world: &DMat4,
        warnings: &mut Warnings,
    ) -> Result<()> {
        let Some(cam) = node.camera() else { return Ok(()) };
        self.count += 1;
        match cam.projection() {
            gltf::camera::Projection::Perspective(p) => {
                let i = self.cameras.len();
                let src = format!(
                    "glTF node {} '{}' camera {} (perspective camera {i} in depth-first order)",
                    node.index(),
                    node.name().unwrap_or(""),
                    cam.index()
                );
                if !(p.yfov() > 0.0 && p.yfov() < std::f32::consts::PI) {
                    bail!("{name}: camera {} has an invalid yfov {}", cam.index(), p.yfov());
                }
                self.cameras.push(PerspectiveCamera::from_world(world, p.yfov(), src));
            }
            gltf::camera::Projection::Orthographic(_) => {
                warnings
                    .add("orthographic cameras are not supported and are skipped", format!("camera {}", cam.index()));
            }
        }
        Ok(())
    }

    /// `--camera N`'s camera, else the first one (None: the scene has none, frame the bounds).
    pub(super) fn choose(mut self, name: &str, opts: &LoadOptions) -> Result<Option<PerspectiveCamera>> {
        Ok(match opts.camera {
            Some(i) if i >= self.cameras.len() => {
                bail!(
                    "{name}: --camera {i}: the scene has {} perspective camera(s) ({} cameras in all)",
                    self.cameras.len(),
                    self.count
                )
            }
            Some(i) => Some(self.cameras.swap_remove(i)),
            None if self.cameras.is_empty() => None,
            None => Some(self.cameras.swap_remove(0)),
        })
    }
}
