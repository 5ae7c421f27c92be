//! `vo-cbf-nothreat`: the ablation — the VO-CBF without the threat-acceleration term.

use super::proposed::vo_barrier;
use crate::safety::layer::{Barrier, ThreatLayer, ThreatView};
use crate::safety::vo_cbf::Worst;
use hawk_model::Vec3;

/// The VO-CBF blind to the threat's acceleration.
pub struct VoCbfNothreat;

impl ThreatLayer for VoCbfNothreat {
    fn barrier(&self, view: &ThreatView<'_>, p_r: &Vec3, v_r: &Vec3) -> Option<Barrier> {
        Some(vo_barrier(view, p_r, v_r, Worst::None))
    }
}
