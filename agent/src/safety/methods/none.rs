//! `none`: no threat layer, u_ref = u_nom. The UAV–UAV layer still runs, as in every method:
//! "no safety layer" means no threat layer, so a comparison against it varies one thing.

use crate::safety::layer::ThreatLayer;

/// No threat layer.
pub struct NoThreatLayer;

impl ThreatLayer for NoThreatLayer {}
