//! UAV–UAV conflicts. The paper requires them avoided but gives no law (docs/errata.md, UAV–UAV
//! conflicts).
//!
//! We reuse (47) with a constant radius (d = 0, ρ = [`PEER_MARGIN`]·D_safe,uav): the adaptive
//! d = 0.5 cone is hundreds of metres wide at kilometres and would keep the swarm from
//! converging on the targets. Responsibility is shared as in reciprocal collision avoidance:
//! each UAV assumes its peer's acceleration is 0 and enforces half of the drift and class-K
//! terms,
//!
//! ψ_peer(u_i) = ½(L_f h + κh) + L_g h^i·u_i ≥ 0,
//!
//! so when both peers satisfy theirs, the pair satisfies
//! L_f h + L_g h^i u_i + L_g h^j u_j + κh ≥ 0
//! (h is symmetric under swapping the two UAVs, and L_g h^j = −L_g h^i).
//!
//! Of several peers one is enforced, like the nearest threat of (56); which one is
//! [`PeerRule`] (a `[params]` extension, `peer_rule`). The default, `horizon`, takes the
//! lowest ψ_peer among the peers within D_det,uav whose closest approach at constant velocity
//! lies ahead and before the own arrival (0 ≤ t_cpa ≤ t_go + [`T_GO_SLACK_S`]). Why: with the lowest ψ over every
//! peer heard within D_com (10 km), some conflict is always predicted in the synchronised final
//! approach — UAVs converging on one target group meet, at constant velocity, around or after
//! the moment they arrive — and its correction competes with the threat's for the 30 m/s²
//! budget (RESULTS.md measures the three rules).

use crate::safety::constraint::Constraint;
use crate::safety::vo_cbf;
use hawk_model::{PeerRule, Vec3};

/// Inflation of D_safe,uav for the peer cone. h ≥ 0 only keeps the relative velocity tangent
/// to the sphere of radius ρ, so the closest approach tends to exactly ρ; the time step and the
/// one-tick-old peer message would then eat into D_safe,uav itself. 25 % is a few ticks of
/// closing speed at the tangent point.
pub const PEER_MARGIN: f64 = 1.25;

/// Slack (s) of the `horizon` rule: a conflict predicted up to this long after the own t_go
/// still counts. Two UAVs that ended up on one target (possible under message loss, when the
/// target claims do not get through) meet exactly at arrival, t_cpa ≈ t_go; without the slack
/// the rule let them collide (paper-4.1 seed 14 at 20 % loss). One second past arrival is
/// ~350 m beyond the target, where conflicts between UAVs on distinct targets begin.
pub const T_GO_SLACK_S: f64 = 1.0;

/// A peer as the safety layer sees it: its id and its state brought to now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeerTrack {
    /// The peer's agent id.
    pub id: u32,
    /// Its position (m, z-down), brought to now at constant velocity.
    pub pos: Vec3,
    /// Its velocity (m/s, z-down) as last heard.
    pub vel: Vec3,
}

/// The shared-responsibility constraint against one peer at (pos, vel).
pub fn peer_constraint(
    own_pos: &Vec3,
    own_vel: &Vec3,
    peer: &PeerTrack,
    d_safe: f64,
    kappa: f64,
) -> Constraint {
    let p_r = peer.pos - own_pos;
    let v_r = peer.vel - own_vel;
    let cbf = vo_cbf::eval(&p_r, &v_r, 0.0, PEER_MARGIN * d_safe);
    let l = vo_cbf::lie(&cbf, &v_r);
    Constraint {
        a: l.lg_own,
        c: 0.5 * (l.lf + kappa * cbf.h),
    }
}

/// Time of closest approach at constant velocities (s; 0 when the relative velocity is 0,
/// negative when the closest approach is past).
pub fn t_cpa(own_pos: &Vec3, own_vel: &Vec3, peer: &PeerTrack) -> f64 {
    let p_r = peer.pos - own_pos;
    let v_r = peer.vel - own_vel;
    let v2 = v_r.norm_squared();
    if v2 > 0.0 {
        -p_r.dot(&v_r) / v2
    } else {
        0.0
    }
}

/// What the peer layer needs besides the peers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeerContext {
    /// Which peer is enforced (the `peer_rule` extension).
    pub rule: PeerRule,
    /// D_safe,uav (m); the peer cone's radius is [`PEER_MARGIN`] times it.
    pub d_safe: f64,
    /// Class-K gain κ of (57), as for the threat constraint.
    pub kappa: f64,
    /// D_det,uav: the `nearest` and `horizon` rules look no farther.
    pub range: f64,
    /// The own t_go (s; +∞ when there is none): the `horizon` rule's bound on t_cpa.
    pub t_go: f64,
}

/// The peer the rule enforces at command `u`, with its constraint; `None` without a
/// (finite, eligible) peer.
pub fn choose(
    own_pos: &Vec3,
    own_vel: &Vec3,
    u: &Vec3,
    peers: &[PeerTrack],
    ctx: &PeerContext,
) -> Option<(u32, Constraint)> {
    let finite = |p: &&PeerTrack| p.pos.iter().chain(p.vel.iter()).all(|x| x.is_finite());
    let in_range = |p: &&PeerTrack| (p.pos - own_pos).norm() <= ctx.range;
    let with = |p: &PeerTrack| {
        (
            p.id,
            peer_constraint(own_pos, own_vel, p, ctx.d_safe, ctx.kappa),
        )
    };
    let lowest_psi =
        |a: &(u32, Constraint), b: &(u32, Constraint)| a.1.psi(u).total_cmp(&b.1.psi(u));
    let finite_psi = |c: &(u32, Constraint)| c.1.psi(u).is_finite();
    match ctx.rule {
        PeerRule::LowestPsi => peers
            .iter()
            .filter(finite)
            .map(with)
            .filter(finite_psi)
            .min_by(lowest_psi),
        PeerRule::Nearest => peers
            .iter()
            .filter(finite)
            .filter(in_range)
            .min_by(|a, b| {
                let da = (a.pos - own_pos).norm_squared();
                let db = (b.pos - own_pos).norm_squared();
                da.total_cmp(&db).then(a.id.cmp(&b.id))
            })
            .map(with)
            .filter(finite_psi),
        PeerRule::Horizon => peers
            .iter()
            .filter(finite)
            .filter(in_range)
            .filter(|p| {
                let t = t_cpa(own_pos, own_vel, p);
                t >= 0.0 && (ctx.t_go.is_nan() || t <= ctx.t_go + T_GO_SLACK_S)
            })
            .map(with)
            .filter(finite_psi)
            .min_by(lowest_psi),
    }
}
