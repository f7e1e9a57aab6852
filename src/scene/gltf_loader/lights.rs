//! Lights: KHR_lights_punctual point, spot and directional lights placed by their nodes.
//!
//! Units as the Mitsuba peer (1 cd = 1 W/sr, 1 lux = 1 W/m^2): intensity = colour x intensity. The
//! light sits at the node's world translation and points down the node's world -Z; the node's scale
//! changes neither intensity nor range (the spec: "all properties of the light are unaffected").
//! Bad values are errors naming the light: a negative or non-finite colour, intensity or range, a spot
//! without its `spot` object or with cone angles outside 0 <= inner <= outer <= pi/2. (An unknown
//! `type` is already refused by the glTF parser, which names the field.)

use anyhow::{bail, Result};
use glam::{DMat4, DVec3, Vec3};

use crate::scene::{LightKind, PunctualLight};

#[derive(Default)]
pub(super) struct Lights {
    pub(super) lights: Vec<PunctualLight>,
}

impl Lights {
    pub(super) fn visit_node(
        &mut self,
        name: &str,
        doc: &gltf::Document,
        node: &gltf::Node,
        world: &DMat4,
    ) -> Result<()> {
        let Some(light) = node.light() else { return Ok(()) };
        let i = light.index();
        let what = match light.name() {
            Some(n) => format!("light {i} '{n}' (node {})", node.index()),
            None => format!("light {i} (node {})", node.index()),
        };
        let json = doc
            .as_json()
            .extensions
            .as_ref()
            .and_then(|e| e.khr_lights_punctual.as_ref())
            .and_then(|k| k.lights.get(i));
        let Some(json) = json else { bail!("{name}: {what}: the light is not in KHR_lights_punctual.lights") };
        use gltf::json::extensions::scene::khr_lights_punctual::Type;
        use gltf::json::validation::Checked;
        let kind = match (&json.type_, &json.spot) {
            (Checked::Valid(Type::Point), _) => LightKind::Point,
            (Checked::Valid(Type::Directional), _) => LightKind::Directional,
            (Checked::Valid(Type::Spot), Some(spot)) => {
                let (inner, outer) = (spot.inner_cone_angle, spot.outer_cone_angle);
                if !(inner >= 0.0 && inner <= outer && outer <= std::f32::consts::FRAC_PI_2) {
                    bail!(
                        "{name}: {what}: spot cone angles innerConeAngle {inner} and outerConeAngle {outer} must satisfy 0 <= inner <= outer <= pi/2"
                    );
                }
                LightKind::Spot { cos_inner: inner.cos(), cos_outer: outer.cos() }
            }
            (Checked::Valid(Type::Spot), None) => bail!("{name}: {what}: a spot light without its 'spot' object"),
            (Checked::Invalid, _) => bail!("{name}: {what}: unknown light type"),
        };
        let colour = Vec3::from(light.color());
        let intensity = light.intensity();
        if !(colour.is_finite() && colour.min_element() >= 0.0) {
            bail!("{name}: {what}: color {:?} has a negative or non-finite component", colour.to_array());
        }
        if !(intensity.is_finite() && intensity >= 0.0) {
            bail!("{name}: {what}: intensity {intensity} is negative or not finite");
        }
        let range = light.range();
        if let Some(r) = range {
            if !(r.is_finite() && r > 0.0) {
                bail!("{name}: {what}: range {r} must be positive and finite (leave it out for no range)");
            }
        }
        let position = world.transform_point3(DVec3::ZERO);
        let direction = world.transform_vector3(DVec3::NEG_Z).normalize_or_zero();
        if !position.is_finite() || direction == DVec3::ZERO {
            bail!("{name}: {what}: the node transform is degenerate (no direction for the light)");
        }
        self.lights.push(PunctualLight {
            kind,
            position: position.as_vec3(),
            direction: direction.as_vec3(),
            intensity: colour * intensity,
            range: match kind {
                LightKind::Directional => None, // the spec: range does not apply to directional lights
                _ => range,
            },
            source: what,
        });
        Ok(())
    }
}
