//! Baseline artificial potential field (§4.2): Khatib's repulsive potential around each
//! threat, U = ½η(1/r − 1/r₀)² for r < r₀ (0 beyond), r = ‖p_th − p_i‖. Its negative gradient
//! w.r.t. the UAV's position is the repulsive acceleration
//!
//! a_rep = η (1/r − 1/r₀) / r² · (p_i − p_th)/r,
//!
//! summed over the threats inside r₀ and added to u_nom; the UAV–UAV layer and ‖u‖ ≤ a_uav,max
//! then act exactly as for every other method (`safety::filter`).
//!
//! The paper gives neither gain nor radius. r₀ = D_avoid,thr (Table 1: 1000 m), the scale at
//! which the paper's threats themselves start to react to each other. The gain is set by the
//! range D_apf (a `[params]` extension) at which one threat's repulsion alone reaches
//! a_uav,max: η = a_uav,max·D_apf² / (1/D_apf − 1/r₀) ([`gain`]). hawk's default D_apf = 250 m
//! (η = 6.25·10⁸ m⁴/s²) starts to push at ~1 km and saturates at 250 m — the head-on closing
//! speed of ~500 m/s leaves 0.5 s from there to the kill radius, so a smaller D_apf reacts too
//! late to turn; the reference implementation of docs/reference-figures.md used 100 m (η = 3.3·10⁷,
//! ~19× weaker at equal range). RESULTS.md has both.

use hawk_model::frame::unit_or_none;
use hawk_model::msg::Track;
use hawk_model::{frame::v3, Vec3};

/// Gain η (m⁴/s²) at which one threat at range `full` pushes with `a_max`, for influence
/// radius `radius` (> `full`; 0 otherwise).
pub fn gain(a_max: f64, full: f64, radius: f64) -> f64 {
    let k = 1.0 / full - 1.0 / radius;
    if k > 0.0 && k.is_finite() {
        a_max * full * full / k
    } else {
        0.0
    }
}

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
