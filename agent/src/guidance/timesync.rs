//! Time synchronisation guidance, paper §3.2.2, eqs. (40)–(46), with the errata of docs/errata.md.
//!
//! Per tick: own time-to-go (40) → local average t̂_go (41) → speed error from the desired
//! speed (42) → first-order low-pass (44) → axial acceleration along v (45) → composed with the
//! pursuit term inside a_max (46). [`sync_step`] runs the chain.

use hawk_model::frame::unit_or_none;
use hawk_model::{Params, Vec3};

/// Minimum closing speed (m/s) in (40), whatever the geometry.
pub const MIN_CLOSING_SPEED: f64 = 1.0;

/// The closing speed in (40) is also bounded below by this fraction of the relative speed
/// ‖v − v_t‖ (i.e. once the relative velocity is more than 60° off the LOS, t_go stops
/// growing). A UAV that flies away from its target will turn toward it; r/(−ṙ) would report
/// a huge t_go that drags the neighbours' average (41) with it. The floor caps t_go at
/// 2r/‖v − v_t‖, the right order for "turn, then fly there".
pub const CLOSING_FLOOR_FRACTION: f64 = 0.5;

/// Smallest time constant (s) the filter (44) accepts: a_t = S/τ would be unbounded as τ → 0.
pub const MIN_TAU: f64 = 1e-3;

/// Range (m) below which the UAV counts as at its target: t_go is 0+ and no speed command.
const MIN_RANGE: f64 = 1e-6;

/// Finite and strictly positive (false for NaN).
fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// Time-to-go t_go = r / c, eq. (40), with c = −ṙ the closing speed.
///
/// Erratum (docs/errata.md, (40)): −r/ṙ is negative or infinite when not closing. The closing
/// speed is bounded below by max([`MIN_CLOSING_SPEED`], [`CLOSING_FLOOR_FRACTION`]·‖v − v_t‖),
/// so t_go is finite and positive for every finite input (a receding target included).
/// Coincident positions give t_go = 0.
pub fn time_to_go(p: &Vec3, v: &Vec3, p_t: &Vec3, v_t: &Vec3, _prm: &Params) -> f64 {
    let los = p_t - p;
    let r = los.norm();
    if !(r.is_finite() && r >= MIN_RANGE) {
        return 0.0;
    }
    let v_c = v - v_t;
    let closing = v_c.dot(&los) / r;
    let floor = MIN_CLOSING_SPEED.max(CLOSING_FLOOR_FRACTION * v_c.norm());
    let c = if closing.is_finite() {
        closing.max(floor)
    } else {
        floor
    };
    let t = r / c;
    if t.is_finite() {
        t
    } else {
        r / MIN_CLOSING_SPEED
    }
}

/// Desired time-to-go t̂_go, eq. (41): the mean over the own t_go (c_ii = 1) and the t_go of
/// every neighbour heard this tick.
///
/// Erratum (docs/errata.md, (41)): the sum runs over the neighbours' t_go,j (the text writes
/// t_go,i). A neighbour value that is not finite and positive is ignored (a corrupt message
/// must not poison the average); so is a bad own value, and with nothing usable the own value
/// is returned unchanged.
pub fn consensus_t_go(own: f64, neighbours: &[f64]) -> f64 {
    let ok = |t: &f64| t.is_finite() && *t > 0.0;
    let (sum, n) = std::iter::once(own)
        .chain(neighbours.iter().copied())
        .filter(ok)
        .fold((0.0, 0usize), |(s, n), t| (s + t, n + 1));
    if n == 0 {
        own
    } else {
        sum / n as f64
    }
}

/// cos∠(p_t − p, v − v_t), clipped at 0 (zero for no LOS or no relative velocity).
fn closing_cos(p: &Vec3, v: &Vec3, p_t: &Vec3, v_t: &Vec3) -> f64 {
    let los = p_t - p;
    let v_c = v - v_t;
    let denom = los.norm() * v_c.norm();
    if !positive(denom) {
        return 0.0;
    }
    (los.dot(&v_c) / denom).clamp(0.0, 1.0)
}

/// Desired speed V̂ for a time-to-go `t`, eq. (42): V̂ = r·cos∠(p_t − p, v − v_t) / t.
///
/// Erratum (docs/errata.md, (42)): the printed (p − p_t)ᵀ(v − v_t) is negative while closing;
/// the sign is flipped. The cosine is clipped at 0: when the relative velocity points away
/// from the target the speed cannot shorten the time (pursuit turns the UAV first), so
/// there is no speed demand rather than a reversed one. `t` not finite and positive gives 0.
pub fn desired_speed(p: &Vec3, v: &Vec3, p_t: &Vec3, v_t: &Vec3, t: f64) -> f64 {
    if !positive(t) {
        return 0.0;
    }
    let r = (p_t - p).norm();
    let out = r * closing_cos(p, v, p_t, v_t) / t;
    if out.is_finite() {
        out
    } else {
        0.0
    }
}

/// Speed error e = V̂(t̂_go) − V̂(t_go,i), the input of the filter (44).
///
/// Erratum (docs/errata.md, (42)–(43)): V̂ − V_i compares a closing-speed demand with the own
/// speed and is not zero for a synchronised swarm. Both sides here are (42), evaluated at the
/// desired and at the own time-to-go, so e = 0 exactly when t_go,i = t̂_go, e > 0 (speed up)
/// when the UAV is late (t_go,i > t̂_go).
pub fn speed_error(p: &Vec3, v: &Vec3, p_t: &Vec3, v_t: &Vec3, t_go: f64, t_go_hat: f64) -> f64 {
    desired_speed(p, v, p_t, v_t, t_go_hat) - desired_speed(p, v, p_t, v_t, t_go)
}

/// Filter state S of eq. (44).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TimeSync {
    s: f64,
}

impl TimeSync {
    /// A filter at rest (S = 0).
    pub fn new() -> Self {
        TimeSync { s: 0.0 }
    }

    /// The filter state S (m/s).
    pub fn state(&self) -> f64 {
        self.s
    }

    /// Advance the filter by `dt` with input `e` and return the axial acceleration a_t (m/s²).
    ///
    /// Erratum (docs/errata.md, (44)): Ṡ = −τS + e, n = Ṡ/g pulls the speed back to its initial
    /// value; instead a first-order low-pass τṠ = −S + e with a_t = S/τ (a speed-error
    /// feedback of gain 1/τ without derivative kick). Integrated exactly for e held over the
    /// step: S ← e + (S − e)·e^(−dt/τ), stable for every dt. τ is bounded below by [`MIN_TAU`];
    /// a non-finite e counts as 0 and a dt that is not finite and positive leaves S unchanged.
    pub fn step(&mut self, e: f64, dt: f64, tau: f64) -> f64 {
        let tau = if tau.is_finite() {
            tau.max(MIN_TAU)
        } else {
            MIN_TAU
        };
        let e = if e.is_finite() { e } else { 0.0 };
        if dt > 0.0 && dt.is_finite() {
            let alpha = (-dt / tau).exp();
            self.s = e + (self.s - e) * alpha;
        }
        if !self.s.is_finite() {
            self.s = 0.0;
        }
        self.s / tau
    }
}

/// Time-sync acceleration u_t = a_t·v̂, eq. (45).
///
/// Erratum (docs/errata.md, (45)): u is the net kinematic acceleration and gravity enters only
/// through (3)–(5), so the printed g·[0,0,−1]ᵀ is not added. No velocity (or a non-finite
/// a_t) gives zero.
pub fn u_time(v: &Vec3, a_t: f64) -> Vec3 {
    match unit_or_none(v, 1e-9) {
        Some(v_hat) if a_t.is_finite() => v_hat * a_t,
        _ => Vec3::zeros(),
    }
}

/// Nominal command u_nom = u_p + u_t, eq. (46), bounded by ‖u_nom‖ ≤ a_max.
///
/// Erratum (docs/errata.md, (46)): the lateral pursuit term is served first and the speed term
/// gets what is left. "Lateral" is the part of u_p perpendicular to v; any part of u_p along v
/// is counted with the speed term (pursuit's (36)–(37) are exactly lateral, so then this is
/// u_p vs u_t). If the lateral part alone reaches a_max it is saturated and the axial part is
/// dropped; else the axial part is scaled down so that the sum has norm a_max. With v = 0
/// there is no axis and u_p is the lateral part. A non-positive a_max gives zero.
pub fn nominal(u_p: &Vec3, u_t: &Vec3, v: &Vec3, a_max: f64) -> Vec3 {
    let finite = |x: &Vec3| x.iter().all(|c| c.is_finite());
    if !(positive(a_max) && finite(u_p) && finite(u_t)) {
        return Vec3::zeros();
    }
    let (lateral, axial) = match unit_or_none(v, 1e-9) {
        Some(v_hat) => {
            let along = v_hat * u_p.dot(&v_hat);
            (u_p - along, u_t + along)
        }
        None => (*u_p, *u_t),
    };
    let nl = lateral.norm();
    if nl >= a_max {
        return lateral * (a_max / nl);
    }
    // Without a velocity axis `axial` need not be ⊥ `lateral`: solve ‖l + s·a‖ = a_max for the
    // largest s ∈ [0, 1] (the quadratic has a positive root because ‖l‖ < a_max).
    let aa = axial.norm_squared();
    if aa == 0.0 {
        return lateral;
    }
    let b = lateral.dot(&axial);
    let c = nl * nl - a_max * a_max;
    let root = (-b + (b * b - aa * c).max(0.0).sqrt()) / aa;
    let out = lateral + axial * root.clamp(0.0, 1.0);
    if finite(&out) {
        out
    } else {
        lateral
    }
}

/// Result of one [`sync_step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sync {
    /// Own time-to-go (40) (s), finite and ≥ 0: the value to broadcast.
    pub t_go: f64,
    /// Desired time-to-go (41) (s).
    pub t_go_hat: f64,
    /// Axial acceleration u_t (45) (m/s²).
    pub u_t: Vec3,
}

/// One tick of (40)–(45): own t_go, t̂_go over `neighbours` (the t_go values heard this
/// tick), the speed error, the filter `state` advanced by `dt` with τ = `prm.tau`, and u_t.
#[allow(clippy::too_many_arguments)] // the own and target states plus the tick inputs; a struct would only rename them
pub fn sync_step(
    p: &Vec3,
    v: &Vec3,
    p_t: &Vec3,
    v_t: &Vec3,
    neighbours: &[f64],
    state: &mut TimeSync,
    dt: f64,
    prm: &Params,
) -> Sync {
    let t_go = time_to_go(p, v, p_t, v_t, prm);
    let t_go_hat = consensus_t_go(t_go, neighbours);
    let e = speed_error(p, v, p_t, v_t, t_go, t_go_hat);
    let a_t = state.step(e, dt, prm.tau);
    Sync {
        t_go,
        t_go_hat,
        u_t: u_time(v, a_t),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn head_on_t_go_is_range_over_closing_speed() {
        let prm = Params::default();
        let t = time_to_go(
            &Vec3::zeros(),
            &Vec3::new(300.0, 0.0, 0.0),
            &Vec3::new(6200.0, 0.0, 0.0),
            &Vec3::new(-10.0, 0.0, 0.0),
            &prm,
        );
        assert!((t - 20.0).abs() < 1e-12);
    }

    #[test]
    fn receding_target_uses_the_floor() {
        let prm = Params::default();
        let t = time_to_go(
            &Vec3::zeros(),
            &Vec3::new(-200.0, 0.0, 0.0),
            &Vec3::new(1000.0, 0.0, 0.0),
            &Vec3::zeros(),
            &prm,
        );
        assert!((t - 1000.0 / 100.0).abs() < 1e-12);
        let still = time_to_go(
            &Vec3::zeros(),
            &Vec3::zeros(),
            &Vec3::new(50.0, 0.0, 0.0),
            &Vec3::zeros(),
            &prm,
        );
        assert!((still - 50.0 / MIN_CLOSING_SPEED).abs() < 1e-12);
    }

    #[test]
    fn consensus_includes_self_and_skips_garbage() {
        assert_eq!(consensus_t_go(10.0, &[20.0, 30.0]), 20.0);
        assert_eq!(consensus_t_go(10.0, &[]), 10.0);
        assert_eq!(consensus_t_go(10.0, &[f64::NAN, -3.0, 20.0]), 15.0);
    }

    #[test]
    fn speed_error_sign_and_zero() {
        let (p, v) = (Vec3::zeros(), Vec3::new(300.0, 0.0, 0.0));
        let (pt, vt) = (Vec3::new(6000.0, 0.0, 0.0), Vec3::zeros());
        assert_eq!(speed_error(&p, &v, &pt, &vt, 20.0, 20.0), 0.0);
        // Late (own 20 s, swarm 15 s): speed up by 6000/15 − 6000/20 = 100 m/s.
        assert!((speed_error(&p, &v, &pt, &vt, 20.0, 15.0) - 100.0).abs() < 1e-9);
        assert!(speed_error(&p, &v, &pt, &vt, 20.0, 25.0) < 0.0);
    }

    #[test]
    fn filter_is_exact_first_order_lag() {
        let mut f = TimeSync::new();
        let mut a = 0.0;
        for _ in 0..100 {
            a = f.step(2.0, 0.01, 0.5);
        }
        // After 1 s = 2τ: S = 2(1 − e^(−2)).
        let s = 2.0 * (1.0 - (-2.0f64).exp());
        assert!((f.state() - s).abs() < 1e-12);
        assert!((a - s / 0.5).abs() < 1e-12);
        // Huge dt is still stable: S → e.
        f.step(3.0, 1e6, 0.5);
        assert!((f.state() - 3.0).abs() < 1e-12);
    }

    #[test]
    fn nominal_serves_lateral_first() {
        let v = Vec3::new(100.0, 0.0, 0.0);
        let up = Vec3::new(0.0, 40.0, 0.0);
        let ut = Vec3::new(10.0, 0.0, 0.0);
        assert_eq!(nominal(&up, &ut, &v, 30.0), Vec3::new(0.0, 30.0, 0.0));
        let up = Vec3::new(0.0, 18.0, 0.0);
        let ut = Vec3::new(50.0, 0.0, 0.0);
        let u = nominal(&up, &ut, &v, 30.0);
        assert!((u - Vec3::new(24.0, 18.0, 0.0)).norm() < 1e-9);
        let small = nominal(
            &Vec3::new(0.0, 1.0, 0.0),
            &Vec3::new(-2.0, 0.0, 0.0),
            &v,
            30.0,
        );
        assert_eq!(small, Vec3::new(-2.0, 1.0, 0.0));
    }

    #[test]
    fn u_time_is_along_velocity_without_gravity() {
        let u = u_time(&Vec3::new(0.0, 3.0, 4.0), 10.0);
        assert!((u - Vec3::new(0.0, 6.0, 8.0)).norm() < 1e-12);
        assert_eq!(u_time(&Vec3::zeros(), 10.0), Vec3::zeros());
    }
}
