//! Baseline "distance CBF" (§3.3.2, refs [18, 19]): h = ‖p_r‖² − ρ², threat behaviour ignored.
//!
//! ρ = D_s (the constant danger range D_safe,uav — the "traditional" form; the adaptive ρ
//! of (47) is specific to the paper's VO). For the double integrator (2)/(50), h has relative
//! degree 2 (ḣ = 2p_rᵀv_r does not contain u, so L_g h = 0): a first-order CBF as in (18)
//! cannot act (DESIGN.md §2). We use the high-order form with a repeated root κ,
//!
//! ψ = ḧ + 2κḣ + κ²h ≥ 0,  ḧ = 2‖v_r‖² + 2p_rᵀ(u_th − u_i),  u_th = 0,
//!
//! with κ = Params::kappa (Table 1's 0.25, the same gain as the proposed filter, so the
//! comparison changes the barrier only). It is affine in u_i: a = −2p_r and the closed form
//! (57) applies unchanged.

use crate::safety::constraint::Constraint;
use hawk_model::Vec3;

/// h = ‖p_r‖² − D_s² and the second-order constraint on u_i (see module doc).
pub fn constraint(p_r: &Vec3, v_r: &Vec3, d_s: f64, kappa: f64) -> (Constraint, f64) {
    let h = p_r.norm_squared() - d_s * d_s;
    let h_dot = 2.0 * p_r.dot(v_r);
    let con = Constraint {
        a: -2.0 * p_r,
        c: 2.0 * v_r.norm_squared() + 2.0 * kappa * h_dot + kappa * kappa * h,
    };
    (con, h)
}
