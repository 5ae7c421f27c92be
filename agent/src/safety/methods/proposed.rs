//! `proposed`: the paper's velocity-obstacle CBF (47)–(58) against the nearest threat, with
//! the threat's worst-case acceleration priced as its printed (54) prices it, ρ·a_thr,max: the
//! worst case on the boundary h = 0.

use crate::safety::layer::{Barrier, ThreatLayer, ThreatView};
use crate::safety::vo_cbf::{self, Worst};
use hawk_model::Vec3;

/// The paper's method.
pub struct Proposed;

impl ThreatLayer for Proposed {
    fn barrier(&self, view: &ThreatView<'_>, p_r: &Vec3, v_r: &Vec3) -> Option<Barrier> {
        Some(vo_barrier(view, p_r, v_r, Worst::Boundary))
    }
}

/// The VO-CBF constraint (48) with the worst-case threat term read as `worst` says; its
/// weight is 1 when the term counts, 0 without it.
pub(super) fn vo_barrier(view: &ThreatView<'_>, p_r: &Vec3, v_r: &Vec3, worst: Worst) -> Barrier {
    let p = view.params;
    let (constraint, cbf) =
        vo_cbf::threat_constraint(p_r, v_r, p.d, p.D_s_thr, p.kappa, p.a_thr_max, worst);
    Barrier {
        constraint,
        h: cbf.h,
        weight: if worst == Worst::None { 0.0 } else { 1.0 },
    }
}
