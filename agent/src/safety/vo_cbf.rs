//! The 3D adaptive velocity-obstacle CBF (47) and its Lie derivatives for the relative double
//! integrator (2)/(50).
//!
//! State x = (p_r, v_r) with p_r = p_th − p_i, v_r = v_th − v_i, and (50): ṗ_r = v_r,
//! v̇_r = u_th − u_i. With r = ‖p_r‖ and s = ‖p_r‖ cos φ = √(r² − ρ²), (47) reads
//!
//! h = s‖v_r‖ + p_rᵀv_r,
//!
//! which is ≥ 0 exactly when the angle between v_r and −p_r is at least the cone half-angle
//! (sin of it = ρ/r), i.e. v_r is outside the collision cone.
//!
//! Erratum (51): the under-braces are misplaced. The first two terms of (51) (vᵀv and the
//! ρρ̇ term) together are L_f h; the u_i terms are L_g h^i·u_i; the u_th terms are
//! L_g h^th·u_th; and D_sj must read ρ_ij. The correct split, derived here, is
//!
//! - ∂h/∂p_r = ‖v_r‖ (ds/dr) p̂_r + v_r,  ds/dr = (r − ρ dρ/dr)/s = (r − d ρ²/r)/s
//!   (dρ/dr = d ρ / r for ρ = r^d / D_s^(d−1)),
//! - ∂h/∂v_r = s v̂_r + p_r,
//! - L_f h = ∂h/∂p_r · v_r = ‖v_r‖² + ‖v_r‖ (ds/dr) (p̂_rᵀv_r),
//! - L_g h^i = −∂h/∂v_r (w.r.t. u_i), L_g h^th = +∂h/∂v_r (w.r.t. u_th).

use hawk_model::frame::unit_or_none;
use hawk_model::Vec3;

/// Floor of s/r in ds/dr. Just outside the danger zone ds/dr grows like 1/√(r − D_s); the
/// floor keeps it finite (≤ 10⁹ r/r) without changing it anywhere a test or a flight can tell.
const S_FLOOR_REL: f64 = 1e-9;

/// (47) evaluated at one relative state, with its gradient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoCbf {
    /// h of (47).
    pub h: f64,
    /// Danger radius ρ = ‖p_r‖^d / D_s^(d−1) (47).
    pub rho: f64,
    /// s = ‖p_r‖ cos φ = √(‖p_r‖² − ρ²); 0 inside the danger zone.
    pub s: f64,
    /// ‖p_r‖ ≤ ρ: the cone is undefined (cos φ imaginary), see [`eval`].
    pub inside: bool,
    /// ∂h/∂p_r.
    pub dh_dp: Vec3,
    /// ∂h/∂v_r.
    pub dh_dv: Vec3,
}

/// Lie derivatives of (47) along (50).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lie {
    /// L_f h = ∂h/∂p_r · v_r.
    pub lf: f64,
    /// L_g h^i = −∂h/∂v_r: the row multiplying u_i.
    pub lg_own: Vec3,
    /// L_g h^th = +∂h/∂v_r: the row multiplying u_th.
    pub lg_thr: Vec3,
}

/// Danger radius ρ = ‖p_r‖^d / D_s^(d−1) of (47), written D_s (r/D_s)^d so that it neither
/// overflows nor divides by zero; d = 0.5 gives √(r D_s), d = 0 the constant D_s.
/// A non-positive D_s means a point obstacle (ρ = 0).
pub fn danger_radius(r: f64, d: f64, d_s: f64) -> f64 {
    if d_s > 0.0 {
        d_s * (r / d_s).powf(d)
    } else {
        0.0
    }
}

/// Evaluates (47) and its gradient at (p_r, v_r) with exponent `d` and danger range `d_s`.
///
/// Inside the danger zone (‖p_r‖ ≤ ρ, i.e. ‖p_r‖ ≤ D_s for 0 < d < 1) the cone is undefined;
/// we take φ = 90° (s = 0), so h = p_rᵀv_r: safe iff the threat recedes. This is the limit of
/// (47) as ‖p_r‖ → ρ from outside, so h is continuous across the boundary.
///
/// At v_r = 0, ‖v_r‖ is not differentiable; we use the subgradient with v̂_r = 0, which gives
/// h = 0, ∂h/∂v_r = p_r (the correction then pushes straight away from the threat).
pub fn eval(p_r: &Vec3, v_r: &Vec3, d: f64, d_s: f64) -> VoCbf {
    let r = p_r.norm();
    let vn = v_r.norm();
    let p_hat = unit_or_none(p_r, 0.0).unwrap_or_else(Vec3::zeros);
    let v_hat = unit_or_none(v_r, 0.0).unwrap_or_else(Vec3::zeros);
    let rho = danger_radius(r, d, d_s);
    let s2 = r * r - rho * rho;
    let pv = p_r.dot(v_r);
    if !(rho.is_finite() && s2 > 0.0) {
        return VoCbf {
            h: pv,
            rho: if rho.is_finite() { rho } else { r },
            s: 0.0,
            inside: true,
            dh_dp: *v_r,
            dh_dv: *p_r,
        };
    }
    let s = s2.sqrt();
    // r > ρ ≥ 0 here, so r > 0.
    let ds_dr = (r - d * rho * rho / r) / s.max(S_FLOOR_REL * r);
    VoCbf {
        h: s * vn + pv,
        rho,
        s,
        inside: false,
        dh_dp: p_hat * (vn * ds_dr) + v_r,
        dh_dv: v_hat * s + p_r,
    }
}

/// Lie derivatives of (47) along the relative double integrator (50) (see module doc for
/// the corrected (51)).
pub fn lie(cbf: &VoCbf, v_r: &Vec3) -> Lie {
    Lie {
        lf: cbf.dh_dp.dot(v_r),
        lg_own: -cbf.dh_dv,
        lg_thr: cbf.dh_dv,
    }
}

/// Which reading of the worst-case threat term of (48)/(54) a constraint subtracts.
///
/// The threat's best move against the UAV is min over ‖u_th‖ ≤ a_thr,max of L_g h^th·u_th
/// = −a_thr,max‖L_g h^th‖ (erratum (48)/(52)–(55): the sign flips between the paper's lines;
/// this is the consistent min–max reading). The paper derives it on the boundary h = 0, where
/// v_r lies on the cone and ‖L_g h^th‖ = ‖s v̂_r + p_r‖ = √(r² − s²) = ρ, and prints (54) with
/// ρ·a_thr,max. Inside the safe set ‖L_g h^th‖ ≥ ρ (up to ~‖p_r‖, ~20× ρ at 4 km), so the two
/// readings agree on the boundary only.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Worst {
    /// No threat term (u_th = 0): the `vo-cbf-nothreat` ablation.
    None,
    /// The paper's printed (54): ρ·a_thr,max at every state, the worst case on the boundary.
    /// ψ ≥ 0 at h = 0 gives ḣ ≥ 0 there against every admissible threat, so {h ≥ 0} stays
    /// forward invariant (Nagumo) while the command is feasible; inside the set it promises
    /// only ḣ ≥ −κh − a_thr,max(‖L_g h^th‖ − ρ), not the class-K rate. `proposed`.
    Boundary,
    /// a_thr,max‖L_g h^th‖ at every state: ḣ ≥ −κh against every admissible threat wherever
    /// the state is, the robust CBF condition everywhere; it asks a dodge of far, slow threats
    /// that the boundary reading lets be. `vo-cbf-robust`.
    Everywhere,
}

impl Worst {
    /// The term subtracted from ψ for this reading.
    pub fn term(self, cbf: &VoCbf, lie: &Lie, a_thr_max: f64) -> f64 {
        let a = a_thr_max.max(0.0);
        match self {
            Worst::None => 0.0,
            Worst::Boundary => a * cbf.rho,
            Worst::Everywhere => a * lie.lg_thr.norm(),
        }
    }
}

/// The threat-aware robust constraint (48)/(54) on u_i against one threat, with h:
///
/// ψ(u_i) = L_f h + L_g h^i·u_i − W + κh ≥ 0,
///
/// W the worst-case threat term of the reading `worst` ([`Worst`]).
///
/// Behaviour worth knowing (it is the paper's law, kept as is): under [`Worst::Everywhere`]
/// ‖L_g h^th‖ ≈ ‖p_r‖ grows with distance like κh ≈ κ‖p_r‖‖v_r‖, so at relative speeds below
/// ~a_thr,max/κ (≈ 80–110 m/s with Table 1) the filter acts at any range, e.g. against a slow
/// threat chasing from behind (docs/reference-figures.md); ρ = √(‖p_r‖D_s) grows only with the
/// square root. And exactly on the line of sight (v_r ∥ −p_r) ∂h/∂v_r ∥ p_r, so the
/// correction is pure braking — the usual CBF deadlock; any lateral offset (≥ ~1 m at 4 km in
/// the tests) breaks it, and the exactly head-on case is left as the paper has it.
pub fn threat_constraint(
    p_r: &Vec3,
    v_r: &Vec3,
    d: f64,
    d_s: f64,
    kappa: f64,
    a_thr_max: f64,
    worst: Worst,
) -> (crate::safety::constraint::Constraint, VoCbf) {
    let cbf = eval(p_r, v_r, d, d_s);
    let l = lie(&cbf, v_r);
    let con = crate::safety::constraint::Constraint {
        a: l.lg_own,
        c: l.lf - worst.term(&cbf, &l, a_thr_max) + kappa * cbf.h,
    };
    (con, cbf)
}
