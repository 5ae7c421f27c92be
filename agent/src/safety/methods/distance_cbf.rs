//! `distance-cbf`, a baseline of §4.2: the high-order distance barrier with the adaptive ρ,
//! threat behaviour ignored ([`distance_cbf`](crate::safety::distance_cbf)).

use crate::safety::distance_cbf;
use crate::safety::layer::{Barrier, ThreatLayer, ThreatView};
use hawk_model::Vec3;

/// The traditional distance CBF.
pub struct DistanceCbf;

impl ThreatLayer for DistanceCbf {
    fn barrier(&self, view: &ThreatView<'_>, p_r: &Vec3, v_r: &Vec3) -> Option<Barrier> {
        let p = view.params;
        let (constraint, h) = distance_cbf::constraint(p_r, v_r, p.d, p.D_s_thr, p.kappa_dcbf);
        Some(Barrier {
            constraint,
            h,
            weight: 0.0,
        })
    }
}
