//! `closing-speed-cbf`: the distance CBF of hawk's `distance-cbf` baseline, with its danger
//! radius grown by how fast the threat closes: D_s + τ·max(0, −ṙ), τ = [`REACTION_S`].
//!
//! A heuristic, not a method with a guarantee: the radius depends on the state, and the
//! barrier's derivative does not account for that. It is here to show the plumbing — a
//! method hawk's crates do not contain, flown through hawk's one safety pipeline (u_ref, the
//! threat constraint, the peer constraint, the exact QP) — not to be cited.

use hawk_agent::safety::distance_cbf;
use hawk_agent::safety::{Barrier, ThreatLayer, ThreatView};
use hawk_model::Vec3;

/// How many seconds of closing the radius grows by (s).
pub const REACTION_S: f64 = 1.0;

/// The closing-speed distance CBF.
pub struct ClosingSpeedCbf;

impl ThreatLayer for ClosingSpeedCbf {
    fn barrier(&self, view: &ThreatView<'_>, p_r: &Vec3, v_r: &Vec3) -> Option<Barrier> {
        let p = view.params;
        let r = p_r.norm();
        // ṙ = p̂_r·v_r; below a metre of range the direction is undefined and the radius stays.
        let closing = if r > 1.0 {
            (-p_r.dot(v_r) / r).max(0.0)
        } else {
            0.0
        };
        let d_s = p.D_s_thr + REACTION_S * closing;
        let (constraint, h) = distance_cbf::constraint(p_r, v_r, p.d, d_s, p.kappa_dcbf);
        Some(Barrier {
            constraint,
            h,
            weight: 0.0,
        })
    }
}
