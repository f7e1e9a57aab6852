//! Lights: KHR_lights_punctual.

use super::Warnings;

/// KHR_lights_punctual lights are not rendered yet: one warning line.
pub(super) fn warn_unsupported(doc: &gltf::Document, warnings: &mut Warnings) {
    if doc.lights().map(|l| l.count() > 0).unwrap_or(false) {
        warnings.add("KHR_lights_punctual lights are not supported yet and are ignored", "lights");
    }
}
