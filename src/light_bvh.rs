//! Many-light selection: a light BVH (Conty Estevez & Kulla 2018, "Importance Sampling of Many Lights
//! with Adaptive Tree Splitting"; pbrt-v4's `BVHLightSampler`), chosen with `--light-sampler bvh`.
//!
//! Every emitter of the emitter table gets a [`LightBounds`]: a bounding box, its power `phi`, and a
//! cone of emission directions (axis `w`, half-angle `theta_o` of the normals' spread, plus `theta_e`,
//! how far beyond the normals light leaves). The tree is built on the host with pbrt-v4's SAH-like
//! cost (`EvaluateCost`: power x orientation measure x surface area, 12 buckets per axis); on the GPU
//! (`shaders/lights/light_bvh.glsl`) a shading point descends from the root, picking each child with
//! probability proportional to [`LightBounds::importance`] (pbrt-v4's `LightBounds::Importance`), so
//! the selection pmf is the product of those choices. MIS needs the pmf of a given emitter: as pbrt-v4
//! does, each emitter keeps the bit trail of its path from the root (bit d: child taken at depth d,
//! 1 = second child), stored per triangle in a side buffer, and the GPU re-walks it.
//!
//! LightBounds per emitter kind (one function per kind):
//! - emissive triangle ([`triangle_bounds`], pbrt-v4 `Triangle::Bounds`): box of the vertices, phi =
//!   pi x area x luminance(Le) (x 2 if two-sided; stored as a fraction of the total power of the
//!   table, which keeps importance ratios and cannot overflow), w = the face normal, cos theta_o = 1 (one normal),
//!   cos theta_e = cos(pi/2) = 0 (Lambertian: light leaves over the whole front hemisphere).
//! - point light ([`punctual_bounds`]): box = the point, phi = 4 pi x luminance(I),
//!   w = any axis, cos theta_o = cos(pi) = -1, cos theta_e = cos(pi/2) = 0.
//! - spot light: box = the point, phi = its power as the power sampler weighs it,
//!   w = the spot axis, cos theta_o = 1, cos theta_e = cos(outer cone angle).
//! - infinite lights (environment map, directional): not in the tree. The environment is chosen
//!   before the tree with its own probability (src/lights.rs env_selection_probability); a scene with
//!   a directional light does not use the tree yet. With k of them, pbrt-v4 picks
//!   each with probability 1 / (k + 1) and the tree with 1 / (k + 1) (pInfinite in its Sample/PMF);
//!   the tree's pmf is then scaled by 1 - pInfinite.
//!
//! Depth: the bit trail is one u32, so the tree is at most 32 levels deep; where the remaining depth
//! could not hold a balanced subtree, the build splits at the median count instead of by cost.

use glam::Vec3;

use crate::gpu_types::{GpuEmitter, GpuLightBvhNode, EMITTER_KIND_TRIANGLE};
use crate::scene::{LightKind, PunctualLight, Scene};

/// pbrt-v4's `LightBounds`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightBounds {
    pub min: Vec3,
    pub max: Vec3,
    /// Emitted power (luminance), the weight that the power sampler uses too.
    pub phi: f32,
    /// Cone axis of the emitting normals.
    pub w: Vec3,
    pub cos_theta_o: f32,
    pub cos_theta_e: f32,
    pub two_sided: bool,
}

/// The deepest tree the GPU's 32-bit bit trail can describe.
pub const MAX_DEPTH: u32 = 32;

/// pbrt-v4's Triangle::Bounds for an emissive triangle of power `phi` (see [`emitter_light_bounds`]).
/// None for a degenerate triangle or one without power (the emitter table leaves those out too).
pub fn triangle_bounds(p: [Vec3; 3], phi: f32, two_sided: bool) -> Option<LightBounds> {
    let n = (p[1] - p[0]).cross(p[2] - p[0]);
    if !(phi > 0.0 && phi.is_finite() && n.length_squared() > 0.0) {
        return None;
    }
    Some(LightBounds {
        min: p[0].min(p[1]).min(p[2]),
        max: p[0].max(p[1]).max(p[2]),
        phi,
        w: n.normalize(),
        cos_theta_o: 1.0,
        cos_theta_e: 0.0,
        two_sided,
    })
}

/// pbrt-v4's PointLight::Bounds / SpotLight::Bounds for a punctual light of power `phi`: a box that is
/// the point; a point light emits over the whole sphere (cos theta_o = cos pi, cos theta_e = cos pi/2),
/// a spot light within its outer cone around its axis (cos theta_o = 1, cos theta_e = cos outer). A
/// directional light is an infinite light: None (it belongs outside the tree).
pub fn punctual_bounds(light: &PunctualLight, phi: f32) -> Option<LightBounds> {
    let (w, cos_theta_o, cos_theta_e) = match light.kind {
        LightKind::Point => (Vec3::Z, -1.0, 0.0),
        LightKind::Spot { cos_outer, .. } => (light.direction.normalize(), 1.0, cos_outer),
        LightKind::Directional => return None,
    };
    Some(LightBounds { min: light.position, max: light.position, phi, w, cos_theta_o, cos_theta_e, two_sided: false })
}

/// The LightBounds of every entry of the emitter table (src/lights.rs), by the entry's kind: emissive
/// triangles, one-sided (only the front face radiates, whatever the material's doubleSided, see
/// shaders/lights/emitters.glsl), and point and spot lights; None for a directional light (an infinite
/// light: outside the tree, chosen beside it as pbrt-v4 does, see [`LightBvh::build_with_infinite`]).
pub fn emitter_light_bounds(scene: &Scene, bvh_order: &[u32], emitters: &[GpuEmitter]) -> Vec<Option<LightBounds>> {
    // Power in f64, as the power sampler weighs (src/lights.rs: pi x area x luminance(Le) for a
    // triangle, the punctual formulas for the others), then as a fraction of the total: only ratios of
    // importance matter, and fractions cannot overflow f32 where radiances near the float maximum
    // would (tests/nonfinite_guard.rs has one of 3e38).
    let radius = scene.bounding_radius() as f64;
    let power: Vec<f64> = emitters
        .iter()
        .map(|e| {
            if e.kind() == EMITTER_KIND_TRIANGLE {
                crate::lights::triangle_power(scene, &scene.triangles[bvh_order[e.tri as usize] as usize])
            } else {
                crate::lights::punctual_power(&scene.lights[e.index() as usize], radius)
            }
        })
        .collect();
    let total: f64 = power.iter().sum();
    emitters
        .iter()
        .zip(&power)
        .map(|(e, &w)| {
            let phi = (w / total) as f32;
            if e.kind() != EMITTER_KIND_TRIANGLE {
                let light = &scene.lights[e.index() as usize];
                return punctual_bounds(light, phi);
            }
            let t = &scene.triangles[bvh_order[e.tri as usize] as usize];
            Some(triangle_bounds(t.p, phi, false).unwrap_or(LightBounds {
                // A power that underflows f32 as a fraction: a box that is never chosen.
                min: t.p[0].min(t.p[1]).min(t.p[2]),
                max: t.p[0].max(t.p[1]).max(t.p[2]),
                phi: 0.0,
                w: Vec3::Z,
                cos_theta_o: -1.0,
                cos_theta_e: 0.0,
                two_sided: false,
            }))
        })
        .collect()
}

fn safe_sqrt(x: f32) -> f32 {
    x.max(0.0).sqrt()
}

/// cos(a - b) clamped to 1 where a < b (pbrt-v4's cosSubClamped).
fn cos_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        1.0
    } else {
        cos_a * cos_b + sin_a * sin_b
    }
}

/// sin(a - b) clamped to 0 where a < b.
fn sin_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        0.0
    } else {
        sin_a * cos_b - cos_a * sin_b
    }
}

impl LightBounds {
    pub fn centroid(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// pbrt-v4's LightBounds::Importance at point `p` with surface normal `n` (zero: no surface), in f32
    /// in the same order of operations as shaders/lights/light_bvh.glsl.
    pub fn importance(&self, p: Vec3, n: Vec3) -> f32 {
        let pc = 0.5 * (self.min + self.max);
        let d = p - pc;
        let mut d2 = d.dot(d);
        // pbrt-v4 clamps with half the diagonal's length (not squared): kept as pbrt-v4 has it.
        let diag = self.max - self.min;
        d2 = d2.max(0.5 * diag.dot(diag).sqrt());

        let wi = d * (1.0 / d.dot(d).sqrt());
        let mut cos_w = self.w.dot(wi);
        if self.two_sided {
            cos_w = cos_w.abs();
        }
        let sin_w = safe_sqrt(1.0 - cos_w * cos_w);

        // Cone of directions subtended by the box's bounding sphere, seen from p.
        let radius2 = 0.25 * diag.dot(diag);
        let dist2 = d.dot(d);
        let cos_b = if dist2 < radius2 { -1.0 } else { safe_sqrt(1.0 - radius2 / dist2) };
        let sin_b = safe_sqrt(1.0 - cos_b * cos_b);

        let sin_o = safe_sqrt(1.0 - self.cos_theta_o * self.cos_theta_o);
        let cos_x = cos_sub_clamped(sin_w, cos_w, sin_o, self.cos_theta_o);
        let sin_x = sin_sub_clamped(sin_w, cos_w, sin_o, self.cos_theta_o);
        let cos_p = cos_sub_clamped(sin_x, cos_x, sin_b, cos_b);
        if cos_p <= self.cos_theta_e {
            return 0.0;
        }
        let mut importance = self.phi * cos_p / d2;
        if n != Vec3::ZERO {
            let cos_i = wi.dot(n).abs();
            let sin_i = safe_sqrt(1.0 - cos_i * cos_i);
            importance *= cos_sub_clamped(sin_i, cos_i, sin_b, cos_b);
        }
        importance.max(0.0)
    }
}

/// A cone of directions (pbrt-v4's DirectionCone): axis and cosine of the half-angle.
#[derive(Clone, Copy, Debug)]
struct Cone {
    w: Vec3,
    cos_theta: f32,
}

/// The smallest cone holding both (pbrt-v4's Union(DirectionCone, DirectionCone)).
fn cone_union(a: Cone, b: Cone) -> Cone {
    const ENTIRE: Cone = Cone { w: Vec3::Z, cos_theta: -1.0 };
    let theta_a = a.cos_theta.clamp(-1.0, 1.0).acos();
    let theta_b = b.cos_theta.clamp(-1.0, 1.0).acos();
    let theta_d = a.w.angle_between(b.w);
    let pi = std::f32::consts::PI;
    if (theta_d + theta_b).min(pi) <= theta_a {
        return a;
    }
    if (theta_d + theta_a).min(pi) <= theta_b {
        return b;
    }
    let theta_o = (theta_a + theta_d + theta_b) / 2.0;
    if theta_o >= pi {
        return ENTIRE;
    }
    let theta_r = theta_o - theta_a;
    let wr = a.w.cross(b.w);
    if wr.length_squared() == 0.0 {
        return ENTIRE;
    }
    // Rotate a.w by theta_r about wr (Rodrigues; wr is perpendicular to a.w).
    let k = wr.normalize();
    let w = a.w * theta_r.cos() + k.cross(a.w) * theta_r.sin();
    Cone { w: w.normalize(), cos_theta: theta_o.cos() }
}

/// pbrt-v4's Union(LightBounds, LightBounds); `None` is the empty bounds.
pub fn union(a: Option<LightBounds>, b: Option<LightBounds>) -> Option<LightBounds> {
    match (a, b) {
        (None, x) | (x, None) => x,
        (Some(a), Some(b)) => {
            let cone = cone_union(Cone { w: a.w, cos_theta: a.cos_theta_o }, Cone { w: b.w, cos_theta: b.cos_theta_o });
            Some(LightBounds {
                min: a.min.min(b.min),
                max: a.max.max(b.max),
                phi: a.phi + b.phi,
                w: cone.w,
                cos_theta_o: cone.cos_theta,
                cos_theta_e: a.cos_theta_e.min(b.cos_theta_e),
                two_sided: a.two_sided || b.two_sided,
            })
        }
    }
}

/// pbrt-v4's BVHLightSampler::EvaluateCost: phi x orientation measure M_omega x surface area, with the
/// box's aspect ratio along the split axis (Kr).
fn evaluate_cost(b: &LightBounds, parent_diag: Vec3, dim: usize) -> f32 {
    let pi = std::f32::consts::PI;
    let theta_o = b.cos_theta_o.clamp(-1.0, 1.0).acos();
    let theta_e = b.cos_theta_e.clamp(-1.0, 1.0).acos();
    let theta_w = (theta_o + theta_e).min(pi);
    let sin_o = safe_sqrt(1.0 - b.cos_theta_o * b.cos_theta_o);
    let m_omega = 2.0 * pi * (1.0 - b.cos_theta_o)
        + pi / 2.0 * (2.0 * theta_w * sin_o - (theta_o - 2.0 * theta_w).cos() - 2.0 * theta_o * sin_o + b.cos_theta_o);
    let kr = parent_diag.max_element() / parent_diag[dim];
    let d = b.max - b.min;
    let area = 2.0 * (d.x * d.y + d.y * d.z + d.z * d.x);
    b.phi * m_omega * kr * area
}

/// The light BVH: nodes in depth-first order (child 0 of an interior node follows it; child 1 is at
/// `child`), and each emitter's bit trail.
#[derive(Clone, Debug, Default)]
pub struct LightBvh {
    pub nodes: Vec<Node>,
    /// Bit trail per emitter (index in the emitter table).
    pub trails: Vec<u32>,
    /// Deepest leaf (root = 0).
    pub depth: u32,
    /// Emitter-table slots of the infinite lights (directional), chosen beside the tree.
    pub infinite: Vec<u32>,
}

#[derive(Clone, Copy, Debug)]
pub struct Node {
    pub bounds: LightBounds,
    /// Interior: index of the second child. Leaf: the emitter (index in the emitter table).
    pub child_or_emitter: u32,
    pub leaf: bool,
}

impl LightBvh {
    /// Build over `lights` (emitter table index i has bounds lights[i]). Empty input gives no nodes.
    pub fn build(lights: &[LightBounds]) -> LightBvh {
        let all: Vec<Option<LightBounds>> = lights.iter().copied().map(Some).collect();
        LightBvh::build_with_infinite(&all)
    }

    /// Build over the entries with bounds; the others (None: directional lights) are infinite lights,
    /// outside the tree: as in pbrt-v4's BVHLightSampler, with k of them each is chosen with
    /// probability 1 / (k + 1) and the tree with 1 / (k + 1) (1 / k each and no tree without finite
    /// lights).
    pub fn build_with_infinite(lights: &[Option<LightBounds>]) -> LightBvh {
        let mut bvh = LightBvh { nodes: Vec::new(), trails: vec![0; lights.len()], depth: 0, infinite: Vec::new() };
        let mut items: Vec<(u32, LightBounds)> = Vec::new();
        for (i, b) in lights.iter().enumerate() {
            match b {
                Some(b) => items.push((i as u32, *b)),
                None => bvh.infinite.push(i as u32),
            }
        }
        if !items.is_empty() {
            bvh.build_range(&mut items, 0, 0);
        }
        bvh
    }

    /// The probability of descending the tree rather than taking an infinite light.
    pub fn tree_probability(&self) -> f32 {
        let k = self.infinite.len() as f32;
        let tree = if self.nodes.is_empty() { 0.0 } else { 1.0 };
        if tree == 0.0 {
            0.0
        } else {
            tree / (k + tree)
        }
    }

    /// GLSL defines for the infinite lights (none: no defines, the tree alone as before).
    pub fn infinite_defines(&self) -> Vec<(String, String)> {
        if self.infinite.is_empty() {
            return Vec::new();
        }
        let slots: Vec<String> = self.infinite.iter().map(|s| format!("{s}u")).collect();
        vec![
            ("LIGHT_BVH_INFINITE_COUNT".into(), self.infinite.len().to_string()),
            ("LIGHT_BVH_HAS_TREE".into(), (!self.nodes.is_empty() as u32).to_string()),
            ("LIGHT_BVH_INFINITE_SLOTS".into(), slots.join(",")),
        ]
    }

    fn build_range(&mut self, items: &mut [(u32, LightBounds)], trail: u32, depth: u32) -> (u32, LightBounds) {
        self.depth = self.depth.max(depth);
        let index = self.nodes.len() as u32;
        if items.len() == 1 {
            let (e, b) = items[0];
            self.nodes.push(Node { bounds: b, child_or_emitter: e, leaf: true });
            self.trails[e as usize] = trail;
            return (index, b);
        }
        let mid = split(items, depth);
        self.nodes.push(Node { bounds: items[0].1, child_or_emitter: 0, leaf: false });
        let (left, right) = items.split_at_mut(mid);
        let (_, b0) = self.build_range(left, trail, depth + 1);
        let (c1, b1) = self.build_range(right, trail | (1u32 << depth), depth + 1);
        let b = union(Some(b0), Some(b1)).expect("both children have bounds");
        self.nodes[index as usize] = Node { bounds: b, child_or_emitter: c1, leaf: false };
        (index, b)
    }

    /// The probability that the GPU's descent picks emitter `e` at (p, n), re-walking its bit trail
    /// (pbrt-v4's BVHLightSampler::PMF); the same arithmetic as light_bvh.glsl.
    pub fn pmf(&self, e: u32, p: Vec3, n: Vec3) -> f32 {
        let mut trail = self.trails[e as usize];
        let mut node = 0usize;
        let mut pmf = if self.infinite.is_empty() { 1.0f32 } else { self.tree_probability() };
        loop {
            let nd = &self.nodes[node];
            if nd.leaf {
                return pmf;
            }
            let c = [node + 1, nd.child_or_emitter as usize];
            let ci = [self.nodes[c[0]].bounds.importance(p, n), self.nodes[c[1]].bounds.importance(p, n)];
            let k = (trail & 1) as usize;
            if ci[0] + ci[1] <= 0.0 {
                return 0.0;
            }
            pmf *= ci[k] / (ci[0] + ci[1]);
            node = c[k];
            trail >>= 1;
        }
    }

    /// The nodes as the GPU reads them.
    pub fn gpu_nodes(&self) -> Vec<GpuLightBvhNode> {
        self.nodes
            .iter()
            .map(|n| {
                let b = &n.bounds;
                GpuLightBvhNode {
                    min_phi: [b.min.x, b.min.y, b.min.z, b.phi],
                    max_cos_o: [b.max.x, b.max.y, b.max.z, b.cos_theta_o],
                    w_cos_e: [b.w.x, b.w.y, b.w.z, b.cos_theta_e],
                    child: [n.child_or_emitter, (n.leaf as u32) | ((b.two_sided as u32) << 1), 0, 0],
                }
            })
            .collect()
    }
}

/// Where to split `items` (sorted in place so that [..mid] and [mid..] are the children): the cheapest
/// of 12 buckets per axis by [`evaluate_cost`], or the median where the cost finds no split or where
/// the depth left could not hold a balanced subtree.
fn split(items: &mut [(u32, LightBounds)], depth: u32) -> usize {
    const BUCKETS: usize = 12;
    let n = items.len();
    let median = |items: &mut [(u32, LightBounds)], dim: usize| {
        items.select_nth_unstable_by(n / 2, |a, b| a.1.centroid()[dim].total_cmp(&b.1.centroid()[dim]));
        n / 2
    };
    let (mut bmin, mut bmax) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    let (mut cmin, mut cmax) = (bmin, bmax);
    for (_, b) in items.iter() {
        bmin = bmin.min(b.min);
        bmax = bmax.max(b.max);
        cmin = cmin.min(b.centroid());
        cmax = cmax.max(b.centroid());
    }
    let cext = cmax - cmin;
    let widest = if cext.x >= cext.y && cext.x >= cext.z {
        0
    } else if cext.y >= cext.z {
        1
    } else {
        2
    };
    // ceil(log2(n)) levels below this node hold a balanced subtree of n leaves.
    let balanced_depth = usize::BITS - (n - 1).leading_zeros();
    if depth + balanced_depth >= MAX_DEPTH {
        return median(items, widest);
    }
    let diag = (bmax - bmin).max(Vec3::splat(f32::MIN_POSITIVE));
    let bucket_of =
        |c: Vec3, dim: usize| (((c[dim] - cmin[dim]) / cext[dim] * BUCKETS as f32) as usize).min(BUCKETS - 1);
    let mut best: Option<(f32, usize, usize)> = None;
    for dim in 0..3 {
        if cext[dim] <= 0.0 {
            continue;
        }
        let mut buckets: [Option<LightBounds>; BUCKETS] = [None; BUCKETS];
        for (_, b) in items.iter() {
            let k = bucket_of(b.centroid(), dim);
            buckets[k] = union(buckets[k], Some(*b));
        }
        // Prefix and suffix unions: below[i] = buckets 0..=i, above[i] = buckets i+1.. .
        let mut below = [None; BUCKETS];
        let mut above = [None; BUCKETS];
        let mut acc = None;
        for i in 0..BUCKETS {
            acc = union(acc, buckets[i]);
            below[i] = acc;
        }
        acc = None;
        for i in (1..BUCKETS).rev() {
            acc = union(acc, buckets[i]);
            above[i - 1] = acc;
        }
        for i in 0..BUCKETS - 1 {
            let (Some(b0), Some(b1)) = (below[i], above[i]) else { continue };
            let cost = evaluate_cost(&b0, diag, dim) + evaluate_cost(&b1, diag, dim);
            if cost > 0.0 && best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, dim, i));
            }
        }
    }
    let Some((_, dim, bucket)) = best else { return median(items, widest) };
    // Partition: buckets 0..=bucket first.
    let mut mid = 0;
    for i in 0..n {
        if bucket_of(items[i].1.centroid(), dim) <= bucket {
            items.swap(i, mid);
            mid += 1;
        }
    }
    if mid == 0 || mid == n {
        median(items, dim)
    } else {
        mid
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(s: &mut u64) -> f32 {
        *s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*s >> 40) as f32 / (1u64 << 24) as f32
    }

    fn random_lights(count: usize, seed: u64) -> Vec<LightBounds> {
        let mut s = seed;
        (0..count)
            .map(|_| {
                let c = Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 10.0;
                // Facing +y, of random size: above them all, nothing is pruned and the pmf sums to 1.
                let size = 0.05 + 0.2 * lcg(&mut s);
                triangle_bounds([c, c + Vec3::X * size, c - Vec3::Z * size], 0.1 + 10.0 * lcg(&mut s), false).unwrap()
            })
            .collect()
    }

    #[test]
    fn pmf_sums_to_one_over_emitters_and_trails_are_unique() {
        let lights = random_lights(500, 7);
        let bvh = LightBvh::build(&lights);
        assert_eq!(bvh.nodes.len(), 2 * lights.len() - 1);
        assert!(bvh.depth < MAX_DEPTH);
        let mut leaves: Vec<u32> = bvh.nodes.iter().filter(|n| n.leaf).map(|n| n.child_or_emitter).collect();
        leaves.sort();
        assert_eq!(leaves, (0..500).collect::<Vec<_>>());
        for (p, n) in [(Vec3::new(5.0, 15.0, 5.0), -Vec3::Y), (Vec3::new(-3.0, 12.0, 1.0), Vec3::ZERO)] {
            let sum: f64 = (0..500).map(|e| bvh.pmf(e, p, n) as f64).sum();
            // Each leaf's pmf is a product of <= depth factors, each rounded once: 1e-4 is generous.
            assert!((sum - 1.0).abs() < 1e-4, "pmf sums to {sum}");
        }
    }

    #[test]
    fn cone_union_contains_both_axes() {
        let a = Cone { w: Vec3::X, cos_theta: 1.0 };
        let b = Cone { w: Vec3::Y, cos_theta: 1.0 };
        let u = cone_union(a, b);
        assert!((u.cos_theta - std::f32::consts::FRAC_PI_4.cos()).abs() < 1e-6);
        assert!(u.w.dot(Vec3::X) >= u.cos_theta - 1e-6 && u.w.dot(Vec3::Y) >= u.cos_theta - 1e-6);
        let opposite = cone_union(a, Cone { w: -Vec3::X, cos_theta: 1.0 });
        assert!(opposite.cos_theta <= 0.0 + 1e-6);
    }

    #[test]
    fn importance_is_zero_behind_a_one_sided_emitter_only() {
        let t = triangle_bounds([Vec3::ZERO, Vec3::X, Vec3::Y], 1.0, false).unwrap();
        assert!(t.importance(Vec3::new(0.2, 0.2, 1.0), Vec3::ZERO) > 0.0);
        assert_eq!(t.importance(Vec3::new(0.2, 0.2, -1.0), Vec3::ZERO), 0.0);
        let two = triangle_bounds([Vec3::ZERO, Vec3::X, Vec3::Y], 1.0, true).unwrap();
        assert!(two.importance(Vec3::new(0.2, 0.2, -1.0), Vec3::ZERO) > 0.0);
    }

    #[test]
    fn deep_degenerate_input_stays_within_the_trail() {
        // Lights of wildly different power on a line: the cost alone would build a deep chain.
        let lights: Vec<LightBounds> = (0..3000)
            .map(|i| {
                let c = Vec3::new(i as f32, 0.0, 0.0);
                triangle_bounds([c, c + Vec3::X * 0.1, c + Vec3::Y * 0.1], 1.5f32.powi(i % 60), false).unwrap()
            })
            .collect();
        let bvh = LightBvh::build(&lights);
        assert!(bvh.depth < MAX_DEPTH, "depth {}", bvh.depth);
    }
}
