//! The safety layer's one entry point: the paper's filter (56)–(58), its ablation, the other
//! reading of its worst-case term, the horizon and multi-threat variants and the baselines of
//! §4.2, plus UAV–UAV deconfliction.
//!
//! Every method runs the same pipeline and differs in its threat layer only
//! ([`ThreatLayer`], one file a method in [`methods`](crate::safety::methods)), so a
//! comparison varies one thing:
//! 1. the reference command u_ref = u_nom (`apf` adds its repulsion here);
//! 2. the threat constraint of the method, against the nearest observed threat (56):
//!    `proposed` (48) with the worst-case threat term as (54) prints it, `vo-cbf-robust` with
//!    the term priced at every state ([`vo_cbf::Worst`]), `vo-cbf-nothreat` without it,
//!    `vo-cbf-horizon` with it weighted by reachability ([`horizon`]), `distance-cbf` the
//!    high-order distance barrier ([`distance_cbf`]); `vo-cbf-multi` adds `vo-cbf-horizon`'s
//!    constraint for every other threat that can reach the danger zone within T_h
//!    ([`multi`]); `none` and `apf` have none. Every threat constraint uses the threat danger
//!    range `D_s_thr`;
//! 3. the peer constraint of [`uav_conflict`] — identical in every method, `none` included
//!    ("no safety layer" means no threat layer: switching UAV–UAV avoidance off too would
//!    change two things at once);
//! 4. the QP of [`qp`]: the command nearest u_ref within every half-space and ‖u‖ ≤
//!    a_uav,max, solved exactly. When the sets do not intersect, the threat constraint alone
//!    is kept ([`constraint::bound`]: the nearest bounded command satisfying it, or the
//!    bounded command with the largest ψ) — the threat is the lethal one; without a threat
//!    constraint, the peer's. `vo-cbf-multi` drops constraints from its least imminent end
//!    instead, the peer first, until the rest is feasible ([`multi`]).
//!
//! `saturated` records that ‖u‖ ≤ a_max was active, after which the constraint may not hold
//! (the proof of Theorem 1 drops the drift term).
//!
//! [`uav_conflict`]: crate::safety::uav_conflict
//! [`horizon`]: crate::safety::horizon
//! [`multi`]: crate::safety::multi
//! [`distance_cbf`]: crate::safety::distance_cbf
//! [`qp`]: crate::safety::qp
//! [`vo_cbf::Worst`]: crate::safety::vo_cbf::Worst

use crate::safety::constraint::{self, Constraint};
use crate::safety::layer::{Plan, ThreatLayer, ThreatView};
use crate::safety::methods::threat_layer;
use crate::safety::uav_conflict::{PeerContext, PeerTrack};
use crate::safety::vo_cbf::Worst;
use crate::safety::{multi, qp, uav_conflict, vo_cbf};
use hawk_model::frame::v3;
use hawk_model::msg::Track;
use hawk_model::{Params, SafetyMethod, Vec3};

/// What the safety layer did this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyOutput {
    /// u − u_nom: everything the layer added (corrections, repulsion and the bound).
    pub u_safe: Vec3,
    /// The final command, ‖u‖ ≤ a_uav,max.
    pub u: Vec3,
    /// h of the threat constraint the method enforces (VO-CBF (47) or the distance CBF); for
    /// `none` and `apf`, which enforce none, the proposed (47) as a diagnostic. 0 without threat.
    pub h: f64,
    /// ψ of that constraint at u_ref (for `none` and `apf` the proposed robust ψ at u_ref).
    /// 0 without threat.
    pub psi: f64,
    /// The nearest observed threat (56), if any.
    pub threat: Option<u32>,
    /// The weight of the worst-case threat term: 1 for `proposed` and `vo-cbf-robust`, w of
    /// [`horizon`](crate::safety::horizon) for `vo-cbf-horizon` and `vo-cbf-multi` (its nearest threat's), 0 for the
    /// others (and without threat).
    pub threat_weight: f64,
    /// The peer whose constraint was enforced, if any.
    pub peer: Option<u32>,
    /// The threat constraint (or the APF) changed the command.
    pub threat_active: bool,
    /// The peer constraint changed the command.
    pub peer_active: bool,
    /// A correction (threat, peer, APF or the bound) changed the command.
    pub active: bool,
    /// ‖u‖ was cut to a_uav,max.
    pub saturated: bool,
}

/// Everything the filter reads besides the method and the parameters.
#[derive(Debug, Clone, Copy)]
pub struct SafetyInput<'a> {
    /// Own position p_i (m, z-down).
    pub own_pos: &'a Vec3,
    /// Own velocity v_i (m/s, z-down).
    pub own_vel: &'a Vec3,
    /// The nominal command u_nom of (46) (m/s²), the reference the filter corrects.
    pub u_nom: &'a Vec3,
    /// The observed threat tracks (already within D_det,uav).
    pub threats: &'a [Track],
    /// The peers heard from, their states brought to now.
    pub peers: &'a [PeerTrack],
    /// The own time-to-go (s; +∞ without target): bounds the peer conflicts that count.
    pub t_go: f64,
}

fn finite_vec(v: &Vec3) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// f64 with NaN → 0 and ±∞ → ±f64::MAX (reported numbers only; never steers).
fn finite_or_clamped(x: f64) -> f64 {
    if x.is_nan() {
        0.0
    } else {
        x.clamp(-f64::MAX, f64::MAX)
    }
}

/// The nearest threat with finite data (56): m = argmin_j ‖p_r,ij‖. `threats` are the ones
/// observed, i.e. already within D_det,uav.
fn nearest<'a>(own_pos: &Vec3, threats: &'a [Track]) -> Option<&'a Track> {
    threats
        .iter()
        .filter(|t| t.pos.iter().chain(t.vel.iter()).all(|x| x.is_finite()))
        .min_by(|a, b| {
            let da = (v3(a.pos) - own_pos).norm_squared();
            let db = (v3(b.pos) - own_pos).norm_squared();
            da.total_cmp(&db)
        })
}

/// The multi-threat QP of [`multi`]: the threat constraints, most imminent first, and the
/// peer's last; the longest feasible prefix is solved exactly. Returns the command, whether a
/// threat or the peer constraint is active, and saturation; when even the most imminent threat
/// alone is infeasible, the bounded command nearest to meeting it.
///
/// [`multi`]: crate::safety::multi
fn solve_multi(
    u_ref: &Vec3,
    threats: &[multi::ThreatConstraint],
    peer: Option<&Constraint>,
    a_max: f64,
) -> (Vec3, bool, bool, bool) {
    let mut list: Vec<Constraint> = threats.iter().map(|t| t.constraint).collect();
    list.truncate(qp::MAX_CONSTRAINTS - 1);
    let n_thr = list.len();
    list.extend(peer.copied());
    let threat_bits = (1u64 << n_thr) - 1;
    for keep in (1..=list.len()).rev() {
        if let Some(s) = qp::solve_all(u_ref, &list[..keep], a_max) {
            let peer_bit = keep > n_thr && s.active & (1 << n_thr) != 0;
            return (s.u, s.active & threat_bits != 0, peer_bit, s.saturated);
        }
    }
    match list.first() {
        Some(first) => {
            let corrected = u_ref + first.correction(u_ref);
            let b = constraint::bound(&corrected, Some(first), a_max);
            (b.u, n_thr > 0, n_thr == 0, b.saturated)
        }
        None => {
            let b = constraint::bound(u_ref, None, a_max);
            (b.u, false, false, b.saturated)
        }
    }
}

/// The safety filter of `method` (its threat layer from the registry,
/// [`threat_layer`]): u_nom → bounded safe command for one UAV and one tick.
pub fn filter(method: SafetyMethod, input: &SafetyInput<'_>, p: &Params) -> SafetyOutput {
    filter_with(threat_layer(method), input, p)
}

/// The safety filter with the threat layer `layer`: the one pipeline every method runs. A
/// non-finite u_nom is treated as 0; non-finite tracks and peers are ignored, and with a
/// non-finite own state no threat layer runs.
pub fn filter_with(layer: &dyn ThreatLayer, input: &SafetyInput<'_>, p: &Params) -> SafetyOutput {
    let (own_pos, own_vel) = (input.own_pos, input.own_vel);
    let own_ok = finite_vec(own_pos) && finite_vec(own_vel);
    let thr = if own_ok {
        nearest(own_pos, input.threats)
    } else {
        None
    };
    let rel = thr.map(|t| (v3(t.pos) - own_pos, v3(t.vel) - own_vel));
    let u0 = if finite_vec(input.u_nom) {
        *input.u_nom
    } else {
        Vec3::zeros()
    };
    let plan = if own_ok {
        let view = ThreatView {
            own_pos,
            own_vel,
            u_nom: &u0,
            peers: input.peers,
            threats: input.threats,
            nearest: thr,
            params: p,
        };
        layer.plan(&view, rel.as_ref().map(|(p_r, v_r)| (p_r, v_r)))
    } else {
        Plan::default()
    };

    let u_ref = match plan.u_ref {
        Some(u) if finite_vec(&u) => u,
        _ => u0,
    };

    let threat_con = plan
        .barrier
        .filter(|b| finite_vec(&b.constraint.a) && b.constraint.c.is_finite())
        .map(|b| (b.constraint, b.h, b.weight));
    // Diagnostic h and ψ for the methods without a threat constraint: the proposed (47).
    let (h, psi, weight) = match (&threat_con, rel) {
        (Some((c, h, w)), _) => (*h, c.psi(&u_ref), *w),
        (None, Some((p_r, v_r))) => {
            let (c, cbf) = vo_cbf::threat_constraint(
                &p_r,
                &v_r,
                p.d,
                p.D_s_thr,
                p.kappa,
                p.a_thr_max,
                Worst::Boundary,
            );
            (cbf.h, c.psi(&u_ref), 0.0)
        }
        (None, None) => (0.0, 0.0, 0.0),
    };
    let threat_c = threat_con.map(|(c, _, _)| c);

    let peer = if own_ok {
        let ctx = PeerContext {
            rule: p.peer_rule,
            d_safe: p.D_safe_uav,
            kappa: p.kappa,
            range: p.D_det_uav,
            t_go: input.t_go,
        };
        uav_conflict::choose(own_pos, own_vel, &u_ref, input.peers, &ctx)
    } else {
        None
    };
    let peer_c = peer.map(|(_, c)| c);

    let multi_threats = plan.every_threat;
    let (u, threat_tight, peer_tight, saturated) = if let Some(cs) = &multi_threats {
        solve_multi(&u_ref, cs, peer_c.as_ref(), p.a_uav_max)
    } else {
        match qp::solve(&u_ref, [threat_c.as_ref(), peer_c.as_ref()], p.a_uav_max) {
            Some(s) => (s.u, s.active[0], s.active[1], s.saturated),
            None => {
                // Empty intersection: keep the lethal constraint alone.
                let keep = threat_c.as_ref().or(peer_c.as_ref());
                let corrected = keep.map_or(u_ref, |k| u_ref + k.correction(&u_ref));
                let b = constraint::bound(&corrected, keep, p.a_uav_max);
                let by_threat = threat_c.is_some();
                (b.u, by_threat, !by_threat && peer_c.is_some(), b.saturated)
            }
        }
    };
    let u = if finite_vec(&u) { u } else { Vec3::zeros() };
    SafetyOutput {
        u_safe: u - u0,
        u,
        h: finite_or_clamped(h),
        psi: finite_or_clamped(psi),
        threat: thr.map(|t| t.id),
        threat_weight: weight,
        peer: peer.map(|(id, _)| id),
        threat_active: threat_tight || u_ref != u0,
        peer_active: peer_tight,
        active: u != u0,
        saturated,
    }
}
