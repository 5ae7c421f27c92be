//! Targets: constant-velocity straight lines (Section 4, Table 1: V_tg = 10 m/s, γ_tg = 0,
//! χ_tg = −45°).

use crate::frame::Vec3;
use crate::params::Params;
use crate::state::{TargetState, UavState};

/// The common target velocity from V_tg, γ_tg and χ_tg (degrees in [`Params`]), with the
/// convention of [`UavState::velocity`]: v = V_tg·[cos γ cos χ, cos γ sin χ, −sin γ] (z down,
/// γ > 0 climbing).
pub fn target_velocity(p: &Params) -> Vec3 {
    UavState {
        pos: Vec3::zeros(),
        speed: p.V_tg,
        chi: p.chi_tg_deg.to_radians(),
        gamma: p.gamma_tg_deg.to_radians(),
    }
    .velocity()
}

/// Advances a target along its straight line by `dt` (exact: constant velocity).
pub fn step_target(s: &TargetState, dt: f64) -> TargetState {
    TargetState {
        pos: s.pos + s.vel * dt,
        vel: s.vel,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table1_velocity_heads_south_east_level() {
        // χ = −45° from +x toward +y: +x and −y equally, no vertical component.
        let v = target_velocity(&Params::default());
        let c = 10.0 / 2f64.sqrt();
        assert!((v - Vec3::new(c, -c, 0.0)).norm() < 1e-12, "{v:?}");
    }

    #[test]
    fn climbing_target_moves_up_in_z_down_frame() {
        let p = Params {
            gamma_tg_deg: 30.0,
            chi_tg_deg: 90.0,
            ..Params::default()
        };
        let v = target_velocity(&p);
        assert!((v - Vec3::new(0.0, 10.0 * 30f64.to_radians().cos(), -5.0)).norm() < 1e-12);
    }

    #[test]
    fn step_is_a_straight_line() {
        let s0 = TargetState {
            pos: Vec3::new(1.0, 2.0, -1000.0),
            vel: target_velocity(&Params::default()),
        };
        let mut s = s0;
        for _ in 0..1000 {
            s = step_target(&s, 0.01);
        }
        assert!((s.pos - (s0.pos + s0.vel * 10.0)).norm() < 1e-9);
        assert_eq!(s.vel, s0.vel);
    }
}
