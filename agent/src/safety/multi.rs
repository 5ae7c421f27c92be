//! Beyond the paper: `vo-cbf-multi`, the constraint of `vo-cbf-horizon` against every threat
//! that matters, not only the nearest.
//!
//! ## Why
//! (56) constrains the nearest observed threat only. Range is a poor measure of danger when
//! threats close at different speeds: a threat 350 m away closing at 540 m/s is 0.6 s from the
//! UAV, one 200 m away and receding is no danger at all. While the nearest one holds the
//! constraint, a farther, faster one is invisible to the filter, and by the time it becomes the
//! nearest its barrier h can be far negative, with less time left than a saturated dodge needs.
//!
//! ## The layer
//! Let T_h be the horizon of [`horizon`] and t_reach(j) the shortest
//! time in which threat j, flying any course at up to V_thr,max, can be inside the danger zone
//! (radius D_s) of a UAV that keeps its velocity ([`time_to_reach`]; t_reach ≤ T_h exactly when
//! the horizon's reach gap is ≤ 0). The layer constrains
//!
//! - the nearest threat m of (56), always, so it is never looser than `vo-cbf-horizon`, and
//! - every other observed threat with t_reach ≤ T_h,
//!
//! each with `vo-cbf-horizon`'s constraint ψ_j(u) = L_f h_j + L_g h_j^i·u − w_j·W_j + κh_j ≥ 0
//! (W_j the worst-case term of the reading [`horizon::READING`],
//! w_j = 1 for every threat within the horizon), all together with the peer half-space in one
//! exact QP ([`qp::solve_all`](crate::safety::qp::solve_all)). The constraints are put in order
//! of imminence: first the threats on a collision course (h_j < 0: the relative velocity inside
//! the cone), then the others, each group by t_reach, then range. A threat outside its cone
//! cannot hit without changing course, so under conflict its constraint is the first to give
//! way: on development seed 77 of paper-4.2, ordering by t_reach alone kept a nearer threat
//! passing 400 m wide and dropped the one 1.6 km out on a collision course, which killed.
//!
//! ## Conflicting constraints
//! The paper names infeasibility as its reason for keeping one threat (56): two half-spaces
//! and the ball ‖u‖ ≤ a_uav,max may have no common point. The exact QP says when that is so.
//! Then the layer drops constraints from the least imminent end — the peer first, then the
//! threat farthest in time — and solves again, until a feasible set remains. When even the
//! most imminent threat alone cannot be met within the ball, the filter's fallback
//! ([`constraint::bound`](crate::safety::constraint::bound)) takes the bounded command nearest
//! to meeting it.
//!
//! ## What it guarantees
//! - **Every constraint it keeps holds** at the command, exactly (to round-off): the QP's
//!   solution satisfies each kept half-space and the ball. For a kept threat within the
//!   horizon (w_j = 1) that is the robust condition ḣ_j ≥ −κh_j against every admissible
//!   acceleration of threat j: {h_j ≥ 0} is forward invariant and h_j < 0 recovers at rate κ,
//!   for all kept threats jointly.
//! - **Never looser than `vo-cbf-horizon`:** the nearest threat's constraint is always in the
//!   set, and under conflict it is dropped only for a more imminent threat; when all constraints
//!   are feasible together (the usual case), the command satisfies `vo-cbf-horizon`'s.
//! - **What is not promised:** a threat outside the horizon can still be unconstrained; by the
//!   definition of t_reach it cannot reach the danger zone within T_h unless the UAV turns
//!   towards it, and then it enters the set on the next tick. Dropped constraints under
//!   conflict are the price of a bounded acceleration; the order keeps the threat that can hit
//!   first.

use crate::safety::constraint::Constraint;
use crate::safety::horizon;
use hawk_model::frame::v3;
use hawk_model::msg::Track;
use hawk_model::Vec3;

/// The shortest time (s, ≥ 0) in which a threat at relative position `p_r` (threat − UAV),
/// flying any course at up to `v_thr_max`, can be within `d_s` of a UAV that keeps velocity
/// `v_own`; +∞ when it never can. 0 when it already is.
///
/// ‖p_r − v_own·t‖ ≤ d_s + V·t is, both sides being non-negative, q(t) = A t² − 2B t + C ≤ 0
/// with A = ‖v_own‖² − V², B = p_rᵀv_own + d_s V, C = ‖p_r‖² − d_s². With C > 0 the smallest
/// positive root is C / (B + √(B² − AC)) whenever the denominator is positive (for A > 0 that
/// needs B > 0, for A < 0 it always holds, for A = 0 it is C/2B); otherwise q stays positive.
/// The quotient form avoids the cancellation of (B − √·)/A.
pub fn time_to_reach(p_r: &Vec3, v_own: &Vec3, v_thr_max: f64, d_s: f64) -> f64 {
    let v = v_thr_max.max(0.0);
    let d_s = d_s.max(0.0);
    let c = p_r.norm_squared() - d_s * d_s;
    if c.is_nan() {
        return f64::INFINITY;
    }
    if c <= 0.0 {
        return 0.0;
    }
    let a = v_own.norm_squared() - v * v;
    let b = p_r.dot(v_own) + d_s * v;
    let disc = b * b - a * c;
    if disc.is_nan() || disc < 0.0 {
        return f64::INFINITY;
    }
    let den = b + disc.sqrt();
    if den > 0.0 && den.is_finite() {
        c / den
    } else {
        f64::INFINITY
    }
}

/// One threat constraint of the layer, with what orders it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThreatConstraint {
    /// The threat's id.
    pub id: u32,
    /// `vo-cbf-horizon`'s constraint on the UAV's command.
    pub constraint: Constraint,
    /// h of (47) against this threat.
    pub h: f64,
    /// The threat's [`time_to_reach`] (s).
    pub t_reach: f64,
    /// Its range ‖p_r‖ (m).
    pub range: f64,
}

/// Geometry the layer reads, besides the threats.
#[derive(Debug, Clone, Copy)]
pub struct Layer {
    /// Exponent d of ρ (47).
    pub d: f64,
    /// Danger radius D_s of the threat constraints (m).
    pub d_s: f64,
    /// κ of (57).
    pub kappa: f64,
    /// a_thr,max (m/s²).
    pub a_thr_max: f64,
    /// V_thr,max (m/s).
    pub v_thr_max: f64,
    /// Horizon T_h (s).
    pub t_h: f64,
}

/// The constraints of the layer for the UAV at `own_pos` with velocity `own_vel`: the nearest
/// threat `nearest` (56) and every other one of `threats` that can reach the danger zone within
/// the horizon, most imminent first (on a collision course before not, then t_reach, range,
/// id). Threats with non-finite
/// data are left out, as in (56).
pub fn constraints(
    own_pos: &Vec3,
    own_vel: &Vec3,
    threats: &[Track],
    nearest: Option<u32>,
    layer: &Layer,
) -> Vec<ThreatConstraint> {
    let mut out: Vec<ThreatConstraint> = threats
        .iter()
        .filter(|t| t.pos.iter().chain(t.vel.iter()).all(|x| x.is_finite()))
        .filter_map(|t| {
            let p_r = v3(t.pos) - own_pos;
            let v_r = v3(t.vel) - own_vel;
            let t_reach = time_to_reach(&p_r, own_vel, layer.v_thr_max, layer.d_s);
            if Some(t.id) != nearest && (t_reach.is_nan() || t_reach > layer.t_h) {
                return None;
            }
            let (constraint, cbf, _) = horizon::threat_constraint(
                &p_r,
                &v_r,
                own_vel,
                layer.d,
                layer.d_s,
                layer.kappa,
                layer.a_thr_max,
                layer.v_thr_max,
                layer.t_h,
                horizon::READING,
            );
            Some(ThreatConstraint {
                id: t.id,
                constraint,
                h: cbf.h,
                t_reach,
                range: p_r.norm(),
            })
        })
        .collect();
    out.sort_by(|a, b| {
        (a.h >= 0.0)
            .cmp(&(b.h >= 0.0))
            .then(a.t_reach.total_cmp(&b.t_reach))
            .then(a.range.total_cmp(&b.range))
            .then(a.id.cmp(&b.id))
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Table 1's values, D_s_thr = 50 m and T_h = 10 s.
    fn table_1_layer() -> Layer {
        Layer {
            d: 0.5,
            d_s: 50.0,
            kappa: 0.25,
            a_thr_max: 20.0,
            v_thr_max: 350.0,
            t_h: 10.0,
        }
    }

    /// The first t on a fine grid at which the reach condition holds.
    fn reach_by_grid(p_r: &Vec3, v: &Vec3, vt: f64, ds: f64, t_max: f64) -> f64 {
        (0..=400_000)
            .map(|k| t_max * k as f64 / 400_000.0)
            .find(|&t| (p_r - v * t).norm() <= ds + vt * t)
            .unwrap_or(f64::INFINITY)
    }

    #[test]
    fn head_on_reach_is_range_over_closing_speed() {
        // 5 km ahead, UAV 300 m/s towards it, threat up to 250 m/s: (5000 − 50)/550 s.
        let t = time_to_reach(
            &Vec3::new(5000.0, 0.0, 0.0),
            &Vec3::new(300.0, 0.0, 0.0),
            250.0,
            50.0,
        );
        assert!((t - 4950.0 / 550.0).abs() < 1e-9, "{t}");
        // Inside the zone already.
        assert_eq!(
            time_to_reach(&Vec3::new(10.0, 0.0, 0.0), &Vec3::zeros(), 0.0, 50.0),
            0.0
        );
        // A slower threat behind a faster UAV never reaches it.
        let t = time_to_reach(
            &Vec3::new(-3000.0, 0.0, 0.0),
            &Vec3::new(330.0, 0.0, 0.0),
            300.0,
            50.0,
        );
        assert_eq!(t, f64::INFINITY);
    }

    #[test]
    fn closed_form_matches_a_grid() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..300 {
            let p = Vec3::new(
                rng.random_range(-6e3..6e3),
                rng.random_range(-6e3..6e3),
                rng.random_range(-1e3..1e3),
            );
            let v = Vec3::new(
                rng.random_range(-400.0..400.0),
                rng.random_range(-400.0..400.0),
                rng.random_range(-40.0..40.0),
            );
            let vt = rng.random_range(0.0..400.0);
            let t = time_to_reach(&p, &v, vt, 50.0);
            let g = reach_by_grid(&p, &v, vt, 50.0, 40.0);
            if g.is_finite() {
                // The grid can only find it later, by at most one step.
                assert!(t <= g + 1e-9 && g - t <= 40.0 / 400_000.0 + 1e-9, "{t} {g}");
            } else {
                assert!(t > 40.0 - 1e-6, "closed {t}, grid found none within 40 s");
            }
        }
    }

    #[test]
    fn the_horizon_agrees_with_the_reach_gap() {
        use crate::safety::horizon::reach_gap;
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for _ in 0..2000 {
            let p = Vec3::new(
                rng.random_range(-8e3..8e3),
                rng.random_range(-8e3..8e3),
                rng.random_range(-1e3..1e3),
            );
            let v = Vec3::new(
                rng.random_range(-400.0..400.0),
                rng.random_range(-400.0..400.0),
                0.0,
            );
            let vt = rng.random_range(0.0..400.0);
            let t = time_to_reach(&p, &v, vt, 50.0);
            let g = reach_gap(&p, &v, vt, 10.0, 50.0);
            // Away from the boundary (within round-off of it either answer is right).
            if g.abs() > 1e-6 {
                assert_eq!(t <= 10.0, g <= 0.0, "t_reach {t}, gap {g}");
            }
        }
    }

    #[test]
    fn a_threat_on_a_collision_course_comes_before_a_sooner_one_passing_wide() {
        let own = Vec3::zeros();
        let vel = Vec3::new(300.0, 0.0, 0.0);
        let layer = table_1_layer();
        // A: 1.2 km ahead, 400 m to the side (outside its cone, ρ ≈ 245 m). B: 1.6 km ahead,
        // 20 m off the line: on a collision course, though A could reach the UAV sooner.
        let a = Track {
            id: 0,
            pos: [1200.0, 400.0, 0.0],
            vel: [-300.0, 0.0, 0.0],
        };
        let b = Track {
            id: 1,
            pos: [1600.0, 20.0, 0.0],
            vel: [-300.0, 0.0, 0.0],
        };
        let cs = constraints(&own, &vel, &[a, b], Some(0), &layer);
        assert!(cs.iter().find(|c| c.id == 0).unwrap().t_reach < cs[0].t_reach);
        assert_eq!(cs.iter().map(|c| c.id).collect::<Vec<_>>(), vec![1, 0]);
        assert!(cs[0].h < 0.0 && cs[1].h >= 0.0);
    }

    #[test]
    fn orders_by_time_not_range_and_keeps_the_nearest() {
        let own = Vec3::zeros();
        let vel = Vec3::new(300.0, 0.0, 0.0);
        let track = |id, pos: [f64; 3], vel: [f64; 3]| Track { id, pos, vel };
        let threats = [
            // Nearest, but behind and slow: never reaches within the horizon.
            track(0, [-1000.0, 30.0, 0.0], [250.0, 0.0, 0.0]),
            // Far, head-on and fast: the most imminent.
            track(1, [3500.0, 40.0, 0.0], [-250.0, 0.0, 0.0]),
            // Far to the side, receding: out of the horizon.
            track(2, [0.0, 3900.0, 0.0], [0.0, 250.0, 0.0]),
        ];
        let layer = table_1_layer();
        let cs = constraints(&own, &vel, &threats, Some(0), &layer);
        let ids: Vec<u32> = cs.iter().map(|c| c.id).collect();
        assert_eq!(ids, vec![1, 0]);
        assert!(cs[0].t_reach < 10.0 && cs[1].t_reach > 10.0);
    }
}
