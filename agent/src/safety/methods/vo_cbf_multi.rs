//! `vo-cbf-multi`, beyond the paper: `vo-cbf-horizon`'s constraint against the nearest threat
//! and every other threat that can reach the danger zone within T_h, in one exact QP, kept by
//! imminence ([`multi`](crate::safety::multi)).

use super::vo_cbf_horizon::horizon_barrier;
use crate::safety::layer::{Barrier, ThreatLayer, ThreatView};
use crate::safety::multi::{self, ThreatConstraint};
use hawk_model::Vec3;

/// Every reachable threat at once.
pub struct VoCbfMulti;

impl ThreatLayer for VoCbfMulti {
    fn barrier(&self, view: &ThreatView<'_>, p_r: &Vec3, v_r: &Vec3) -> Option<Barrier> {
        Some(horizon_barrier(view, p_r, v_r))
    }

    fn every_threat(&self, view: &ThreatView<'_>) -> Option<Vec<ThreatConstraint>> {
        let p = view.params;
        let layer = multi::Layer {
            d: p.d,
            d_s: p.D_s_thr,
            kappa: p.kappa,
            a_thr_max: p.a_thr_max,
            v_thr_max: p.V_thr_max,
            t_h: p.T_h,
        };
        Some(multi::constraints(
            view.own_pos,
            view.own_vel,
            view.threats,
            view.nearest.map(|t| t.id),
            &layer,
        ))
    }
}
