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

/// The solution of [`solve_all`]: bit k of `active` is set when constraint k (in the order
/// given) holds with equality there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolutionAll {
    /// The command (m/s², z-down) nearest u_ref within the constraints and the ball.
    pub u: Vec3,
    /// Bit k: constraint k is active.
    pub active: u64,
    /// ‖u‖ = a_max is active.
    pub saturated: bool,
}

/// The most constraints [`solve_all`] takes (its active set is a 64-bit mask).
pub const MAX_CONSTRAINTS: usize = 64;

/// Solves the QP for up to two constraints (`None` entries are absent). `None` when the
/// feasible set is empty or the input is not finite.
pub fn solve(u_ref: &Vec3, cons: [Option<&Constraint>; 2], a_max: f64) -> Option<Solution> {
    let mut list = [Constraint {
        a: Vec3::zeros(),
        c: 0.0,
    }; 2];
    let mut index = [0usize; 2];
    let mut n = 0;
    for (k, c) in cons.iter().enumerate() {
        if let Some(c) = c {
            list[n] = **c;
            index[n] = k;
            n += 1;
        }
    }
    let s = solve_all(u_ref, &list[..n], a_max)?;
    let mut active = [false; 2];
    for (j, &k) in index[..n].iter().enumerate() {
        active[k] = s.active & (1 << j) != 0;
    }
    Some(Solution {
        u: s.u,
        active,
        saturated: s.saturated,
    })
}

/// Solves the QP for any number of constraints (at most [`MAX_CONSTRAINTS`]; the rest are
/// ignored). In ℝ³ at most three independent planes meet in a point, so besides the
/// candidates of the module docs for every plane and every pair of planes, each triple of
/// planes adds the point where they meet. `None` when the feasible set is empty or the input
/// is not finite.
pub fn solve_all(u_ref: &Vec3, cons: &[Constraint], a_max: f64) -> Option<SolutionAll> {
    if !(a_max.is_finite() && a_max >= 0.0 && u_ref.iter().all(|x| x.is_finite())) {
        return None;
    }
    let cons = &cons[..cons.len().min(MAX_CONSTRAINTS)];
    // An a ≈ 0 constraint cannot be moved by the command: it holds or nothing can fix it.
    let mut cs: Vec<(usize, Constraint)> = Vec::with_capacity(cons.len());
    for (k, c) in cons.iter().enumerate() {
        let finite = c.c.is_finite() && c.a.iter().all(|x| x.is_finite());
        if finite && c.a.norm_squared() > A2_MIN {
            cs.push((k, *c));
        } else if c.a.norm_squared() <= A2_MIN && (c.c.is_nan() || c.c < 0.0) {
            return None;
        }
    }
    let mut best: Option<(f64, SolutionAll)> = None;
    let mut consider = |u: Vec3, active: u64, saturated: bool| {
        if !u.iter().all(|x| x.is_finite()) || u.norm() > a_max * (1.0 + REL_TOL) + 1e-12 {
            return;
        }
        for (_, c) in &cs {
            let scale = c.a.norm() * a_max.max(u_ref.norm()) + c.c.abs() + 1.0;
            if c.psi(&u) < -REL_TOL * scale {
                return;
            }
        }
        let d2 = (u - u_ref).norm_squared();
        if best.is_none_or(|(b, _)| d2 < b) {
            best = Some((
                d2,
                SolutionAll {
                    u,
                    active,
                    saturated,
                },
            ));
        }
    };
    consider(*u_ref, 0, false);
    let n = u_ref.norm();
    if n > 0.0 {
        consider(u_ref * (a_max / n), 0, true);
    }
    for (k, c) in &cs {
        let active = 1 << k;
        let a2 = c.a.norm_squared();
        consider(u_ref - c.a * (c.psi(u_ref) / a2), active, false);
        if let Some(q) = circle_nearest(u_ref, c, a_max) {
            consider(q, active, true);
        }
    }
    for (i, (ki, ci)) in cs.iter().enumerate() {
        for (kj, cj) in &cs[i + 1..] {
            let Some((q0, dir)) = line(ci, cj) else {
                continue;
            };
            let active = (1 << ki) | (1 << kj);
            // Projection of u_ref on the line, and the line's points on the sphere.
            let q = q0 + dir * dir.dot(&(u_ref - q0));
            consider(q, active, false);
            let t2 = a_max * a_max - q0.norm_squared();
            if t2 >= 0.0 {
                let t = t2.sqrt();
                consider(q0 + dir * t, active, true);
                consider(q0 - dir * t, active, true);
            }
        }
    }
    for (i, (ki, ci)) in cs.iter().enumerate() {
        for (j, (kj, cj)) in cs.iter().enumerate().skip(i + 1) {
            for (kl, cl) in &cs[j + 1..] {
                if let Some(q) = point(ci, cj, cl) {
                    consider(q, (1 << ki) | (1 << kj) | (1 << kl), false);
                }
            }
        }
    }
    best.map(|(_, s)| s)
}

/// The point where three planes meet, by Cramer's rule: u = −(c₁ a₂×a₃ + c₂ a₃×a₁ +
/// c₃ a₁×a₂) / (a₁·(a₂×a₃)). `None` when they do not meet in one point (the triple product is
/// ≈ 0 against the rows' norms): then at most two of them are independent, which the pair
/// candidates cover.
fn point(c1: &Constraint, c2: &Constraint, c3: &Constraint) -> Option<Vec3> {
    let x23 = c2.a.cross(&c3.a);
    let det = c1.a.dot(&x23);
    let scale = c1.a.norm() * c2.a.norm() * c3.a.norm();
    if det.is_nan() || det.abs() <= 1e-9 * scale {
        return None;
    }
    let u = -(x23 * c1.c + c3.a.cross(&c1.a) * c2.c + c1.a.cross(&c2.a) * c3.c) / det;
    Some(u)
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
    fn three_planes_meet_in_their_corner() {
        // u_x ≥ 1, u_y ≥ 2, u_z ≥ 3 from the origin: the corner (1, 2, 3), all three active.
        let cs = [
            con([1.0, 0.0, 0.0], -1.0),
            con([0.0, 1.0, 0.0], -2.0),
            con([0.0, 0.0, 1.0], -3.0),
        ];
        let s = solve_all(&Vec3::zeros(), &cs, 30.0).unwrap();
        assert!((s.u - Vec3::new(1.0, 2.0, 3.0)).norm() < 1e-12, "{:?}", s.u);
        assert_eq!(s.active, 0b111);
        // A fourth, slack plane changes nothing; a fourth that cuts the corner off moves it.
        let mut four = cs.to_vec();
        four.push(con([1.0, 1.0, 1.0], 0.0));
        assert_eq!(solve_all(&Vec3::zeros(), &four, 30.0).unwrap().u, s.u);
        four[3] = con([1.0, 1.0, 1.0], -9.0);
        let s4 = solve_all(&Vec3::zeros(), &four, 30.0).unwrap();
        for c in &four {
            assert!(c.psi(&s4.u) >= -1e-9, "{:?} violates {c:?}", s4.u);
        }
        assert!(s4.active & 0b1000 != 0);
        // Two of them agree with the two-constraint form, bit for bit.
        let two = solve(&Vec3::zeros(), [Some(&cs[0]), Some(&cs[1])], 30.0).unwrap();
        let all = solve_all(&Vec3::zeros(), &cs[..2], 30.0).unwrap();
        assert_eq!(
            (two.u, two.active, two.saturated),
            (all.u, [true, true], all.saturated)
        );
        // The ball bounds it: a corner outside the ball makes the set empty.
        assert!(solve_all(&Vec3::zeros(), &cs, 3.0).is_none());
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
