//! Vehicle states.

use crate::frame::Vec3;

/// Fixed-wing 3-DOF state of eq. (1): position p = [x, y, z] (z down), speed V, heading
/// (the paper's "path angle") χ and flight-path angle γ, angles in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavState {
    /// Position p = [x, y, z] (m, z-down; altitude = −z).
    pub pos: Vec3,
    /// Speed V (m/s).
    pub speed: f64,
    /// Heading angle χ (rad), measured from +x toward +y.
    pub chi: f64,
    /// Flight-path angle γ (rad), positive climbing (ż = −V sin γ).
    pub gamma: f64,
}

/// The sines and cosines of a state's heading χ and flight-path angle γ: all that the
/// velocity (1), the wind axes of (3) and the loads (4)–(5) read of the two angles. Taken once
/// per state and handed to each of them, they are the very values each would take itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attitude {
    /// sin χ.
    pub sin_chi: f64,
    /// cos χ.
    pub cos_chi: f64,
    /// sin γ.
    pub sin_gamma: f64,
    /// cos γ.
    pub cos_gamma: f64,
}

impl UavState {
    /// Inertial velocity v = [V cosγ cosχ, V cosγ sinχ, −V sinγ] (the first three rows of (1)).
    pub fn velocity(&self) -> Vec3 {
        self.velocity_at(&self.attitude())
    }

    /// The sines and cosines of χ and γ.
    pub fn attitude(&self) -> Attitude {
        let (sin_chi, cos_chi) = self.chi.sin_cos();
        let (sin_gamma, cos_gamma) = self.gamma.sin_cos();
        Attitude {
            sin_chi,
            cos_chi,
            sin_gamma,
            cos_gamma,
        }
    }

    /// [`UavState::velocity`] from `a`, which must be this state's [`UavState::attitude`].
    pub fn velocity_at(&self, a: &Attitude) -> Vec3 {
        let (sc, cc) = (a.sin_chi, a.cos_chi);
        let (sg, cg) = (a.sin_gamma, a.cos_gamma);
        Vec3::new(self.speed * cg * cc, self.speed * cg * sc, -self.speed * sg)
    }

    /// The state whose velocity is `vel` (speed, heading and path angle recovered from it).
    pub fn from_pos_vel(pos: Vec3, vel: Vec3) -> Self {
        let speed = vel.norm();
        let horiz = (vel.x * vel.x + vel.y * vel.y).sqrt();
        UavState {
            pos,
            speed,
            chi: vel.y.atan2(vel.x),
            gamma: (-vel.z).atan2(horiz),
        }
    }
}

/// The real control inputs of (1): tangential load n_x, normal load n_f, bank angle μ (rad).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Loads {
    /// Tangential load n_x (in units of g), along the velocity.
    pub n_x: f64,
    /// Normal load n_f (in units of g), ≥ 0 as (4) returns it.
    pub n_f: f64,
    /// Bank angle μ (rad), in (−π, π] as (4) returns it (with the atan2 erratum).
    pub mu: f64,
}

/// Threat state of the double integrator (7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThreatState {
    /// Position p_th (m, z-down).
    pub pos: Vec3,
    /// Velocity v_th (m/s, z-down); ‖v_th‖ ≤ V_thr,max.
    pub vel: Vec3,
}

/// Target state: a straight line at constant velocity (Table 1: 10 m/s, γ = 0, χ = −45°).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetState {
    /// Position p_tg (m, z-down).
    pub pos: Vec3,
    /// Velocity v_tg (m/s, z-down), constant.
    pub vel: Vec3,
}
