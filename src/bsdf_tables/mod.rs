//! Tables the BSDF reads at run time, computed on the host (deterministic, ~4M samples: 0.15 s in
//! release), once, by build.rs (which includes `compute.rs`), embedded in the binary and uploaded with
//! scenes that use glTF's dielectric coat.
//!
//! The coat's directional albedo. The GGX coat with Schlick Fresnel reflects, for light arriving at
//! cos(theta) = mu with roughness r (alpha = r^2, Smith height-correlated),
//!
//!   E(mu, r, F0) = integral of F(wo.h) D G2 / (4 mu) d(wi) = F0 (A - B) + B,
//!   A(mu, r) = integral of D G2 / (4 mu),   B(mu, r) = integral of (1 - wo.h)^5 D G2 / (4 mu)
//!
//! (Schlick's F is linear in F0, so two tables cover every F0). The diffuse base under the coat is
//! weighed by (1 - s E(cos_o)) (1 - s E(cos_i)) / (1 - s E_avg) (albedo scaling, Kelemen and
//! Szirmay-Kalos 2001, Kulla and Conty 2017), which conserves energy: a white base under any coat
//! reflects exactly 1 (shaders/bsdf/common.glsl; measured in tests/bsdf_chi2.rs).
//! E_avg(r) = integral of 2 mu E(mu) over [0, 1], taken exactly from the piecewise-linear interpolant
//! the shader uses, so the shader's energy balance holds to float rounding.
//!
//! Layout (floats): A[r][mu], then B[r][mu] (ROUGHNESS_NODES x MU_NODES each, nodes at i / (n - 1)),
//! then A_avg[r], then B_avg[r]. Keep in sync with shaders/bsdf/coat_albedo.glsl.

mod compute;

pub use compute::{compute_coat_albedo_table, COAT_TABLE_LEN, MU_NODES, ROUGHNESS_NODES};

/// The coat albedo table build.rs computed (little-endian f32 in $OUT_DIR/coat_albedo.bin).
pub fn coat_albedo_table() -> &'static [f32] {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let bytes = include_bytes!(concat!(env!("OUT_DIR"), "/coat_albedo.bin"));
        bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn embedded_table_is_the_computed_one() {
        let embedded = super::coat_albedo_table();
        assert_eq!(embedded.len(), super::COAT_TABLE_LEN);
        let computed = super::compute_coat_albedo_table();
        assert!(embedded.iter().zip(&computed).all(|(a, b)| a.to_bits() == b.to_bits()), "stale embedded table");
    }
}
