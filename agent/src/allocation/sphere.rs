//! The task sphere around the target group (21)–(22), its anchor points, and the anchor score
//! (23) that CBBA auctions.
//!
//! Every agent sees the same target tracks, so every agent must derive the same sphere and the
//! same anchors from them: everything here is a plain sequence of IEEE operations on its
//! arguments (fixed summation order, no randomness, no hashing), so one binary on one platform
//! gives identical bits in every process.

use hawk_model::Vec3;

/// Erratum (docs/errata.md, (23)): the count |N_em| is raised by this ε so an anchor with no
/// target within D_env still has a positive score. Without it such an anchor could never be won
/// and a UAV whose only winnable anchors are empty would get none; with it, empty anchors are
/// ranked by distance alone (ε/‖p_i − p_anchor‖), and any real target outweighs ε.
pub const EMPTY_ANCHOR_EPS: f64 = 1e-3;

/// Floor (m) on ‖p_i − p_anchor‖ in (23): a UAV exactly on an anchor would divide by zero.
pub const MIN_ANCHOR_DISTANCE: f64 = 1.0;

/// The modelled task area S of (21): a ball of radius D_task around the target centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskSphere {
    /// p_ig,c of (22): mean target position.
    pub center: Vec3,
    /// D_env of (22): largest target distance from the centre.
    pub d_env: f64,
    /// D_task = D_env + D_bound of (22).
    pub d_task: f64,
}

/// Task sphere (21)–(22) of the targets: centre = mean position, D_env = max distance from it,
/// D_task = D_env + D_bound. The result does not depend on the order of `targets`, bit for bit.
///
/// `None` when there is no target. A negative `d_bound` is read as 0 (a boundary layer cannot
/// be thinner than nothing, and a negative D_task would put anchors inside out).
pub fn task_sphere(targets: &[Vec3], d_bound: f64) -> Option<TaskSphere> {
    task_sphere_with(targets, d_bound, &mut SphereOrder::default())
}

/// The canonical summation order of the last [`task_sphere_with`] call: always a permutation
/// of 0..n (only that function changes it).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SphereOrder(Vec<usize>);

/// [`task_sphere`], sorting the permutation `order` the caller keeps from tick to tick: the
/// targets move little between ticks, so last tick's canonical order is nearly sorted and
/// re-sorting it is one pass with no allocation. The result is bit for bit that of
/// [`task_sphere`] whatever `order` holds.
pub fn task_sphere_with(
    targets: &[Vec3],
    d_bound: f64,
    order: &mut SphereOrder,
) -> Option<TaskSphere> {
    if targets.is_empty() {
        return None;
    }
    let order = &mut order.0;
    if order.len() != targets.len() {
        order.clear();
        order.extend(0..targets.len());
    }
    // Float addition is not associative: sum in a canonical order so that two agents that
    // list the same targets differently still get the same bits. The order is total
    // (total_cmp), and two targets that compare equal are bit-identical, so the sorted
    // sequence of positions — and the sum — do not depend on where the sort started.
    let canonical = |&a: &usize, &b: &usize| {
        let (a, b) = (&targets[a], &targets[b]);
        a.x.total_cmp(&b.x)
            .then_with(|| a.y.total_cmp(&b.y))
            .then_with(|| a.z.total_cmp(&b.z))
    };
    // Most ticks last tick's order still holds: one inlined pass confirms it, where the sort
    // would make a call per element to find nothing to move. Sorting a sorted slice leaves it
    // as it is, so skipping the sort then changes nothing.
    if !order.is_sorted_by(|a, b| canonical(a, b).is_le()) {
        order.sort_by(canonical);
    }
    let sum = order.iter().fold(Vec3::zeros(), |acc, &i| acc + targets[i]);
    let center = sum / targets.len() as f64;
    let d_env = targets
        .iter()
        .map(|p| (p - center).norm())
        .fold(0.0_f64, f64::max);
    let d_bound = if d_bound.is_finite() {
        d_bound.max(0.0)
    } else {
        0.0
    };
    Some(TaskSphere {
        center,
        d_env,
        d_task: d_env + d_bound,
    })
}

/// The N anchor points p_env,m "uniformly distributed on the sphere" (§3.1.1), m = 0..N, on the
/// surface of radius D_task around the centre.
///
/// The paper does not say how to spread them; we use the Fibonacci (golden-angle) lattice,
/// which is near-uniform for every N and needs no iteration. Orientation, in the z-down frame:
/// anchor 0 is the one nearest the top of the sphere (most negative z, highest altitude) and
/// the lattice descends, anchor N−1 nearest the bottom; for anchor m the unit height is
/// u_m = 1 − (2m + 1)/N measured *upward* (z = centre.z − D_task·u_m), and the azimuth is
/// φ_m = m·π(3 − √5) from +x toward +y. N = 1 gives one point on the equator at +x.
///
/// The anchors are fixed in the inertial frame, not in the target group: as the group moves,
/// anchor m keeps its direction from the centre, so an anchor index names the same sector of
/// the encirclement from tick to tick. With a flat, low target group the lower anchors can lie
/// below the ground; they still name a sector for the target choice.
pub fn anchor_points(s: &TaskSphere, n: usize) -> Vec<Vec3> {
    (0..n).filter_map(|m| anchor_point(s, n, m)).collect()
}

/// Anchor `m` of [`anchor_points`]`(s, n)` alone (each anchor depends only on its own index),
/// for the hot path that needs just the own one; `None` when m ≥ n.
pub fn anchor_point(s: &TaskSphere, n: usize, m: usize) -> Option<Vec3> {
    anchor_dir(n, m).map(|dir| anchor_on(s, &dir))
}

/// The unit direction from the centre of anchor `m` of `n` ([`anchor_points`]): it depends on
/// (n, m) alone, so a caller that needs the same anchor every tick can keep it. `None` when
/// m ≥ n.
pub fn anchor_dir(n: usize, m: usize) -> Option<Vec3> {
    if m >= n {
        return None;
    }
    let golden = std::f64::consts::PI * (3.0 - 5.0_f64.sqrt());
    let nf = n as f64;
    let mf = m as f64;
    let up = 1.0 - (2.0 * mf + 1.0) / nf;
    let ring = (1.0 - up * up).max(0.0).sqrt();
    let (sin_phi, cos_phi) = (mf * golden).sin_cos();
    Some(Vec3::new(ring * cos_phi, ring * sin_phi, -up))
}

/// The anchor of unit direction `dir` ([`anchor_dir`]) on sphere `s`: p_env,m = centre +
/// D_task·dir, bit for bit what [`anchor_point`] gives.
pub fn anchor_on(s: &TaskSphere, dir: &Vec3) -> Vec3 {
    s.center + dir * s.d_task
}

/// Score B_im of UAV i for anchor m, (23): B = K_B·|N_em| / ‖p_i − p_env,m‖ with
/// N_em = { targets within D_env of the anchor }.
///
/// The paper's radius in (23) is printed D_env and called D_e in the text; we use the sphere's
/// D_env. Erratum (docs/errata.md, (23)): |N_em| + [`EMPTY_ANCHOR_EPS`], so every anchor scores > 0
/// and every UAV can win one. The distance is floored at [`MIN_ANCHOR_DISTANCE`]. Returns 0 for
/// a non-positive K_B (no bid) and never a NaN: a non-finite result is reported as 0.
pub fn anchor_score(p_i: &Vec3, anchor: &Vec3, targets: &[Vec3], d_env: f64, k_bid: f64) -> f64 {
    if k_bid.is_nan() || k_bid <= 0.0 {
        return 0.0;
    }
    let near = targets
        .iter()
        .filter(|t| (*t - anchor).norm() <= d_env)
        .count() as f64;
    let dist = (p_i - anchor).norm().max(MIN_ANCHOR_DISTANCE);
    let b = k_bid * (near + EMPTY_ANCHOR_EPS) / dist;
    if b.is_finite() {
        b
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_of_two_points() {
        let t = [Vec3::new(-100.0, 0.0, 0.0), Vec3::new(100.0, 0.0, 0.0)];
        let s = task_sphere(&t, 50.0).unwrap();
        assert_eq!(s.center, Vec3::zeros());
        assert!((s.d_env - 100.0).abs() < 1e-12);
        assert!((s.d_task - 150.0).abs() < 1e-12);
        assert!(task_sphere(&[], 50.0).is_none());
    }

    #[test]
    fn kept_order_gives_the_same_bits() {
        // Positions whose sum depends on the order of addition.
        let mut t: Vec<Vec3> = (0..16)
            .map(|i| {
                let f = i as f64;
                Vec3::new(1e16 * (f % 3.0) + f * 0.1, (f * 7.3).sin() * 1e3, -f / 3.0)
            })
            .collect();
        t.push(t[4]);
        let mut order = SphereOrder(vec![1, 0]);
        for k in 0..20 {
            let want = task_sphere(&t, 50.0);
            assert_eq!(task_sphere_with(&t, 50.0, &mut order), want);
            t.rotate_left(k % 5);
            t[k % 7].x += 3.0;
            if k == 10 {
                t.pop();
            }
        }
    }

    #[test]
    fn anchors_lie_on_sphere_and_start_at_top() {
        let s = TaskSphere {
            center: Vec3::new(10.0, -20.0, -1000.0),
            d_env: 300.0,
            d_task: 800.0,
        };
        for n in 1..20 {
            let a = anchor_points(&s, n);
            assert_eq!(a.len(), n);
            for p in &a {
                assert!(((p - s.center).norm() - s.d_task).abs() < 1e-9);
            }
            if n > 1 {
                // z-down: the first anchor is above the centre, the last below.
                assert!(a[0].z < s.center.z);
                assert!(a[n - 1].z > s.center.z);
            }
        }
        assert!(anchor_points(&s, 0).is_empty());
        for n in 0..20 {
            let all = anchor_points(&s, n);
            for m in 0..n + 2 {
                assert_eq!(anchor_point(&s, n, m), all.get(m).copied());
            }
        }
    }

    #[test]
    fn anchors_are_spread() {
        // Uniform spread: the closest pair of 6 anchors is not much closer than an even
        // split of the surface would allow.
        let s = TaskSphere {
            center: Vec3::zeros(),
            d_env: 0.0,
            d_task: 1.0,
        };
        let a = anchor_points(&s, 6);
        let mut min_d = f64::MAX;
        for i in 0..6 {
            for j in i + 1..6 {
                min_d = min_d.min((a[i] - a[j]).norm());
            }
        }
        let even = (4.0 * std::f64::consts::PI / 6.0).sqrt();
        assert!(min_d > 0.6 * even, "min {min_d} vs {even}");
    }

    #[test]
    fn score_counts_targets_and_discounts_distance() {
        let anchor = Vec3::new(0.0, 0.0, 0.0);
        let t = [Vec3::new(10.0, 0.0, 0.0), Vec3::new(500.0, 0.0, 0.0)];
        let p = Vec3::new(0.0, 1000.0, 0.0);
        let b = anchor_score(&p, &anchor, &t, 100.0, 2.0);
        assert!((b - 2.0 * (1.0 + EMPTY_ANCHOR_EPS) / 1000.0).abs() < 1e-15);
        // Empty anchor: positive, and closer is better.
        let far = anchor_score(&p, &anchor, &[], 100.0, 1.0);
        let near = anchor_score(&Vec3::new(0.0, 10.0, 0.0), &anchor, &[], 100.0, 1.0);
        assert!(far > 0.0 && near > far);
        // On the anchor: finite.
        assert!(anchor_score(&anchor, &anchor, &t, 100.0, 1.0).is_finite());
        assert_eq!(anchor_score(&p, &anchor, &t, 100.0, 0.0), 0.0);
    }
}
