//! Multi-threat interception model, eqs. (7)–(12).
//!
//! Each threat is a double integrator (7) driven by an attraction toward the UAVs it detects
//! (9)–(10) and a repulsion from the other threats close to it (11)–(12), u_th = u_att + u_avo
//! (8), bounded by a_thr,max; its speed is bounded by V_thr,max.
//!
//! Errata applied (docs/errata.md, (10) and (11)):
//! - (10): the printed exponent +(1+d²)/D_det,thr² makes the attraction grow with distance;
//!   the text says threats are "accelerated by the attraction of UAVs", so the exponent is
//!   negative: k = K·exp(−(1+d²)/D_det,thr²), strongest up close.
//! - (11): the printed sum runs over the attack set of UAVs; a threat avoids *other threats*,
//!   so the sum is over threats k ≠ j with ‖p_th,j − p_th,k‖ ≤ D_avoid,thr.

use crate::dynamics::saturate_accel;
use crate::frame::{unit_or_none, Vec3};
use crate::params::Params;
use crate::state::ThreatState;

/// Distances (m) and relative speeds (m/s) below this have no direction: such a pair
/// contributes nothing to (9) or (11) instead of a 0/0.
const DIR_EPS: f64 = 1e-9;

/// Eq. (10) with the erratum: the distance weight exp(−(1+d²)/D_det,thr²) shared by k_ap and
/// k_av (multiply by K_ap or K_av).
pub fn attraction_weight(d: f64, d_det_thr: f64) -> f64 {
    if d_det_thr.is_nan() || d_det_thr <= 0.0 {
        return 0.0;
    }
    (-(1.0 + d * d) / (d_det_thr * d_det_thr)).exp()
}

/// Eq. (12): k_sp = K_sp (D_avoid,thr − d)/D_avoid,thr, the repulsion gain between two threats
/// d apart; zero at and beyond D_avoid,thr (and for a non-positive range).
pub fn avoidance_gain(d: f64, k_sp: f64, d_avoid_thr: f64) -> f64 {
    if d_avoid_thr.is_nan() || d_avoid_thr <= 0.0 || d >= d_avoid_thr {
        return 0.0;
    }
    k_sp * (d_avoid_thr - d) / d_avoid_thr
}

/// Eqs. (8)–(12): the acceleration command of threat `j`, saturated to ‖u‖ ≤ a_thr,max.
///
/// `uavs` holds (position, velocity) of the live UAVs. The attack set A_j of (10) is the UAVs
/// within D_det,thr (inclusive); each contributes k_ap·(unit LOS) + k_av·(unit relative
/// velocity) (9). Every other threat within D_avoid,thr contributes the repulsion (11)–(12).
/// A unit vector of a zero-norm difference (coincident positions, equal velocities) is
/// undefined: that term contributes nothing. An out-of-range `j` gets zero.
pub fn threat_accel(j: usize, threats: &[ThreatState], uavs: &[(Vec3, Vec3)], p: &Params) -> Vec3 {
    let Some(me) = threats.get(j) else {
        return Vec3::zeros();
    };
    let mut u = Vec3::zeros();

    for (pos, vel) in uavs {
        let los = pos - me.pos;
        let d = los.norm();
        // A NaN distance compares false and is skipped with the out-of-range UAVs.
        let in_attack_set = d <= p.D_det_thr;
        if !in_attack_set {
            continue;
        }
        let w = attraction_weight(d, p.D_det_thr);
        if let Some(e) = unit_or_none(&los, DIR_EPS) {
            u += p.K_ap * w * e;
        }
        if let Some(e) = unit_or_none(&(vel - me.vel), DIR_EPS) {
            u += p.K_av * w * e;
        }
    }

    for (k, other) in threats.iter().enumerate() {
        if k == j {
            continue;
        }
        let away = me.pos - other.pos;
        let d = away.norm();
        if let Some(e) = unit_or_none(&away, DIR_EPS) {
            u += avoidance_gain(d, p.K_sp, p.D_avoid_thr) * e;
        }
    }

    saturate_accel(&u, p.a_thr_max)
}

/// Integrates (7) over `dt` with `u` held: exact for constant u
/// (p ← p + v·dt + u·dt²/2, v ← v + u·dt), then ‖v‖ clamped to V_thr,max (direction kept).
///
/// `u` is saturated to a_thr,max first: a no-op for the output of [`threat_accel`], and it
/// keeps the vehicle limit true for any caller. The position uses the unclamped velocity of
/// the step (the clamp models a speed limit reached within the step, at most one step late).
/// A `dt` that is not positive and finite returns `s` unchanged.
pub fn step_threat(s: &ThreatState, u: &Vec3, dt: f64, p: &Params) -> ThreatState {
    if !(dt.is_finite() && dt > 0.0) {
        return *s;
    }
    let u = saturate_accel(u, p.a_thr_max);
    ThreatState {
        pos: s.pos + s.vel * dt + u * (0.5 * dt * dt),
        vel: saturate_accel(&(s.vel + u * dt), p.V_thr_max),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attraction_decays_with_distance() {
        let d = 6000.0;
        assert!(attraction_weight(0.0, d) > attraction_weight(3000.0, d));
        assert!(attraction_weight(3000.0, d) > attraction_weight(6000.0, d));
        assert!((attraction_weight(6000.0, d) - (-(1.0 + 36e6) / 36e6f64).exp()).abs() < 1e-15);
        assert_eq!(attraction_weight(10.0, 0.0), 0.0);
    }

    #[test]
    fn avoidance_gain_is_linear_and_zero_outside() {
        assert_eq!(avoidance_gain(0.0, 5.0, 1000.0), 5.0);
        assert!((avoidance_gain(250.0, 5.0, 1000.0) - 3.75).abs() < 1e-12);
        assert_eq!(avoidance_gain(1000.0, 5.0, 1000.0), 0.0);
        assert_eq!(avoidance_gain(1500.0, 5.0, 1000.0), 0.0);
        assert_eq!(avoidance_gain(1.0, 5.0, 0.0), 0.0);
    }

    #[test]
    fn out_of_range_index_is_zero() {
        assert_eq!(threat_accel(3, &[], &[], &Params::default()), Vec3::zeros());
    }
}
