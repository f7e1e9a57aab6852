//! Materials: glTF metallic-roughness and the KHR_materials_* extensions ashlight renders, their
//! texture slots decoded through the [`TextureCache`].

use std::path::Path;

use anyhow::{anyhow, bail, Result};
use glam::Vec3;

use super::textures::TextureCache;
use super::Warnings;
use crate::scene::volume_scatter::{VolumeScatter, EXTENSION as VOLUME_SCATTER};
use crate::scene::{Material, Medium, TextureRef};

/// The document's materials in glTF order (the default material is appended later, when used).
pub(super) fn load_materials(
    name: &str,
    doc: &gltf::Document,
    base_dir: Option<&Path>,
    buffers: &[gltf::buffer::Data],
    textures: &mut TextureCache,
    warnings: &mut Warnings,
) -> Result<Vec<Material>> {
    let mut materials: Vec<Material> = Vec::new();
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
            let index = textures.index(name, base_dir, buffers, &info.texture(), srgb)?;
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
                let index = textures.index(name, base_dir, buffers, &nt.texture(), false)?;
                (Some(TextureRef { texture: index, transform: TextureRef::IDENTITY }), nt.scale())
            }
        };
        let explicit = crate::scene::medium::parse_medium_extras(
            m.extras().as_deref().map(|r| r.get()),
            &format!("{name}: {mname}"),
        )?;
        let medium = volume_scatter_medium(name, &mname, &m, explicit, attenuation, thin_walled, warnings)?;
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
    Ok(materials)
}

/// The material's medium: explicit `extras.medium` (which takes precedence), else the scattering
/// medium of `KHR_materials_volume_scatter` on its `KHR_materials_volume` (src/scene/volume_scatter.rs;
/// `sigma_t` is that volume's -ln(c)/d), else none. The extension is validated even when overridden.
fn volume_scatter_medium(
    name: &str,
    mname: &str,
    m: &gltf::Material,
    explicit: Option<Medium>,
    sigma_t: Vec3,
    thin_walled: bool,
    warnings: &mut Warnings,
) -> Result<Option<Medium>> {
    let Some(v) = m.extension_value(VOLUME_SCATTER) else { return Ok(explicit) };
    let vs = VolumeScatter::parse(v).map_err(|e| anyhow!("{name}: {mname}: {VOLUME_SCATTER}: {e}"))?;
    for key in &vs.unknown_keys {
        warnings.add(&format!("{VOLUME_SCATTER}: unknown key '{key}' is ignored"), mname);
    }
    if explicit.is_some() {
        warnings.add(&format!("{VOLUME_SCATTER} is overridden by extras.medium"), mname);
        return Ok(explicit);
    }
    if vs.has_texture {
        warnings.add(
            &format!("{VOLUME_SCATTER} multiscatterColorTexture is not supported yet: the factor alone is used"),
            mname,
        );
    }
    if m.volume().is_none() || thin_walled {
        warnings.add(
            &format!(
                "{VOLUME_SCATTER} needs a KHR_materials_volume with thicknessFactor > 0 (a thin-walled material has no volume): ignored"
            ),
            mname,
        );
        return Ok(None);
    }
    // No extinction (attenuationDistance infinite, or attenuationColor 1): a clear interior, as without it.
    Ok((sigma_t.max_element() > 0.0).then(|| vs.medium(sigma_t)))
}
