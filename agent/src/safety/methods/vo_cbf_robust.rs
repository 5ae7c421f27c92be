//! `vo-cbf-robust`: the other reading of (48)'s worst case — a_thr,max‖L_g h^th‖ subtracted at
//! every state, not only on the boundary (equal to `proposed` at h = 0, larger inside the safe
//! set).

use super::proposed::vo_barrier;
use crate::safety::layer::{Barrier, ThreatLayer, ThreatView};
use crate::safety::vo_cbf::Worst;
use hawk_model::Vec3;

/// The worst case priced at every state.
pub struct VoCbfRobust;

impl ThreatLayer for VoCbfRobust {
    fn barrier(&self, view: &ThreatView<'_>, p_r: &Vec3, v_r: &Vec3) -> Option<Barrier> {
        Some(vo_barrier(view, p_r, v_r, Worst::Everywhere))
    }
}
