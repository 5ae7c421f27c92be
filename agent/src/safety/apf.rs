//! Baseline artificial potential field (§4.2): Khatib's repulsive potential around each
//! threat, U = ½η(1/r − 1/r₀)² for r < r₀ (0 beyond), r = ‖p_th − p_i‖. Its negative gradient
//! w.r.t. the UAV's position is the repulsive acceleration
//!
//! a_rep = η (1/r − 1/r₀) / r² · (p_i − p_th)/r,
//!
//! summed over the threats inside r₀ and added to u_nom (then bounded by a_uav,max).
//! The paper gives neither gain nor radius; the constants below are ours.

use hawk_model::frame::unit_or_none;
use hawk_model::msg::Track;
use hawk_model::{frame::v3, Vec3};

/// Influence radius r₀ (m): Table 1's threat avoidance range D_avoid,thr, the scale at which
/// the paper's threats themselves start to react to each other.
pub const APF_RADIUS: f64 = 1000.0;

/// Gain η (m⁴/s²): the repulsion alone reaches a_uav,max = 30 m/s² at r = 250 m
/// (η = 30 · 250² / (1/250 − 1/1000)).
pub const APF_GAIN: f64 = 6.25e8;

/// Distances below this are clamped in the magnitude, so colocated geometry stays finite.
const R_MIN: f64 = 1.0;

/// Sum of the repulsive accelerations of the threats within `radius` of `own_pos`.
pub fn repulsion(own_pos: &Vec3, threats: &[Track], gain: f64, radius: f64) -> Vec3 {
    threats
        .iter()
        .map(|t| v3(t.pos) - own_pos)
        .filter(|p_r| p_r.iter().all(|x| x.is_finite()))
        .filter_map(|p_r| {
            let r = p_r.norm();
            if r.is_nan() || r >= radius {
                return None;
            }
            let away = unit_or_none(&(-p_r), 0.0)?;
            let rc = r.max(R_MIN);
            let mag = gain * (1.0 / rc - 1.0 / radius) / (rc * rc);
            Some(away * mag.max(0.0))
        })
        .fold(Vec3::zeros(), |acc, a| acc + a)
}
