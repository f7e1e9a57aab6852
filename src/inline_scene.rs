//! The scene data a tiny scene's kernel is compiled with (`Feature::InlineTriangles`): on CPU devices,
//! a scene of at most `Limits::inline_triangles_max` triangles is traced without a hierarchy, every
//! triangle tested with its data as constants of the kernel (shaders/bvh/inline.glsl), and, where the
//! tables are small, its materials and light-sampling records are compiled in as well
//! (shaders/common/bindings.glsl, shaders/lights/emitters.glsl): a read of them at a per-lane index
//! becomes a select per entry, where a texel fetch is eight scalar loads and a transpose on lavapipe
//! (README "Speed: Tiny scenes"). Each list is an X-macro body that the kernel expands with its own
//! macro; every value is written as its exact bits, so the kernel computes with the uploaded data to
//! the bit (the buffers stay bound, for the kernels compiled without the lists).

use crate::gpu_types::{GpuEmitter, GpuMaterial};

/// Materials compiled in up to this many (each read is a select per material).
pub const INLINE_MATERIALS_MAX: usize = 8;
/// Light-sampling records (and their triangles) compiled in up to this many.
pub const INLINE_EMITTERS_MAX: usize = 8;

/// The lists a tiny scene's kernel is compiled with.
#[derive(Clone, Debug)]
pub struct InlineScene {
    /// `T(slot, v0, e1, e2)` per triangle (its first BVH slot, in slot order).
    pub triangles: String,
    /// `M(material, texel, bits)` per material texel, or None above [`INLINE_MATERIALS_MAX`].
    pub materials: Option<String>,
    /// `E(record, bits)` per light-sampling record and `T(slot, material, v0, e1, e2)` per emissive
    /// triangle they name, or None above [`INLINE_EMITTERS_MAX`] (or without records).
    pub emitters: Option<(String, String)>,
}

impl InlineScene {
    /// `texels`: the uploaded triangle texels (`3 slot..3 slot + 3`: xyz = v0, e1 = v0 - v1,
    /// e2 = v2 - v0; w of the first = the material index); `first_slots`: each scene triangle's first
    /// BVH slot.
    pub fn new(texels: &[[f32; 4]], first_slots: &[u32], materials: &[GpuMaterial], emitters: &[GpuEmitter]) -> Self {
        let mut slots: Vec<u32> = first_slots.iter().copied().filter(|&s| s != u32::MAX).collect();
        slots.sort_unstable();
        let triangle = |slot: u32| {
            let t = &texels[3 * slot as usize..3 * slot as usize + 3];
            format!("{},{},{}", vec3(&t[0]), vec3(&t[1]), vec3(&t[2]))
        };
        let triangles = slots.iter().map(|&s| format!("T({s}u,{}) ", triangle(s))).collect();
        let materials = (materials.len() <= INLINE_MATERIALS_MAX).then(|| {
            let mut out = String::new();
            for (m, material) in materials.iter().enumerate() {
                let words: &[u32] = bytemuck::cast_slice(std::slice::from_ref(material));
                for (k, w) in words.chunks_exact(4).enumerate() {
                    out.push_str(&format!("M({m}u,{k}u,{}) ", uvec4(w)));
                }
            }
            out
        });
        let emitters = (!emitters.is_empty() && emitters.len() <= INLINE_EMITTERS_MAX).then(|| {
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
        let mut d = vec![("BVH_INLINE_TRIANGLES(T)".to_string(), self.triangles.clone())];
        if let Some(m) = &self.materials {
            d.push(("SCENE_INLINE_MATERIALS(M)".to_string(), m.clone()));
        }
        if let Some((records, triangles)) = &self.emitters {
            d.push(("SCENE_INLINE_EMITTERS(E)".to_string(), records.clone()));
            d.push(("SCENE_INLINE_EMITTER_TRIANGLES(T)".to_string(), triangles.clone()));
        }
        d
    }

    /// What is compiled in beside the triangles, for `--verbose`.
    pub fn describe(&self) -> String {
        match (self.materials.is_some(), self.emitters.is_some()) {
            (true, true) => "materials and light-sampling records too",
            (true, false) => "materials too",
            (false, true) => "light-sampling records too",
            (false, false) => "materials and light records read from buffers",
        }
        .to_string()
    }
}

fn vec3(v: &[f32; 4]) -> String {
    format!("uintBitsToFloat(uvec3({}u,{}u,{}u))", v[0].to_bits(), v[1].to_bits(), v[2].to_bits())
}

fn uvec4(w: &[u32]) -> String {
    format!("uvec4({}u,{}u,{}u,{}u)", w[0], w[1], w[2], w[3])
}
