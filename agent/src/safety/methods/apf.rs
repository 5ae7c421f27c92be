//! `apf`, a baseline of §4.2: artificial potential field repulsion from every observed threat,
//! added to the reference command; no threat constraint ([`apf`](crate::safety::apf)).

use crate::safety::apf;
use crate::safety::layer::{ThreatLayer, ThreatView};
use hawk_model::Vec3;

/// Artificial potential field avoidance.
pub struct Apf;

impl ThreatLayer for Apf {
    fn reference(&self, view: &ThreatView<'_>) -> Option<Vec3> {
        let p = view.params;
        let r0 = p.R_apf;
        Some(apf::repulsion(
            view.own_pos,
            view.threats,
            apf::gain(p.a_uav_max, p.D_apf, r0),
            r0,
        ))
    }
}
