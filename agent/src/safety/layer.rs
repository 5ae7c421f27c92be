//! What a safety method is: its threat layer ([`ThreatLayer`]). Every method runs the one
//! pipeline of [`filter`](mod@crate::safety::filter) — u_ref, the threat constraint, the peer
//! constraint, the exact QP — and differs from the others here only, so a comparison varies
//! one thing. A method is a type implementing this trait, in a file of its own under
//! [`methods`](crate::safety::methods), and one line of that module's registry.

use crate::safety::constraint::Constraint;
use crate::safety::multi::ThreatConstraint;
use crate::safety::uav_conflict::PeerTrack;
use hawk_model::msg::Track;
use hawk_model::{Params, Vec3};

/// What a threat layer reads of one tick. The filter builds it only from a finite own state.
#[derive(Debug, Clone, Copy)]
pub struct ThreatView<'a> {
    /// Own position p_i (m, z-down).
    pub own_pos: &'a Vec3,
    /// Own velocity v_i (m/s, z-down).
    pub own_vel: &'a Vec3,
    /// The nominal command u_nom of the guidance layer (m/s², z-down; 0 when it was not
    /// finite).
    pub u_nom: &'a Vec3,
    /// The peers heard (the UAV–UAV layer's input; the pipeline deconflicts them itself).
    pub peers: &'a [PeerTrack],
    /// The observed threats (within D_det,uav); a layer skips those with non-finite data.
    pub threats: &'a [Track],
    /// The nearest observed threat with finite data (56), if any.
    pub nearest: Option<&'a Track>,
    /// The model's parameters (Table 1 and hawk's extensions).
    pub params: &'a Params,
}

/// A method's constraint against the nearest threat, with what the telemetry reports of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Barrier {
    /// The half-space the command must stay in.
    pub constraint: Constraint,
    /// h of the barrier (the VO-CBF (47), or the distance barrier).
    pub h: f64,
    /// The weight of the worst-case threat term (1 when it counts in full, 0 without it).
    pub weight: f64,
}

/// What a threat layer decided for one tick: everything the pipeline takes from it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Plan {
    /// The reference command u_ref; `None` keeps u_ref = u_nom, to the bit.
    pub u_ref: Option<Vec3>,
    /// The constraint against the nearest threat.
    pub barrier: Option<Barrier>,
    /// Constraints against several threats, most imminent first, instead of `barrier`.
    pub every_threat: Option<Vec<ThreatConstraint>>,
}

/// The threat layer of one safety method. Every hook has a default that does nothing, so a
/// method overrides only what it changes; the pipeline calls [`ThreatLayer::plan`], which
/// asks the three hooks.
pub trait ThreatLayer: Sync {
    /// What the method adds to u_nom to make the reference command u_ref (`apf`'s
    /// repulsion); `None` leaves u_ref = u_nom, to the bit.
    fn reference(&self, _view: &ThreatView<'_>) -> Option<Vec3> {
        None
    }

    /// The constraint against the nearest threat, at relative position `p_r` = p_thr − p_i
    /// and relative velocity `v_r` = v_thr − v_i; `None` for a method without one.
    fn barrier(&self, _view: &ThreatView<'_>, _p_r: &Vec3, _v_r: &Vec3) -> Option<Barrier> {
        None
    }

    /// Constraints against several threats, most imminent first, solved with the peer's in
    /// one exact QP instead of the nearest threat's barrier alone; `None` for the latter.
    fn every_threat(&self, _view: &ThreatView<'_>) -> Option<Vec<ThreatConstraint>> {
        None
    }

    /// The whole plan of a tick; `rel` is (p_r, v_r) of the nearest threat, if any. The
    /// default asks [`reference`](ThreatLayer::reference) (u_ref = u_nom + its answer),
    /// [`barrier`](ThreatLayer::barrier) and [`every_threat`](ThreatLayer::every_threat); a
    /// layer that computes them together (one call into Python) answers here instead.
    fn plan(&self, view: &ThreatView<'_>, rel: Option<(&Vec3, &Vec3)>) -> Plan {
        Plan {
            u_ref: self.reference(view).map(|added| *view.u_nom + added),
            barrier: rel.and_then(|(p_r, v_r)| self.barrier(view, p_r, v_r)),
            every_threat: self.every_threat(view),
        }
    }

    /// What went wrong in this thread's last [`plan`](ThreatLayer::plan), taken (a Python
    /// layer's exception, a NaN, a wrong shape): the agent step then fails the run, naming
    /// the method, the UAV and the tick. A layer that cannot fail keeps the default, `None`.
    fn take_fault(&self) -> Option<String> {
        None
    }
}
