//! Vehicle states.

use crate::frame::Vec3;

/// Fixed-wing 3-DOF state of eq. (1): position p = [x, y, z] (z down), speed V, heading
/// (the paper's "path angle") χ and flight-path angle γ, angles in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavState {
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
        Vec3::new(
            self.speed * cg * cc,
            self.speed * cg * sc,
            -self.speed * sg,
        )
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
    pub n_x: f64,
    pub n_f: f64,
    pub mu: f64,
}

/// Threat state of the double integrator (7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThreatState {
    pub pos: Vec3,
    pub vel: Vec3,
}

/// Target state: a straight line at constant velocity (Table 1: 10 m/s, γ = 0, χ = −45°).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetState {
    pub pos: Vec3,
    pub vel: Vec3,
}
