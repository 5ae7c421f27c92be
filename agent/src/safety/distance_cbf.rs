//! Baseline "traditional CBF without the threat's behaviour" (§3.3.2, refs [18, 19]):
//! h = ‖p_r‖² − ρ², with u_th = 0.
//!
//! ρ is the proposed method's adaptive danger radius of (47), ρ = D_s (r/D_s)^d (the paper
//! writes this h with ρ_ij), so the baseline differs from the proposed filter in the barrier
//! only: distance instead of velocity obstacle, and no threat acceleration. (`d = 0` in
//! `[params]` gives the constant ρ = D_s, for every method.)
//!
//! For the double integrator (2)/(50) h has relative degree 2 (ḣ does not contain u, so
//! L_g h = 0): a first-order CBF as in (18) cannot act (docs/errata.md, (18) the distance-CBF
//! baseline). We use the high-order form with a repeated root κ (Table 1's 0.25, the proposed
//! filter's gain),
//!
//! ψ = ḧ + 2κḣ + κ²h ≥ 0.
//!
//! With r = ‖p_r‖, ṙ = p̂_rᵀv_r and h(r) = r² − ρ(r)²:
//! - h'(r) = 2r − 2dρ²/r,  h''(r) = 2 − 2d(2d − 1)ρ²/r²  (dρ/dr = dρ/r),
//! - r̈ = (‖v_r‖² − ṙ²)/r + p̂_rᵀ(u_th − u_i),
//! - ḣ = h'ṙ,  ḧ = h''ṙ² + h'r̈,
//!
//! so ψ is affine in u_i: a = −h'(r) p̂_r, and the closed form (57) applies unchanged. For d = 0
//! this is the familiar ḧ = 2‖v_r‖² − 2p_rᵀu_i.

use crate::safety::constraint::Constraint;
use crate::safety::vo_cbf::danger_radius;
use hawk_model::Vec3;

/// Below this range (m) p̂_r is undefined: the barrier leaves the command alone.
const R_MIN: f64 = 1e-9;

/// h = ‖p_r‖² − ρ² and the second-order constraint on u_i (see module doc).
pub fn constraint(p_r: &Vec3, v_r: &Vec3, d: f64, d_s: f64, kappa: f64) -> (Constraint, f64) {
    let r = p_r.norm();
    let rho = danger_radius(r, d, d_s);
    let h = r * r - rho * rho;
    if r.is_nan() || r <= R_MIN || !h.is_finite() {
        return (
            Constraint {
                a: Vec3::zeros(),
                c: 0.0,
            },
            if h.is_finite() { h } else { 0.0 },
        );
    }
    let p_hat = p_r / r;
    let r_dot = p_hat.dot(v_r);
    let q = rho * rho / (r * r);
    let h1 = 2.0 * r * (1.0 - d * q);
    let h2 = 2.0 - 2.0 * d * (2.0 * d - 1.0) * q;
    let r_ddot_drift = (v_r.norm_squared() - r_dot * r_dot) / r;
    let con = Constraint {
        a: -p_hat * h1,
        c: h2 * r_dot * r_dot + h1 * r_ddot_drift + 2.0 * kappa * h1 * r_dot + kappa * kappa * h,
    };
    (con, h)
}
