//! The scene data a kernel is compiled with, on CPU devices (README "Speed: Tiny scenes"): a scene of
//! at most `Limits::inline_triangles_max` triangles is traced without a hierarchy, every triangle
//! tested with its data as constants of the kernel (`Feature::InlineTriangles`,
//! shaders/bvh/inline.glsl); and, in any scene where they are few (`Limits::inline_tables`), the
//! materials and the light-sampling records are compiled in (shaders/common/bindings.glsl,
//! shaders/lights/emitters.glsl): a read of them at a per-lane index becomes a select per entry, where
//! a texel fetch is eight scalar loads and a transpose on lavapipe. Each list is an X-macro body that
//! the kernel expands with its own macro; every value is written as its exact bits, so the kernel
//! computes with the uploaded data to the bit (the buffers stay bound, for the kernels compiled
//! without the lists).

use crate::gpu_types::{GpuEmitter, GpuMaterial};

/// Materials compiled in up to this many (each read is a select per material).
pub const INLINE_MATERIALS_MAX: usize = 8;
/// Light-sampling records (and their triangles) compiled in up to this many.
pub const INLINE_EMITTERS_MAX: usize = 8;

/// The lists a scene's kernel is compiled with (all None: it reads everything from buffers).
#[derive(Clone, Debug, Default)]
pub struct InlineScene {
    /// The inline traversal's `T(slot, v0, e1, e2)` per triangle (its first BVH slot, in slot order).
    pub triangles: Option<String>,
    /// `M(material, texel, bits)` per material texel, or None above [`INLINE_MATERIALS_MAX`].
    pub materials: Option<String>,
    /// `E(record, bits)` per light-sampling record and `T(slot, material, v0, e1, e2)` per emissive
    /// triangle they name, or None above [`INLINE_EMITTERS_MAX`] (or without records).
    pub emitters: Option<(String, String)>,
}

impl InlineScene {
    /// `texels`: the uploaded triangle texels (`3 slot..3 slot + 3`: xyz = v0, e1 = v0 - v1,
    /// e2 = v2 - v0; w of the first = the material index); `first_slots`: each scene triangle's first
    /// BVH slot, given where the triangles are to be compiled in; `tables`: whether the materials and
    /// light records may be (each where there are few enough).
    pub fn new(
        texels: &[[f32; 4]],
        first_slots: Option<&[u32]>,
        materials: &[GpuMaterial],
        emitters: &[GpuEmitter],
        tables: bool,
    ) -> Self {
        let triangle = |slot: u32| {
            let t = &texels[3 * slot as usize..3 * slot as usize + 3];
            format!("{},{},{}", vec3(&t[0]), vec3(&t[1]), vec3(&t[2]))
        };
        let triangles = first_slots.map(|first| {
            let mut slots: Vec<u32> = first.iter().copied().filter(|&s| s != u32::MAX).collect();
            slots.sort_unstable();
            slots.iter().map(|&s| format!("T({s}u,{}) ", triangle(s))).collect()
        });
        let materials = (tables && materials.len() <= INLINE_MATERIALS_MAX).then(|| {
            let mut out = String::new();
            for (m, material) in materials.iter().enumerate() {
                let words: &[u32] = bytemuck::cast_slice(std::slice::from_ref(material));
                for (k, w) in words.chunks_exact(4).enumerate() {
                    out.push_str(&format!("M({m}u,{k}u,{}) ", uvec4(w)));
                }
            }
            out
        });
        let emitters = (tables && !emitters.is_empty() && emitters.len() <= INLINE_EMITTERS_MAX).then(|| {
            let records = emitters
                .iter()
                .enumerate()
                .map(|(i, e)| format!("E({i}u,{}) ", uvec4(bytemuck::cast_slice(std::slice::from_ref(e)))))
                .collect();
            // The triangles of the triangle records (kind 0: the slot itself), once each.
            let mut tris: Vec<u32> =
                emitters.iter().filter(|e| e.tri >> crate::gpu_types::EMITTER_KIND_SHIFT == 0).map(|e| e.tri).collect();
            tris.sort_unstable();
            tris.dedup();
            let triangles = tris
                .iter()
                .map(|&s| format!("T({s}u,{}u,{}) ", texels[3 * s as usize][3].to_bits(), triangle(s)))
                .collect();
            (records, triangles)
        });
        InlineScene { triangles, materials, emitters }
    }

    /// The kernel's defines for the lists (beside `FEATURE_INLINE_TRIANGLES`).
    pub fn defines(&self) -> Vec<(String, String)> {
        let mut d = Vec::new();
        if let Some(t) = &self.triangles {
            d.push(("BVH_INLINE_TRIANGLES(T)".to_string(), t.clone()));
        }
        if let Some(m) = &self.materials {
            d.push(("SCENE_INLINE_MATERIALS(M)".to_string(), m.clone()));
        }
        if let Some((records, triangles)) = &self.emitters {
            d.push(("SCENE_INLINE_EMITTERS(E)".to_string(), records.clone()));
            d.push(("SCENE_INLINE_EMITTER_TRIANGLES(T)".to_string(), triangles.clone()));
        }
        d
    }

    /// What is compiled in, for `--verbose` and `bench`: "triangles", "materials", "light records".
    pub fn parts(&self) -> Vec<&'static str> {
        [
            (self.triangles.is_some(), "triangles"),
            (self.materials.is_some(), "materials"),
            (self.emitters.is_some(), "light records"),
        ]
        .into_iter()
        .filter_map(|(on, name)| on.then_some(name))
        .collect()
    }
}

fn vec3(v: &[f32; 4]) -> String {
    format!("uintBitsToFloat(uvec3({}u,{}u,{}u))", v[0].to_bits(), v[1].to_bits(), v[2].to_bits())
}

fn uvec4(w: &[u32]) -> String {
    format!("uvec4({}u,{}u,{}u,{}u)", w[0], w[1], w[2], w[3])
}
