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

impl UavState {
    /// Inertial velocity v = [V cosγ cosχ, V cosγ sinχ, −V sinγ] (the first three rows of (1)).
    pub fn velocity(&self) -> Vec3 {
        let (sc, cc) = self.chi.sin_cos();
        let (sg, cg) = self.gamma.sin_cos();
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
