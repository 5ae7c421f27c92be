//! UAV–UAV conflicts. The paper requires them avoided but gives no law (DESIGN.md §2).
//!
//! We reuse (47) with a constant radius (d = 0, ρ = [`PEER_MARGIN`]·D_safe,uav): the adaptive
//! d = 0.5 cone is hundreds of metres wide at kilometres and would keep the swarm from
//! converging on the targets. Responsibility is shared as in reciprocal collision avoidance: each UAV assumes
//! its peer's acceleration is 0 and enforces half of the drift and class-K terms,
//!
//! ψ_peer(u_i) = ½(L_f h + κh) + L_g h^i·u_i ≥ 0,
//!
//! so when both peers satisfy theirs, the pair satisfies
//! L_f h + L_g h^i u_i + L_g h^j u_j + κh ≥ 0
//! (h is symmetric under swapping the two UAVs, and L_g h^j = −L_g h^i).
//! Of several peers only the most imminent one — the lowest ψ_peer at the current command —
//! is enforced, like the nearest threat of (56).

use crate::safety::constraint::Constraint;
use crate::safety::vo_cbf;
use hawk_model::Vec3;

/// Inflation of D_safe,uav for the peer cone. h ≥ 0 only keeps the relative velocity tangent
/// to the sphere of radius ρ, so the closest approach tends to exactly ρ; the time step and the
/// one-tick-old peer message would then eat into D_safe,uav itself. 25 % is a few ticks of
/// closing speed at the tangent point.
pub const PEER_MARGIN: f64 = 1.25;

/// The shared-responsibility constraint against one peer at (pos, vel).
pub fn peer_constraint(
    own_pos: &Vec3,
    own_vel: &Vec3,
    peer: &(Vec3, Vec3),
    d_safe: f64,
    kappa: f64,
) -> Constraint {
    let p_r = peer.0 - own_pos;
    let v_r = peer.1 - own_vel;
    let cbf = vo_cbf::eval(&p_r, &v_r, 0.0, PEER_MARGIN * d_safe);
    let l = vo_cbf::lie(&cbf, &v_r);
    Constraint {
        a: l.lg_own,
        c: 0.5 * (l.lf + kappa * cbf.h),
    }
}

/// The constraint of the most imminent peer at command `u` (lowest ψ_peer(u)); `None` without
/// (finite) peers.
pub fn most_imminent(
    own_pos: &Vec3,
    own_vel: &Vec3,
    u: &Vec3,
    peers: &[(Vec3, Vec3)],
    d_safe: f64,
    kappa: f64,
) -> Option<Constraint> {
    peers
        .iter()
        .filter(|(p, v)| p.iter().chain(v.iter()).all(|x| x.is_finite()))
        .map(|peer| peer_constraint(own_pos, own_vel, peer, d_safe, kappa))
        .filter(|c| c.psi(u).is_finite())
        .min_by(|a, b| a.psi(u).total_cmp(&b.psi(u)))
}
