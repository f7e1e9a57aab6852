//! The acceleration structure: an obvhs CWBVH over all world-space triangles. Triangles are reordered
//! by `primitive_indices`, so a leaf's triangle offset indexes the uploaded triangle array directly.
//! obvhs's own CPU traversal is the GPU traversal's twin in tests.
//!
//! Built with spatial splits (obvhs `pre_split`): a triangle much larger than the scene's average is
//! given several tight boxes, one BVH reference each, so rays that pass near a large wall or floor
//! no longer enter its one loose box. Each reference is a slot of its own in the uploaded arrays (a
//! CWBVH leaf addresses its triangles as a contiguous range), so such a triangle is stored once per
//! slot; everything that counts triangles as lights uses its first slot only (`first_slots`).

use std::time::{Duration, Instant};

use glam::Vec3A;
use obvhs::cwbvh::{builder::build_cwbvh_from_tris, CwBvh};
use obvhs::ray::{Ray, RayHit};
use obvhs::BvhBuildParams;

use crate::scene::Triangle;

pub struct SceneBvh {
    pub cwbvh: CwBvh,
    /// `order[slot]` = index of the scene triangle stored at BVH slot `slot`. A triangle that spatial
    /// splits gave several references has several slots.
    pub order: Vec<u32>,
    /// obvhs triangles in BVH order (for the CPU twin traversal).
    pub tris: Vec<obvhs::triangle::Triangle>,
    pub build_time: Duration,
}

/// Whether `bvh_trace`'s `skip` (the slot a ray leaves from, and a mask in which bit j names slot
/// skip[0] + j - 16) names BVH slot `slot`.
pub fn skip_names(skip: [u32; 2], slot: u32) -> bool {
    let j = slot as i64 - skip[0] as i64 + 16;
    (0..32).contains(&j) && skip[1] & (1 << j) != 0
}

impl SceneBvh {
    pub fn build(triangles: &[Triangle]) -> SceneBvh {
        let t0 = Instant::now();
        let input: Vec<obvhs::triangle::Triangle> = triangles
            .iter()
            .map(|t| obvhs::triangle::Triangle { v0: t.p[0].into(), v1: t.p[1].into(), v2: t.p[2].into() })
            .collect();
        let mut core = Duration::ZERO;
        let params = BvhBuildParams { pre_split: true, ..BvhBuildParams::medium_build() };
        let cwbvh = build_cwbvh_from_tris(&input, params, &mut core);
        let order = cwbvh.primitive_indices.clone();
        let tris = order.iter().map(|&i| input[i as usize]).collect();
        SceneBvh { cwbvh, order, tris, build_time: t0.elapsed() }
    }

    /// For each scene triangle, the first slot that holds it: the one light tables refer to (a triangle
    /// is one emitter however many references spatial splits gave it).
    pub fn first_slots(&self, triangle_count: usize) -> Vec<u32> {
        first_slots(&self.order, triangle_count)
    }

    /// CPU closest hit: (t, BVH slot) or None.
    pub fn closest_hit_cpu(&self, origin: Vec3A, dir: Vec3A, tmin: f32, tmax: f32) -> Option<(f32, u32)> {
        self.closest_hit_cpu_except(origin, dir, tmin, tmax, [u32::MAX, 0])
    }

    /// CPU closest hit among the BVH slots that `skip` does not name (the twin of `bvh_trace`'s
    /// `skip`: bit j of skip[1] names slot skip[0] + j - 16).
    pub fn closest_hit_cpu_except(
        &self,
        origin: Vec3A,
        dir: Vec3A,
        tmin: f32,
        tmax: f32,
        skip: [u32; 2],
    ) -> Option<(f32, u32)> {
        let ray = Ray::new(origin, dir, tmin, tmax);
        let mut hit = RayHit::none();
        let intersect =
            |r: &Ray, id: usize| if skip_names(skip, id as u32) { f32::INFINITY } else { self.tris[id].intersect(r) };
        if self.cwbvh.ray_traverse(ray, &mut hit, intersect) {
            Some((hit.t, hit.primitive_id))
        } else {
            None
        }
    }

    /// For each BVH slot s, the slots near it whose triangles lie exactly in its triangle's plane, which
    /// a ray leaving s cannot hit (`bvh_trace`'s `skip`): bit j stands for slot s + j - 16, and bit 16,
    /// s itself, is always set. Only planes normal to an axis count, where "exactly" is an equality
    /// of f32 coordinates (all six vertices share the coordinate along that axis): the walls and
    /// floors of interiors, where a ray leaving one triangle of a quad would otherwise test the other,
    /// since both sit in one leaf. (A node's triangles span up to 24 slots: a mate outside the window
    /// of 32 is left out, which costs only its test.)
    pub fn coplanar_masks(&self) -> Vec<u32> {
        // Each slot's axis-normal plane (axis, coordinate), once: the windows overlap 32 times.
        let planes: Vec<Option<(usize, f32)>> = self
            .tris
            .iter()
            .map(|t| (0..3).find(|&k| t.v0[k] == t.v1[k] && t.v1[k] == t.v2[k]).map(|k| (k, t.v0[k])))
            .collect();
        let n = planes.len();
        (0..n)
            .map(|s| {
                let mut mask = 1u32 << 16;
                if planes[s].is_some() {
                    for j in s.saturating_sub(16)..(s + 16).min(n) {
                        if j != s && planes[j] == planes[s] {
                            mask |= 1 << (j + 16 - s);
                        }
                    }
                }
                mask
            })
            .collect()
    }

    /// Node bytes exactly as obvhs lays them out (80 bytes each).
    pub fn node_bytes(&self) -> &[u8] {
        bytemuck::cast_slice(&self.cwbvh.nodes)
    }
}

/// For each of `triangle_count` scene triangles, the first slot of `order` holding it (u32::MAX for
/// none).
pub fn first_slots(order: &[u32], triangle_count: usize) -> Vec<u32> {
    let mut first = vec![u32::MAX; triangle_count];
    for (slot, &orig) in order.iter().enumerate().rev() {
        first[orig as usize] = slot as u32;
    }
    first
}
