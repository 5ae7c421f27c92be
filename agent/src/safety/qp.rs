//! The safety QP with both constraints at once: the command nearest to u_ref that satisfies
//! the threat constraint, the peer constraint and ‖u‖ ≤ a_uav,max,
//!
//! min ‖u − u_ref‖²  s.t.  a₁·u + c₁ ≥ 0,  a₂·u + c₂ ≥ 0,  ‖u‖ ≤ a_max,
//!
//! i.e. (48) with the peer's half-space added and the input set 𝕌 of (18) made explicit.
//! The paper solves one constraint in closed form (57); correcting for one constraint after
//! the other lets the second undo the first, and radial scaling afterwards can break both.
//!
//! The problem is a projection onto a convex set in ℝ³, so its solution is the feasible point
//! nearest u_ref among the minimisers of every active set: u_ref itself; its projection on
//! each plane a_k·u + c_k = 0 and on their line of intersection; its radial scaling onto the
//! sphere; the nearest point of each plane's circle on the sphere; the points where the line
//! pierces the sphere. Seven candidates at most, each in closed form: no iteration, no
//! tolerance to tune beyond round-off. `None` when the set is empty (the caller then falls back
//! to the threat constraint alone, [`crate::safety::constraint::bound`]).

use crate::safety::constraint::{circle_nearest, Constraint, A2_MIN};
use hawk_model::Vec3;

/// Relative round-off accepted when checking a candidate.
const REL_TOL: f64 = 1e-9;

/// The solution and which constraints hold with equality there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solution {
    /// The command (m/s², z-down) nearest u_ref within the constraints and the ball.
    pub u: Vec3,
    /// Constraint k is active (the solution lies on its plane), in the order given.
    pub active: [bool; 2],
    /// ‖u‖ = a_max is active.
    pub saturated: bool,
}

/// Solves the QP for up to two constraints (`None` entries are absent). `None` when the
/// feasible set is empty or the input is not finite.
pub fn solve(u_ref: &Vec3, cons: [Option<&Constraint>; 2], a_max: f64) -> Option<Solution> {
    if !(a_max.is_finite() && a_max >= 0.0 && u_ref.iter().all(|x| x.is_finite())) {
        return None;
    }
    let usable = |c: Option<&Constraint>| {
        c.filter(|c| c.c.is_finite() && c.a.iter().all(|x| x.is_finite()))
            .filter(|c| c.a.norm_squared() > A2_MIN)
            .copied()
    };
    let cs = [usable(cons[0]), usable(cons[1])];
    // An absent constraint whose a ≈ 0 still counts when it is violated: nothing can fix it.
    for c in cons.iter().flatten() {
        if c.a.norm_squared() <= A2_MIN && (c.c.is_nan() || c.c < 0.0) {
            return None;
        }
    }
    let mut best: Option<(f64, Solution)> = None;
    let mut consider = |u: Vec3, active: [bool; 2], saturated: bool| {
        if !u.iter().all(|x| x.is_finite()) || u.norm() > a_max * (1.0 + REL_TOL) + 1e-12 {
            return;
        }
        for c in cs.iter().flatten() {
            let scale = c.a.norm() * a_max.max(u_ref.norm()) + c.c.abs() + 1.0;
            if c.psi(&u) < -REL_TOL * scale {
                return;
            }
        }
        let d2 = (u - u_ref).norm_squared();
        if best.is_none_or(|(b, _)| d2 < b) {
            best = Some((
                d2,
                Solution {
                    u,
                    active,
                    saturated,
                },
            ));
        }
    };

    consider(*u_ref, [false; 2], false);
    let n = u_ref.norm();
    if n > 0.0 {
        consider(u_ref * (a_max / n), [false; 2], true);
    }
    for (k, c) in cs.iter().enumerate() {
        let Some(c) = c else { continue };
        let mut active = [false; 2];
        active[k] = true;
        let a2 = c.a.norm_squared();
        consider(u_ref - c.a * (c.psi(u_ref) / a2), active, false);
        if let Some(q) = circle_nearest(u_ref, c, a_max) {
            consider(q, active, true);
        }
    }
    if let [Some(c1), Some(c2)] = &cs {
        if let Some((q0, dir)) = line(c1, c2) {
            // Projection of u_ref on the line, and the line's points on the sphere.
            let q = q0 + dir * dir.dot(&(u_ref - q0));
            consider(q, [true; 2], false);
            let t2 = a_max * a_max - q0.norm_squared();
            if t2 >= 0.0 {
                let t = t2.sqrt();
                consider(q0 + dir * t, [true; 2], true);
                consider(q0 - dir * t, [true; 2], true);
            }
        }
    }
    best.map(|(_, s)| s)
}

/// The line where the two planes meet: its point nearest the origin and its unit direction.
/// `None` when the planes are (nearly) parallel — then at most one of them is active at the
/// solution, which the single-plane candidates cover.
fn line(c1: &Constraint, c2: &Constraint) -> Option<(Vec3, Vec3)> {
    let cross = c1.a.cross(&c2.a);
    let g11 = c1.a.norm_squared();
    let g22 = c2.a.norm_squared();
    let g12 = c1.a.dot(&c2.a);
    let det = g11 * g22 - g12 * g12;
    if det.is_nan() || det <= 1e-12 * g11 * g22 {
        return None;
    }
    // q0 = λ₁a₁ + λ₂a₂ with a_k·q0 = −c_k.
    let l1 = (-c1.c * g22 + c2.c * g12) / det;
    let l2 = (-c2.c * g11 + c1.c * g12) / det;
    let q0 = c1.a * l1 + c2.a * l2;
    Some((q0, cross.normalize()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn con(a: [f64; 3], c: f64) -> Constraint {
        Constraint {
            a: Vec3::from(a),
            c,
        }
    }

    #[test]
    fn feasible_reference_is_kept() {
        let u = Vec3::new(1.0, 2.0, 3.0);
        let c = con([1.0, 0.0, 0.0], 0.0);
        let s = solve(&u, [Some(&c), None], 30.0).unwrap();
        assert_eq!(s.u, u);
        assert_eq!(s.active, [false, false]);
        assert!(!s.saturated);
    }

    #[test]
    fn two_planes_meet_on_their_line() {
        // u_x ≥ 1 and u_y ≥ 1 from the origin: the corner (1, 1, 0).
        let c1 = con([1.0, 0.0, 0.0], -1.0);
        let c2 = con([0.0, 1.0, 0.0], -1.0);
        let s = solve(&Vec3::zeros(), [Some(&c1), Some(&c2)], 30.0).unwrap();
        assert!((s.u - Vec3::new(1.0, 1.0, 0.0)).norm() < 1e-12);
        assert_eq!(s.active, [true, true]);
        // Corrected one after the other, the second plane would be met but not the first
        // when they are oblique; jointly both hold.
        let c3 = con([1.0, 1.0, 0.0], -2.0);
        let s = solve(&Vec3::zeros(), [Some(&c1), Some(&c3)], 30.0).unwrap();
        assert!(c1.psi(&s.u) >= -1e-9 && c3.psi(&s.u) >= -1e-9);
    }

    #[test]
    fn empty_set_is_none() {
        // u_x ≥ 40 is outside the 30 ball.
        let c = con([1.0, 0.0, 0.0], -40.0);
        assert!(solve(&Vec3::zeros(), [Some(&c), None], 30.0).is_none());
        // u_x ≥ 1 and u_x ≤ −1.
        let c1 = con([1.0, 0.0, 0.0], -1.0);
        let c2 = con([-1.0, 0.0, 0.0], -1.0);
        assert!(solve(&Vec3::zeros(), [Some(&c1), Some(&c2)], 30.0).is_none());
    }
}
