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
use rayon::prelude::*;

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

    /// For each BVH slot s, the slots near it that a ray leaving s's triangle cannot hit (`bvh_trace`'s
    /// `skip`): bit j stands for slot s + j - 16, and bit 16, s itself, is always set. `scene_scale` is
    /// the kernel's (`Globals::scene`), which sizes the ray-origin offset.
    ///
    /// Slot j is marked where its triangle lies within `delta` of s's plane (all three vertices; the
    /// distances in f64): the walls, floors and flat panels of interiors, whose quads put two such
    /// triangles in one leaf, and the other references of a triangle that spatial splits gave several.
    /// A ray leaving s starts at `offset_ray_origin(p, n)` (shaders/geometry/ray.glsl), which moves
    /// each coordinate by trunc(256 |n_k|) ULPs (or by `scene_scale / 65536 * n_k` where
    /// |p_k| < scene_scale / 32) towards the side the ray leaves to, and the ray then moves away from
    /// the plane. Along the normal's largest axis k (|n_k| >= 1/sqrt 3: at least 147 ULPs) that alone
    /// lifts the origin by at least h = 84 ULPs of the smallest |p_k| on the triangle (or
    /// `scene_scale / 196608` where the float step applies), and the other axes add to it. With
    /// `delta` = h / 16 such a ray never comes within `delta` of the plane, so it cannot meet a
    /// triangle that lies there. (The one exception is a shadow ray whose light point itself lies
    /// within `delta` of the plane, at a grazing cosine of at most delta / distance.) Exact
    /// coplanarity, e.g. of an axis-normal wall's two triangles, is the case delta = 0 of the same
    /// test. Mates are looked for among the slots of the leaves of s's own node (those ranges partition
    /// the slots; a ray leaving s starts inside that node's box and tests them first), within the
    /// mask's window: a mate elsewhere is left out, which costs only its test. (Against the whole
    /// window of 32: ConferenceRoom 4.84 against 4.83 triangle tests per ray, and a third of the
    /// start-up cost, 0.2 s instead of 0.7 s at 5.2 M slots.)
    pub fn coplanar_masks(&self, scene_scale: f32) -> Vec<u32> {
        let origin = scene_scale / 32.0;
        // The spacing of f32 values at |x| (the ULP); 0 at the largest finite value, so that a scene
        // reaching it keeps exact mates only.
        let ulp = |x: f32| {
            let a = x.abs();
            let next = a.next_up();
            if next.is_finite() {
                (next - a) as f64
            } else {
                0.0
            }
        };
        // A slot's plane (a point, the unit normal) and tolerance; None for a degenerate triangle.
        let plane = |t: &obvhs::triangle::Triangle| {
            let v0 = t.v0.as_dvec3();
            let n = (t.v1.as_dvec3() - v0).cross(t.v2.as_dvec3() - v0).try_normalize()?;
            let k = n.abs().max_position();
            let c = [t.v0[k], t.v1[k], t.v2[k]];
            let straddles = c.iter().any(|&x| x <= 0.0) && c.iter().any(|&x| x >= 0.0);
            let m = if straddles { 0.0 } else { c.iter().map(|x| x.abs()).fold(f32::MAX, f32::min) };
            let h = if m >= origin { 84.0 * ulp(m) } else { (84.0 * ulp(origin)).min(scene_scale as f64 / 196608.0) };
            Some((v0, n, h / 16.0))
        };
        let n = self.tris.len();
        // Each slot's node: the slots of that node's leaves, [start, end) (they partition the slots).
        let mut group = vec![(0u32, 0u32); n];
        for node in &self.cwbvh.nodes {
            let (mut lo, mut hi) = (u32::MAX, 0u32);
            for c in (0..8).filter(|&c| !node.is_child_empty(c) && node.is_leaf(c)) {
                let (start, count) = node.child_primitives(c);
                lo = lo.min(start);
                hi = hi.max(start + count);
            }
            for g in group.iter_mut().take(hi as usize).skip(lo as usize) {
                *g = (lo, hi);
            }
        }
        (0..n)
            .into_par_iter()
            .map(|s| {
                let mut mask = 1u32 << 16;
                if let Some((p, nrm, delta)) = plane(&self.tris[s]) {
                    let lo = s.saturating_sub(16).max(group[s].0 as usize);
                    let hi = (s + 16).min(group[s].1 as usize).min(n);
                    for (j, t) in self.tris.iter().enumerate().take(hi).skip(lo) {
                        if j != s && [t.v0, t.v1, t.v2].iter().all(|&v| (v.as_dvec3() - p).dot(nrm).abs() <= delta) {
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
