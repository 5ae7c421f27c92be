//! Hawk-inspired mixed PN + PP pursuit with adaptive gains, paper §3.2.1, eqs. (32)–(39).
//!
//! Both terms are lateral: `ω × v` and `δ × v` are perpendicular to `v`, so pursuit only turns
//! the velocity and leaves the speed to the time-synchronisation term (see
//! [`super::timesync::nominal`]).
//!
//! Sign convention of (34)/(37): with δ = ∠(r, v) · (r × v)/‖r × v‖, the PP term
//! u_pp = −K_pp (δ × v) points from v toward r (for v = x̂, r = ŷ: δ ∝ −ẑ, −δ × v ∝ +ŷ), so the
//! printed signs are consistent and are kept; `tests/it/guidance.rs` checks it.

use hawk_model::{Params, Vec3};

/// Below this range (m) the line of sight has no direction: the pursuit command is zero.
pub const MIN_RANGE: f64 = 1e-6;

/// Relative tolerance on ‖r × v‖ / (‖r‖‖v‖) below which r and v count as collinear (34).
const COLLINEAR_TOL: f64 = 1e-12;

/// Output of [`pursuit`]: the two acceleration terms (m/s²), the deviation angle (rad) and the
/// LOS rate (rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pursuit {
    /// u_PN = K_PN (ω × v), eq. (36) with the gain of (39).
    pub u_pn: Vec3,
    /// u_PP = −K_PP (δ × v), eq. (37) with the gain of (39).
    pub u_pp: Vec3,
    /// ‖δ‖ ∈ [0, π], the deviation angle between v and r.
    pub delta: f64,
    /// ω, eq. (35).
    pub los_rate: Vec3,
}

impl Pursuit {
    /// The zero command (no line of sight or no velocity).
    pub fn zero() -> Self {
        Pursuit {
            u_pn: Vec3::zeros(),
            u_pp: Vec3::zeros(),
            delta: 0.0,
            los_rate: Vec3::zeros(),
        }
    }

    /// u_ip = u_PN + u_PP, eq. (38).
    pub fn total(&self) -> Vec3 {
        self.u_pn + self.u_pp
    }
}

/// The fixed rotation axis used when v points exactly away from the target (34): the part of
/// the inertial down axis ẑ perpendicular to v (so a level flight turns in the horizontal
/// plane, like a level turn), or x̂ ⊥ v when v is vertical.
fn away_axis(v_hat: &Vec3) -> Vec3 {
    for axis in [Vec3::z(), Vec3::x(), Vec3::y()] {
        let perp = axis - v_hat * axis.dot(v_hat);
        let n = perp.norm();
        if n > 1e-6 {
            return perp / n;
        }
    }
    // Unreachable for a unit v_hat (at most one of three orthogonal axes is parallel to it);
    // kept so that the function is total.
    Vec3::z()
}

/// Deviation vector δ of eq. (34): angle ∠(r, v) times the unit axis (r × v)/‖r × v‖.
///
/// Erratum (docs/errata.md, (34)): the axis is undefined when r × v = 0. Pointing at the target
/// gives δ = 0; pointing exactly away gives angle π about `away_axis` (a fixed axis ⊥ v). A
/// zero r or v gives δ = 0. The angle is computed with atan2, exact near 0 and π where acos
/// loses precision.
pub fn deviation(r: &Vec3, v: &Vec3) -> Vec3 {
    let (nr, nv) = (r.norm(), v.norm());
    if !(nr > 0.0 && nv > 0.0 && nr.is_finite() && nv.is_finite()) {
        return Vec3::zeros();
    }
    let (r_hat, v_hat) = (r / nr, v / nv);
    let c = r_hat.cross(&v_hat);
    let s = c.norm();
    let cos = r_hat.dot(&v_hat);
    if s <= COLLINEAR_TOL {
        return if cos > 0.0 {
            Vec3::zeros()
        } else {
            away_axis(&v_hat) * std::f64::consts::PI
        };
    }
    c / s * s.atan2(cos)
}

/// Mixed PN + PP pursuit command, eqs. (32)–(39).
///
/// r = p_t − p (32), v_c = v − v_t (33), δ (34) via [`deviation`], ω = r × (−v_c)/‖r‖² (35),
/// K_PN = k_pn e^(−‖δ‖), K_PP = k_pp (1 − e^(−‖δ‖)) (39), u_PN = K_PN (ω × v) (36),
/// u_PP = −K_PP (δ × v) (37). Coincident positions (‖r‖ < [`MIN_RANGE`]) give the zero
/// command; no input that is finite gives a NaN (a non-finite intermediate, from overflow of
/// extreme inputs, also yields the zero command).
pub fn pursuit(p: &Vec3, v: &Vec3, p_t: &Vec3, v_t: &Vec3, prm: &Params) -> Pursuit {
    let r = p_t - p;
    let nr = r.norm();
    if !(nr >= MIN_RANGE && nr.is_finite()) {
        return Pursuit::zero();
    }
    let v_c = v - v_t;
    let los_rate = r.cross(&(-v_c)) / (nr * nr);
    let delta_vec = deviation(&r, v);
    let delta = delta_vec.norm();
    let decay = (-delta).exp();
    let k_pn = prm.k_pn * decay;
    let k_pp = prm.k_pp * (1.0 - decay);
    let out = Pursuit {
        u_pn: los_rate.cross(v) * k_pn,
        u_pp: -delta_vec.cross(v) * k_pp,
        delta,
        los_rate,
    };
    let finite = out
        .u_pn
        .iter()
        .chain(out.u_pp.iter())
        .all(|x| x.is_finite())
        && out.los_rate.iter().all(|x| x.is_finite());
    if finite {
        out
    } else {
        Pursuit::zero()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deviation_magnitude_is_the_angle() {
        let d = deviation(&Vec3::new(1.0, 1.0, 0.0), &Vec3::new(3.0, 0.0, 0.0));
        assert!((d.norm() - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        // r × v = (1,1,0) × (3,0,0) = (0,0,−3): axis −ẑ.
        assert!((d.normalize() - Vec3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    }

    #[test]
    fn away_axis_is_perpendicular_and_fixed() {
        let v = Vec3::new(200.0, 50.0, -10.0);
        let d1 = deviation(&(-v * 3.0), &v);
        let d2 = deviation(&(-v * 0.5), &v);
        assert!((d1.norm() - std::f64::consts::PI).abs() < 1e-12);
        assert!(d1.dot(&v).abs() < 1e-9);
        assert_eq!(d1, d2);
        // Vertical velocity still gets a perpendicular axis.
        let vz = Vec3::new(0.0, 0.0, 5.0);
        let d3 = deviation(&(-vz), &vz);
        assert!(d3.dot(&vz).abs() < 1e-12 && (d3.norm() - std::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn gains_follow_39() {
        let prm = Params::default();
        // Target 90° off the nose: both gains are active; check each term's magnitude.
        let p = Vec3::zeros();
        let v = Vec3::new(100.0, 0.0, 0.0);
        let pt = Vec3::new(0.0, 1000.0, 0.0);
        let out = pursuit(&p, &v, &pt, &Vec3::zeros(), &prm);
        let half_pi = std::f64::consts::FRAC_PI_2;
        assert!((out.delta - half_pi).abs() < 1e-12);
        let w = out.los_rate.norm();
        assert!((w - 0.1).abs() < 1e-12); // 100 m/s across 1000 m
        let k_pn = prm.k_pn * (-half_pi).exp();
        let k_pp = prm.k_pp * (1.0 - (-half_pi).exp());
        assert!((out.u_pn.norm() - k_pn * w * 100.0).abs() < 1e-9);
        assert!((out.u_pp.norm() - k_pp * half_pi * 100.0).abs() < 1e-9);
    }
}
