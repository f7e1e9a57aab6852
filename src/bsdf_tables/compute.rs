//! The computation of the BSDF tables (documented in src/bsdf_tables/mod.rs). Standard library only:
//! build.rs includes this file to compute the tables once at build time. Integer powers are written as
//! products (no `powi`, whose lowering differs between optimisation levels), so the build script and
//! the library compute the same bits.

/// Nodes in roughness (r = i / (n - 1)) and in mu = cos(theta) (mu = j / (n - 1)).
pub const ROUGHNESS_NODES: usize = 32;
pub const MU_NODES: usize = 32;
/// Stratified visible-normal samples per node (per axis).
const STRATA: usize = 64;
/// As shaders/bsdf/microfacet.glsl GGX_MIN_ALPHA.
const MIN_ALPHA: f64 = 1e-3;

pub const COAT_TABLE_LEN: usize = 2 * ROUGHNESS_NODES * MU_NODES + 2 * ROUGHNESS_NODES;

fn lambda(w: [f64; 3], a2: f64) -> f64 {
    let c2 = w[2] * w[2];
    let t2 = (1.0 - c2).max(0.0) / c2.max(1e-300);
    0.5 * (-1.0 + (1.0 + a2 * t2).sqrt())
}

/// A visible normal for wo (Heitz 2018), in f64.
fn visible_normal(alpha: f64, wo: [f64; 3], u: [f64; 2]) -> [f64; 3] {
    let norm = |v: [f64; 3]| {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / l, v[1] / l, v[2] / l]
    };
    let vh = norm([alpha * wo[0], alpha * wo[1], wo[2]]);
    let lensq = vh[0] * vh[0] + vh[1] * vh[1];
    let t1 = if lensq > 0.0 { [-vh[1] / lensq.sqrt(), vh[0] / lensq.sqrt(), 0.0] } else { [1.0, 0.0, 0.0] };
    let t2 = [vh[1] * t1[2] - vh[2] * t1[1], vh[2] * t1[0] - vh[0] * t1[2], vh[0] * t1[1] - vh[1] * t1[0]];
    let r = u[0].sqrt();
    let phi = std::f64::consts::TAU * u[1];
    let p1 = r * phi.cos();
    let s = 0.5 * (1.0 + vh[2]);
    let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
    let p3 = (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
    let nh = [
        p1 * t1[0] + p2 * t2[0] + p3 * vh[0],
        p1 * t1[1] + p2 * t2[1] + p3 * vh[1],
        p1 * t1[2] + p2 * t2[2] + p3 * vh[2],
    ];
    norm([alpha * nh[0], alpha * nh[1], nh[2].max(1e-7)])
}

/// (A, B) at one node: the mean of G2 / G1(wo) * (1, (1 - wo.h)^5) over stratified visible normals
/// (the VNDF estimator of the integrals above; reflections below the horizon count 0).
fn albedo_node(mu: f64, roughness: f64) -> (f64, f64) {
    let alpha = (roughness * roughness).max(MIN_ALPHA);
    let a2 = alpha * alpha;
    let mu = mu.max(1e-4);
    let wo = [(1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu];
    let lo = lambda(wo, a2);
    let (mut a, mut b) = (0.0, 0.0);
    for i in 0..STRATA {
        for j in 0..STRATA {
            let u = [(i as f64 + 0.5) / STRATA as f64, (j as f64 + 0.5) / STRATA as f64];
            let h = visible_normal(alpha, wo, u);
            let oh = wo[0] * h[0] + wo[1] * h[1] + wo[2] * h[2];
            let wi = [2.0 * oh * h[0] - wo[0], 2.0 * oh * h[1] - wo[1], 2.0 * oh * h[2] - wo[2]];
            if wi[2] <= 0.0 {
                continue;
            }
            let w = (1.0 + lo) / (1.0 + lo + lambda(wi, a2));
            a += w;
            let m = (1.0 - oh).clamp(0.0, 1.0);
            b += w * (m * m * m * m * m);
        }
    }
    let n = (STRATA * STRATA) as f64;
    (a / n, b / n)
}

/// Integral of 2 mu f(mu) over [0, 1] for f linear between equally spaced nodes.
fn cosine_average(nodes: &[f64]) -> f64 {
    let h = 1.0 / (nodes.len() - 1) as f64;
    let mut sum = 0.0;
    for k in 0..nodes.len() - 1 {
        let (x0, f0, f1) = (k as f64 * h, nodes[k], nodes[k + 1]);
        // f(x) = f0 + (f1 - f0) (x - x0) / h on [x0, x0 + h]: the integral of 2 x f(x).
        let x1 = x0 + h;
        let slope = (f1 - f0) / h;
        let c = f0 - slope * x0;
        sum += c * (x1 * x1 - x0 * x0) + slope * 2.0 / 3.0 * (x1 * x1 * x1 - x0 * x0 * x0);
    }
    sum
}

/// The coat albedo table in the layout of the module docs (src/bsdf_tables/mod.rs).
pub fn compute_coat_albedo_table() -> Vec<f32> {
    let mut a = vec![0.0f64; ROUGHNESS_NODES * MU_NODES];
    let mut b = vec![0.0f64; ROUGHNESS_NODES * MU_NODES];
    for r in 0..ROUGHNESS_NODES {
        for m in 0..MU_NODES {
            let (ea, eb) = albedo_node(m as f64 / (MU_NODES - 1) as f64, r as f64 / (ROUGHNESS_NODES - 1) as f64);
            a[r * MU_NODES + m] = ea;
            b[r * MU_NODES + m] = eb;
        }
    }
    let mut out: Vec<f32> = a.iter().chain(&b).map(|&x| x as f32).collect();
    for t in [&a, &b] {
        for r in 0..ROUGHNESS_NODES {
            // Average the f32 values the shader interpolates.
            let row: Vec<f64> = t[r * MU_NODES..(r + 1) * MU_NODES].iter().map(|&x| x as f32 as f64).collect();
            out.push(cosine_average(&row) as f32);
        }
    }
    debug_assert_eq!(out.len(), COAT_TABLE_LEN);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_average_is_exact_for_linear_functions() {
        let nodes: Vec<f64> = (0..5).map(|k| 0.3 + 0.7 * k as f64 / 4.0).collect();
        // 2 * integral of x (0.3 + 0.7 x) = 0.3 + 1.4 / 3
        assert!((cosine_average(&nodes) - (0.3 + 1.4 / 3.0)).abs() < 1e-12);
    }

    #[test]
    fn smooth_limit_is_schlick_and_roughness_one_is_analytic() {
        // alpha -> 0: A = 1 (no loss), B = (1 - mu)^5.
        let (a, b) = albedo_node(0.5, 0.0);
        assert!((a - 1.0).abs() < 1e-6 && (b - 0.5f64.powi(5)).abs() < 1e-3, "{a} {b}");
        // alpha = 1 at normal incidence: A = 1 - ln 2 exactly (D = 1/pi, Lambda(wo) = 0).
        let (a, _) = albedo_node(1.0, 1.0);
        assert!((a - (1.0 - std::f64::consts::LN_2)).abs() < 2e-3, "{a}");
    }
}
