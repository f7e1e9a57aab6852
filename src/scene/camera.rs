//! Pinhole cameras: a glTF perspective camera, or an automatic one framing the scene bounds.
//! Conventions (as the Mitsuba reference): the vertical fov is glTF's yfov whatever the film's aspect;
//! the horizontal follows the film (tan_x = tan_y * W / H).

use glam::{DMat4, Vec3};

/// What the shader needs: origin, right * tan(fov_x/2), up * tan(fov_y/2), unit forward.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraFrame {
    pub origin: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    pub forward: Vec3,
}

#[derive(Clone, Debug)]
pub struct PerspectiveCamera {
    pub eye: Vec3,
    pub forward: Vec3,
    pub up: Vec3,
    /// Vertical field of view, radians.
    pub yfov: f32,
    /// e.g. "glTF node 8 'camera' (perspective camera 0 of 1)"
    pub source: String,
}

impl PerspectiveCamera {
    /// From a glTF camera node's world transform: the camera looks down its local -z, +y up.
    pub fn from_world(world: &DMat4, yfov: f32, source: String) -> PerspectiveCamera {
        let eye = world.transform_point3(glam::DVec3::ZERO).as_vec3();
        let forward = world.transform_vector3(glam::DVec3::NEG_Z).normalize().as_vec3();
        let up = world.transform_vector3(glam::DVec3::Y).normalize().as_vec3();
        PerspectiveCamera { eye, forward, up, yfov, source }
    }

    pub fn look_at(eye: Vec3, target: Vec3, up: Vec3, yfov: f32, source: String) -> PerspectiveCamera {
        PerspectiveCamera { eye, forward: (target - eye).normalize(), up, yfov, source }
    }

    pub fn frame(&self, width: u32, height: u32) -> CameraFrame {
        let f = self.forward.normalize();
        let r = f.cross(self.up).normalize();
        let u = r.cross(f);
        let ty = (0.5 * self.yfov).tan();
        let tx = ty * width as f32 / height as f32;
        CameraFrame { origin: self.eye, right: r * tx, up: u * ty, forward: f }
    }
}

/// The automatic camera of the reference converter (`gltf2mitsuba.py`): yfov 45 degrees, looking at the
/// bounds' centre from direction (1, 1, 2), far enough that the bounding sphere fits the film.
pub fn frame_bounds(min: Vec3, max: Vec3, width: u32, height: u32) -> (CameraFrame, String) {
    let yfov = 45f32.to_radians();
    let center = 0.5 * (min + max);
    let radius = (0.5 * (max - min).length()).max(1e-6);
    let half_y = 0.5 * yfov;
    let half_x = (half_y.tan() * width as f32 / height as f32).atan();
    let dist = radius / half_x.min(half_y).sin();
    let view_dir = Vec3::new(1.0, 1.0, 2.0).normalize();
    let eye = center + dist * view_dir;
    let source = format!(
        "automatic camera (the scene has none): framing bounds centre ({:.4}, {:.4}, {:.4}), radius {:.4}, from direction (1, 1, 2), yfov 45 deg",
        center.x, center.y, center.z, radius
    );
    let cam = PerspectiveCamera::look_at(eye, center, Vec3::Y, yfov, source.clone());
    (cam.frame(width, height), source)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_camera_frame() {
        // The reference: tan(fov/2) = 0.3571434 on a square film, looking down -z from (0,0,3.9).
        let c = PerspectiveCamera::look_at(Vec3::new(0.0, 0.0, 3.9), Vec3::ZERO, Vec3::Y, 0.686049, String::new());
        let f = c.frame(256, 256);
        assert!((f.up.y - 0.3571434).abs() < 1e-6);
        assert!((f.right.x - 0.3571434).abs() < 1e-6, "image right must be world +x");
        assert!((f.forward.z + 1.0).abs() < 1e-6);
        let wide = c.frame(512, 256);
        assert!((wide.right.x - 2.0 * 0.3571434).abs() < 1e-6, "yfov is kept, horizontal follows the film");
    }
}
