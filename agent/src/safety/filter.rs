//! The safety layer's one entry point: the paper's filter (56)–(58), its ablation and the
//! baselines of §4.2, plus UAV–UAV deconfliction.
//!
//! Order of one call (not given by the paper):
//! 1. the most imminent peer constraint ([`uav_conflict`]) corrects u_nom by (57);
//! 2. the nearest threat's constraint (56) (or APF) corrects that command — applied last so
//!    that the threat, the lethal one, always wins where the two disagree;
//! 3. ‖u‖ ≤ a_uav,max, keeping the threat constraint (else the peer one) if the bound allows
//!    ([`constraint::bound`]); `saturated` records that the bound was hit, after which the
//!    constraint may not hold (the proof of Theorem 1 drops the drift term).
//!
//! `none` returns u_nom untouched and ignores peers too: it is "no safety layer".
//!
//! [`uav_conflict`]: crate::safety::uav_conflict

use crate::safety::constraint::{self, Constraint};
use crate::safety::{apf, distance_cbf, uav_conflict, vo_cbf};
use hawk_model::frame::v3;
use hawk_model::msg::Track;
use hawk_model::{Params, SafetyMethod, Vec3};

/// What the safety layer did this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyOutput {
    /// u − u_nom: everything the layer added (corrections and the bound).
    pub u_safe: Vec3,
    /// The final command, ‖u‖ ≤ a_uav,max (except for `none`, which passes u_nom through).
    pub u: Vec3,
    /// h of the threat constraint the method enforces (VO-CBF (47) or the distance CBF); for
    /// `none` and `apf`, which enforce none, the proposed (47) as a diagnostic. 0 without threat.
    pub h: f64,
    /// ψ of that constraint at the command it corrects (u_nom unless a peer correction came
    /// first); for `none` and `apf` the proposed robust ψ at u_nom. 0 without threat.
    pub psi: f64,
    /// The nearest observed threat (56), if any.
    pub threat: Option<u32>,
    /// A correction (threat, peer or APF) changed the command.
    pub active: bool,
    /// ‖u‖ was cut to a_uav,max.
    pub saturated: bool,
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

/// The safety filter: u_nom → bounded safe command for one UAV and one tick.
///
/// `threats`: the observed threat tracks; `peers`: (position, velocity) of the peers heard
/// from. A non-finite u_nom is treated as 0 (except by `none`, which passes it through);
/// non-finite tracks and peers are ignored.
#[allow(clippy::too_many_arguments)]
pub fn filter(
    method: SafetyMethod,
    own_pos: &Vec3,
    own_vel: &Vec3,
    u_nom: &Vec3,
    threats: &[Track],
    peers: &[(Vec3, Vec3)],
    p: &Params,
) -> SafetyOutput {
    let own_ok = finite_vec(own_pos) && finite_vec(own_vel);
    let thr = if own_ok {
        nearest(own_pos, threats)
    } else {
        None
    };
    let rel = thr.map(|t| (v3(t.pos) - own_pos, v3(t.vel) - own_vel));
    let proposed = |robust: bool| {
        rel.map(|(p_r, v_r)| {
            vo_cbf::threat_constraint(&p_r, &v_r, p.d, p.D_safe_uav, p.kappa, p.a_thr_max, robust)
        })
    };

    if method == SafetyMethod::None {
        let (h, psi) = proposed(true).map_or((0.0, 0.0), |(c, cbf)| (cbf.h, c.psi(u_nom)));
        return SafetyOutput {
            u_safe: Vec3::zeros(),
            u: *u_nom,
            h: finite_or_clamped(h),
            psi: finite_or_clamped(psi),
            threat: thr.map(|t| t.id),
            active: false,
            saturated: false,
        };
    }

    let u0 = if finite_vec(u_nom) {
        *u_nom
    } else {
        Vec3::zeros()
    };
    let mut u = u0;

    let peer = if own_ok {
        uav_conflict::most_imminent(own_pos, own_vel, &u, peers, p.D_safe_uav, p.kappa)
    } else {
        None
    };
    if let Some(pc) = &peer {
        u += pc.correction(&u);
    }

    let (keep, h, psi): (Option<Constraint>, f64, f64) = match method {
        SafetyMethod::Proposed | SafetyMethod::VoCbfNothreat => {
            let robust = method == SafetyMethod::Proposed;
            match proposed(robust) {
                Some((c, cbf)) => {
                    let psi = c.psi(&u);
                    u += c.correction(&u);
                    (Some(c), cbf.h, psi)
                }
                None => (None, 0.0, 0.0),
            }
        }
        SafetyMethod::DistanceCbf => match rel {
            Some((p_r, v_r)) => {
                let (c, h) = distance_cbf::constraint(&p_r, &v_r, p.D_safe_uav, p.kappa);
                let psi = c.psi(&u);
                u += c.correction(&u);
                (Some(c), h, psi)
            }
            None => (None, 0.0, 0.0),
        },
        SafetyMethod::Apf | SafetyMethod::None => {
            let (h, psi) = proposed(true).map_or((0.0, 0.0), |(c, cbf)| (cbf.h, c.psi(&u0)));
            if own_ok {
                u += apf::repulsion(own_pos, threats, apf::APF_GAIN, apf::APF_RADIUS);
            }
            (None, h, psi)
        }
    };

    if !finite_vec(&u) {
        u = u0;
    }
    let active = u != u0;
    let b = constraint::bound(&u, keep.as_ref().or(peer.as_ref()), p.a_uav_max);
    let u = if finite_vec(&b.u) { b.u } else { Vec3::zeros() };
    SafetyOutput {
        u_safe: u - u0,
        u,
        h: finite_or_clamped(h),
        psi: finite_or_clamped(psi),
        threat: thr.map(|t| t.id),
        active,
        saturated: b.saturated,
    }
}
