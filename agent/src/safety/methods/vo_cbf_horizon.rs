//! `vo-cbf-horizon`, beyond the paper: the VO-CBF whose worst-case threat term counts a threat
//! only while it could reach the danger zone within the horizon T_h
//! ([`horizon`](crate::safety::horizon)).

use crate::safety::horizon;
use crate::safety::layer::{Barrier, ThreatLayer, ThreatView};
use hawk_model::Vec3;

/// The worst case weighted by reachability.
pub struct VoCbfHorizon;

impl ThreatLayer for VoCbfHorizon {
    fn barrier(&self, view: &ThreatView<'_>, p_r: &Vec3, v_r: &Vec3) -> Option<Barrier> {
        Some(horizon_barrier(view, p_r, v_r))
    }
}

/// [`horizon::threat_constraint`] against one threat, weighted by reachability.
pub(super) fn horizon_barrier(view: &ThreatView<'_>, p_r: &Vec3, v_r: &Vec3) -> Barrier {
    let p = view.params;
    let (constraint, cbf, weight) = horizon::threat_constraint(
        p_r,
        v_r,
        view.own_vel,
        p.d,
        p.D_s_thr,
        p.kappa,
        p.a_thr_max,
        p.V_thr_max,
        p.T_h,
        horizon::READING,
    );
    Barrier {
        constraint,
        h: cbf.h,
        weight,
    }
}
