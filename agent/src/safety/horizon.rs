//! Beyond the paper: `vo-cbf-horizon`, the VO-CBF whose worst-case threat term counts a
//! threat only while it could reach the danger zone within a horizon T_h.
//!
//! ## Why
//! The robust constraint (48)/(54) subtracts a_thr,max‖L_g h^th‖ = a_thr,max‖∂h/∂v_r‖ at every
//! range. Outside the cone κh/‖∂h/∂v_r‖ ≈ κ‖v_r‖, so whenever the relative speed is below
//! ≈ a_thr,max/κ (80 m/s with Table 1) the constraint demands a dodge, closing or not — and the
//! velocity matching of (9) drives every chasing threat into exactly that regime. A threat
//! 3 km behind a 330 m/s UAV needs ~150 s to reach it, yet makes it dodge in the last seconds
//! before arrival and miss its 20 m capture sphere (docs/reference-figures.md).
//!
//! ## The change (one term of (48))
//! ψ_h(u_i) = L_f h + L_g h^i·u_i − w·a_thr,max‖L_g h^th‖ + κh ≥ 0,  w ∈ [0, 1],
//!
//! with h, L_f h, L_g h of (47)/(51) unchanged and w a function of the reach gap
//!
//! g = min_{t ∈ [0, T_h]} ( ‖p_r − v_i t‖ − V_thr,max·t ) − D_s:
//!
//! the threat, flying any course at up to V_thr,max, can be inside the UAV's danger zone of
//! radius D_s at some t ≤ T_h, with the UAV keeping its velocity v_i, iff g ≤ 0. Then w = 1
//! (the paper's constraint); w falls smoothly (C¹ smoothstep) to 0 as g grows to
//! [`band`] = V_thr,max·1 s, the gap one second of the threat's flight closes. g is continuous
//! in the state (a minimum of continuous functions over a fixed interval), so w is too, and
//! the constraint has no jump. ‖p_r − v_i t‖ − V t is convex in t, so its minimum on
//! [0, T_h] is its stationary point clamped to the interval, in closed form ([`reach_gap`]).
//!
//! ## What it still guarantees, and under which assumptions
//! - **Never looser than the ablation.** w ≥ 0, so ψ_h(u) ≤ ψ_0(u) (the `vo-cbf-nothreat`
//!   constraint): any command satisfying ψ_h ≥ 0 satisfies ψ_0 ≥ 0, and the velocity obstacle
//!   itself is enforced at every range exactly as in the ablation.
//! - **Inside the horizon it is the paper's constraint.** While g ≤ 0, w = 1 and ψ_h = ψ of
//!   (48) with the worst threat acceleration: ḣ ≥ −κh for every ‖u_th‖ ≤ a_thr,max, so
//!   {h ≥ 0} is forward invariant and h < 0 recovers at rate κ — with the paper's caveat that
//!   the command must be feasible within ‖u_i‖ ≤ a_uav,max (the proof of Theorem 1 drops the
//!   drift term; saturation is recorded).
//! - **Outside it nothing can reach the danger zone within T_h**, under assumptions A1–A2:
//!   (A1) the threat's speed never exceeds V_thr,max (the threat model (7)–(9) bounds it);
//!   (A2) the UAV holds its velocity over the horizon. g > 0 then proves ‖p_th(t) − p_i(t)‖ >
//!   D_s for all t ∈ [0, T_h] whatever the threat does (its reachable set is a ball of radius
//!   V_thr,max·t; the threat's acceleration bound only shrinks it). The estimate is made anew
//!   every tick, so (A2) need only hold for the next tick as long as the threat stays outside
//!   the horizon; a UAV that turns towards a threat shortens g and brings the full term back.
//! - **What is given up:** between T_h and the reach time, the robust margin against a
//!   worst-case threat acceleration. The danger is thus that a threat enters the horizon with
//!   h < 0 (a VO violated only by the threat's manoeuvre, since the VO itself was kept); from
//!   there the full term applies and h recovers at rate κ. T_h = 10 s (Table 1 extension
//!   `T_h`): at a_uav,max = 30 m/s² a UAV displaces itself ½·a·T_h² = 1.5 km sideways in T_h, far
//!   more than any danger radius ρ = √(r·D_s) at the ranges a threat covers in that time.

use crate::safety::constraint::Constraint;
use crate::safety::vo_cbf;
use hawk_model::Vec3;

/// The reading of the worst-case term ([`vo_cbf::Worst`]) that `vo-cbf-horizon` weights.
pub const READING: vo_cbf::Worst = vo_cbf::Worst::Everywhere;

/// The width of the smoothing of w in metres of reach gap: one second of the threat's flight.
pub fn band(v_thr_max: f64) -> f64 {
    v_thr_max.max(0.0) * 1.0
}

/// The reach gap g of the module docs: ≤ 0 iff a threat at relative position `p_r` (threat −
/// UAV), flying at up to `v_thr_max`, can be within `d_s` of a UAV holding velocity `v_own` at
/// some t ∈ [0, t_h]. Finite for finite input.
pub fn reach_gap(p_r: &Vec3, v_own: &Vec3, v_thr_max: f64, t_h: f64, d_s: f64) -> f64 {
    let t_h = t_h.max(0.0);
    let v = v_thr_max.max(0.0);
    let s = v_own.norm();
    // f(t) = ‖p_r − v_own t‖ − v t, convex. Decompose p_r along v̂_own: a, and across it: b.
    let f = |t: f64| (p_r - v_own * t).norm() - v * t;
    let t_star = if s > v && s > 0.0 {
        let a = p_r.dot(v_own) / s;
        let b = (p_r.norm_squared() - a * a).max(0.0).sqrt();
        // f'(t) = 0 at s·t − a = v·b/√(s² − v²).
        (a + v * b / (s * s - v * v).sqrt()) / s
    } else {
        // Not faster than the threat: f' ≤ s − v ≤ 0, the gap only shrinks.
        t_h
    };
    let t = if t_star.is_finite() {
        t_star.clamp(0.0, t_h)
    } else {
        t_h
    };
    f(t) - d_s
}

/// w of the module docs: 1 for g ≤ 0, 0 for g ≥ `band`, a C¹ smoothstep between. A band of
/// 0 is a hard switch at g = 0; a NaN gap counts the threat (w = 1).
pub fn weight(gap: f64, band: f64) -> f64 {
    if gap.is_nan() || gap <= 0.0 {
        return 1.0;
    }
    if band.is_nan() || band <= 0.0 || gap >= band {
        return 0.0;
    }
    let x = gap / band;
    1.0 - x * x * (3.0 - 2.0 * x)
}

/// The horizon constraint ψ_h against one threat, with h and the weight w: the worst-case
/// term of the reading `worst` ([`vo_cbf::Worst`]) weighted by w.
#[allow(clippy::too_many_arguments)]
pub fn threat_constraint(
    p_r: &Vec3,
    v_r: &Vec3,
    v_own: &Vec3,
    d: f64,
    d_s: f64,
    kappa: f64,
    a_thr_max: f64,
    v_thr_max: f64,
    t_h: f64,
    worst: vo_cbf::Worst,
) -> (Constraint, vo_cbf::VoCbf, f64) {
    let w = weight(reach_gap(p_r, v_own, v_thr_max, t_h, d_s), band(v_thr_max));
    let cbf = vo_cbf::eval(p_r, v_r, d, d_s);
    let l = vo_cbf::lie(&cbf, v_r);
    let con = Constraint {
        a: l.lg_own,
        c: l.lf - w * worst.term(&cbf, &l, a_thr_max) + kappa * cbf.h,
    };
    (con, cbf, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force over a fine grid of t.
    fn gap_by_grid(p_r: &Vec3, v: &Vec3, vt: f64, th: f64, ds: f64) -> f64 {
        (0..=200_000)
            .map(|k| th * k as f64 / 200_000.0)
            .map(|t| (p_r - v * t).norm() - vt * t)
            .fold(f64::INFINITY, f64::min)
            - ds
    }

    #[test]
    fn a_chaser_far_behind_is_outside_the_horizon() {
        // 3 km behind a 330 m/s UAV, V_thr,max = 350: reach after ~148 s.
        let p_r = Vec3::new(-3000.0, 0.0, 0.0);
        let v = Vec3::new(330.0, 0.0, 0.0);
        let g = reach_gap(&p_r, &v, 350.0, 10.0, 40.0);
        assert!((g - (3000.0 - 200.0 - 40.0)).abs() < 1e-9, "{g}");
        assert_eq!(weight(g, band(350.0)), 0.0);
        // Within the horizon it could: reach time (3000 − 40)/20 = 148 s.
        let g = reach_gap(&p_r, &v, 350.0, 150.0, 40.0);
        assert!(g < 0.0);
    }

    #[test]
    fn a_head_on_threat_is_inside_the_horizon() {
        let p_r = Vec3::new(4000.0, 100.0, 0.0);
        let v = Vec3::new(330.0, 0.0, 0.0);
        let g = reach_gap(&p_r, &v, 350.0, 10.0, 40.0);
        assert!(g < 0.0, "{g}");
        assert_eq!(weight(g, band(350.0)), 1.0);
    }

    #[test]
    fn closed_form_matches_a_grid() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..300 {
            let p = Vec3::new(
                rng.random_range(-8e3..8e3),
                rng.random_range(-8e3..8e3),
                rng.random_range(-2e3..2e3),
            );
            let v = Vec3::new(
                rng.random_range(-400.0..400.0),
                rng.random_range(-400.0..400.0),
                rng.random_range(-50.0..50.0),
            );
            let vt = rng.random_range(0.0..450.0);
            let th = rng.random_range(0.0..30.0);
            let g = reach_gap(&p, &v, vt, th, 40.0);
            let b = gap_by_grid(&p, &v, vt, th, 40.0);
            // The grid can only overestimate the minimum.
            assert!(g <= b + 1e-6 && b - g < 1.0, "closed {g} grid {b}");
        }
    }

    #[test]
    fn weight_is_monotone_and_continuous() {
        let b = 350.0;
        let mut last = 1.0;
        for k in 0..=1000 {
            let w = weight(-10.0 + k as f64, b);
            assert!((0.0..=1.0).contains(&w) && w <= last + 1e-15);
            assert!((last - w).abs() < 0.01);
            last = w;
        }
        assert_eq!(weight(f64::NAN, b), 1.0);
        assert_eq!(weight(1.0, 0.0), 0.0);
    }
}
