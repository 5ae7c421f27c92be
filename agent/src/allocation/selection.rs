//! Hawk target selection, paper §3.1.2, eqs. (24)–(31).
//!
//! Three hawk criteria — proximity (24), margin (25)–(26), density (27)–(28) — each propose one
//! target near the UAV's own anchor; the evaluation J = J_d·J_o (29)–(31) picks one of the
//! three. On top of the paper (docs/errata.md, (24)–(31): nothing in (24)–(31) stops two UAVs
//! choosing the same target) targets claimed by a stronger peer are taken out first, and a
//! hysteresis keeps the current target so the choice does not flip from tick to tick.
//!
//! The procedure, in order:
//! 1. **Available targets.** A target claimed by a peer with a higher claim strength (equal
//!    strength: the lower id wins) is not available. Only the claims the peers sent are used.
//!    If every observed target is claimed away (fewer targets than UAVs) duplicates are
//!    unavoidable and all targets are available again.
//! 2. **Candidate set N_env,i** (24): the available targets within `d_env` of the own anchor.
//!    If it is empty (an anchor with no target in reach, or all of them claimed away), it falls
//!    back to the [`FALLBACK_NEAREST`] available targets nearest the anchor — the smallest
//!    widening that keeps the choice local to the anchor.
//! 3. **Criteria** over N_env,i give T_i1, T_i2, T_i3; the neighbourhoods of (26)–(28) are over
//!    *all* observed targets (the flock's shape does not depend on who claims what).
//! 4. **Evaluation** (29)–(31): J is a cost, the minimum wins (ties: criterion order).
//! 5. **Hysteresis.** The current target (if still observed and available) is kept unless the
//!    best candidate's J is below (1 − [`SWITCH_MARGIN`]) times the current target's J
//!    (evaluated with the same normalisation).

use hawk_model::frame::v3;
use hawk_model::msg::Track;
use hawk_model::{Params, Vec3};

/// When N_env,i is empty, the number of nearest available targets to the anchor used instead.
pub const FALLBACK_NEAREST: usize = 3;

/// Relative improvement of J needed to leave the current target (hysteresis). 20 %: targets
/// move at 10 m/s against UAVs at 300 m/s, so J changes slowly and a real change of situation
/// (a new anchor, a claim lost, a much better target) exceeds it, while measurement and
/// geometry drift do not.
pub const SWITCH_MARGIN: f64 = 0.2;

/// A peer's claim on a target, as it told us.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Claim {
    /// The claiming peer's id.
    pub sender: u32,
    /// The target it pursues.
    pub target: u32,
    /// The peer's winning anchor bid; higher wins, a non-finite value never wins.
    pub strength: f64,
}

/// Everything target selection needs for one UAV and one tick.
#[derive(Debug, Clone, Copy)]
pub struct SelectionInput<'a> {
    /// Own agent id (the tie-break of equal claim strengths: lower id wins).
    pub id: u32,
    /// Own position p_i (m, z-down).
    pub pos: Vec3,
    /// Own velocity v_i (m/s, z-down), for the orientation factor (30).
    pub vel: Vec3,
    /// Own anchor p̃_env,i (the anchor point won in the allocation).
    pub anchor: Vec3,
    /// The observed targets (id, position, velocity).
    pub targets: &'a [Track],
    /// D_env, the envelope sphere's radius (22), the reach of the candidate set (24).
    pub d_env: f64,
    /// The claims heard from the peers this tick.
    pub claims: &'a [Claim],
    /// Own claim strength (own winning anchor bid).
    pub strength: f64,
    /// The target pursued so far, if any (hysteresis).
    pub current: Option<u32>,
}

/// Result of [`select_target`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Selection {
    /// The chosen target, `None` only when no target is observed.
    pub target: Option<u32>,
    /// T_i1 (proximity), T_i2 (margin), T_i3 (density).
    pub candidates: [Option<u32>; 3],
    /// J of each candidate (31); `f64::INFINITY` where there is no candidate.
    pub costs: [f64; 3],
}

/// A target with finite position and velocity (others are ignored).
#[derive(Debug, Clone, Copy)]
struct Tg {
    id: u32,
    p: Vec3,
}

fn usable(targets: &[Track], out: &mut Vec<Tg>) {
    out.clear();
    out.extend(
        targets
            .iter()
            .filter(|t| t.pos.iter().chain(t.vel.iter()).all(|x| x.is_finite()))
            .map(|t| Tg {
                id: t.id,
                p: v3(t.pos),
            }),
    );
}

/// Working vectors of [`select_target_with`], kept by the caller from tick to tick so that a
/// selection allocates nothing. Their contents carry nothing from one call to the next.
#[derive(Debug, Clone, Default)]
pub struct SelectionScratch {
    all: Vec<Tg>,
    avail: Vec<usize>,
    /// The targets named by a claim that beats ours.
    lost: Vec<u32>,
    pool: Vec<usize>,
    /// Per usable target: distance to the own anchor (read only where it is set: see
    /// [`select_target_with`]).
    to_anchor: Vec<f64>,
    /// Per usable target (only those in the pool are set): margin and density scores.
    margin: Vec<f64>,
    density: Vec<f64>,
}

/// Whether a peer's claim takes `target` away from agent `id` with claim `strength`.
#[cfg(test)]
fn claimed_away(id: u32, strength: f64, target: u32, claims: &[Claim]) -> bool {
    claims
        .iter()
        .any(|c| c.target == target && outclaims(id, strength, c))
}

/// Whether claim `c` beats agent `id`'s own claim of strength `strength` (on whatever target
/// it names): a peer's, not NaN, stronger, or as strong from a lower id.
fn outclaims(id: u32, strength: f64, c: &Claim) -> bool {
    let own = if strength.is_nan() {
        f64::NEG_INFINITY
    } else {
        strength
    };
    c.sender != id
        && !c.strength.is_nan()
        && (c.strength > own || (c.strength == own && c.sender < id))
}

/// Index in `pool` of the largest `score` (NaN never wins; ties: lower target id).
fn arg_best(pool: &[usize], all: &[Tg], score: impl Fn(usize) -> f64) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for &j in pool {
        let s = score(j);
        if s.is_nan() {
            continue;
        }
        best = match best {
            Some((b, bs)) if bs > s || (bs == s && all[b].id < all[j].id) => Some((b, bs)),
            _ => Some((j, s)),
        };
    }
    best.map(|(j, _)| j)
}

/// The neighbour sums of target j both scores need, from one pass over its neighbours (each
/// distance computed once). The sums add the neighbours in the order of `all`, as the scores
/// always have.
struct NeighbourSums {
    /// Σ of the unit vectors from each non-coincident neighbour to j, and their count.
    unit: Vec3,
    n_unit: usize,
    /// Σ of the neighbour positions, and the neighbour count |N_nei,j|.
    pos: Vec3,
    n: usize,
}

/// A bound on squared distances beyond which `sq.sqrt() <= d` is certainly false, so the
/// square root need not be taken. With d⁺ the next double above d, a square above (d⁺)²
/// has an exact root above d⁺, which the correctly rounded `sqrt` cannot round below d⁺ > d;
/// the bound is the rounded (d⁺)² moved up one step, so at least (d⁺)². Infinite or NaN
/// for an infinite or NaN `d` (nothing is skipped); for a negative `d` nothing is within
/// anyway.
fn surely_beyond(d: f64) -> f64 {
    let up = d.next_up();
    (up * up).next_up()
}

fn neighbour_sums(j: usize, all: &[Tg], d_nei: f64) -> NeighbourSums {
    let pj = all[j].p;
    let mut out = NeighbourSums {
        unit: Vec3::zeros(),
        n_unit: 0,
        pos: Vec3::zeros(),
        n: 0,
    };
    // Neighbours N_nei,j (26)–(28): the other targets within D_nei. ‖p_j − p_k‖ is both the
    // neighbour test and the unit vector's length (bit for bit the ‖p_k − p_j‖ of the test:
    // negation is exact), so it is computed once — and not at all for a target that
    // `surely_beyond` puts out of reach from its square.
    let far = surely_beyond(d_nei);
    for (i, k) in all.iter().enumerate() {
        if i == j {
            continue;
        }
        let d = pj - k.p;
        let sq = d.norm_squared();
        if sq > far {
            continue;
        }
        // `norm()` is `norm_squared().sqrt()`: the same bits.
        let nd = sq.sqrt();
        let within = nd <= d_nei; // false for a NaN distance: no neighbour
        if !within {
            continue;
        }
        // Coincident targets have no direction between them.
        if nd > 0.0 {
            out.unit += d / nd;
            out.n_unit += 1;
        }
        out.pos += k.p;
        out.n += 1;
    }
    out
}

#[cfg(test)]
fn margin_score(j: usize, all: &[Tg], p_uav: &Vec3, d_nei: f64) -> f64 {
    margin_from(j, all, p_uav, &neighbour_sums(j, all, d_nei))
}

#[cfg(test)]
fn density_score(j: usize, all: &[Tg], d_nei: f64) -> f64 {
    density_from(j, all, &neighbour_sums(j, all, d_nei))
}

/// Margin score of target j, the quantity maximised in (25): ⟨LOS_ij/‖·‖, p'_j/‖p'_j‖⟩ with
/// p'_j (26) the mean unit vector from j's neighbours to j (j's "outward" direction).
///
/// Read literally (the sign is the paper's): a target scores high when its outward direction
/// points along the UAV's line of sight, i.e. it is on the rim of the flock on the far side as
/// seen from the UAV (the anchor restricts the candidates to the UAV's sector, so this is the
/// outermost target of that sector for a UAV coming from across the flock). A target with no neighbour is peripheral in every direction and gets
/// the top score 1; a target whose neighbours surround it evenly (p'_j ≈ 0, no outward
/// direction) gets 0, as does a UAV sitting on the target (no LOS).
fn margin_from(j: usize, all: &[Tg], p_uav: &Vec3, sums: &NeighbourSums) -> f64 {
    let pj = all[j].p;
    let (sum, n) = (sums.unit, sums.n_unit);
    if n == 0 {
        return 1.0;
    }
    let outward = sum / n as f64;
    let los = pj - p_uav;
    let (no, nl) = (outward.norm(), los.norm());
    if no <= 1e-9 || nl <= 0.0 || !nl.is_finite() {
        return 0.0;
    }
    (los / nl).dot(&(outward / no))
}

/// Density score of target j, the quantity maximised in (27): ‖p_j − p̄_j‖ / (1 + e^(−|N_nei,j|)).
///
/// Erratum (docs/errata.md, (27)–(28)): p̄_j is read as the mean neighbour *position* (the printed
/// mean of unit position vectors subtracted from a position is dimensionally wrong). The score
/// is high for a target at the edge of a crowded neighbourhood, facing the largest blank area.
/// A target with no neighbour has no neighbourhood to be off-centre in: score 0.
fn density_from(j: usize, all: &[Tg], sums: &NeighbourSums) -> f64 {
    let (sum, n) = (sums.pos, sums.n);
    if n == 0 {
        return 0.0;
    }
    let mean = sum / n as f64;
    (all[j].p - mean).norm() / (1.0 + (-(n as f64)).exp())
}

/// Orientation factor J_o,ij of (30) for a target at `pt`.
///
/// Erratum (docs/errata.md, (30)): δ_i, δ_ij are undefined. ⟨·,·⟩ is the inner product as in
/// (25), taken between the unit velocity v̂_i and the unit LOS to candidate j, i.e. cos δ_ij
/// with δ_ij the deviation angle: J_o = 1 − cos δ_ij / π ∈ [1 − 1/π, 1 + 1/π]. It grows with
/// the deviation, so J = J_d·J_o is a cost (the reading "1 − δ_ij/π" would shrink with the
/// deviation and make a target straight behind the cheapest). No velocity or no LOS: cos = 0.
fn orientation(p: &Vec3, v: &Vec3, pt: &Vec3) -> f64 {
    let los = pt - p;
    let denom = los.norm() * v.norm();
    let cos = if denom.is_finite() && denom > 0.0 {
        (los.dot(v) / denom).clamp(-1.0, 1.0)
    } else {
        0.0
    };
    1.0 - cos / std::f64::consts::PI
}

/// The first `k` of `items` stably sorted by `cmp`, into `out` (cleared first): what sorting
/// a copy of `items` and keeping its first `k` gives, in one pass that keeps only those `k`.
/// Each item goes after every kept one that is not greater (the stable order), and an item
/// pushed to place `k` or later can never come back into the first `k`.
fn first_sorted_into(
    out: &mut Vec<usize>,
    items: &[usize],
    k: usize,
    cmp: impl Fn(usize, usize) -> std::cmp::Ordering,
) {
    out.clear();
    for &j in items {
        let at = out
            .iter()
            .position(|&q| cmp(q, j).is_gt())
            .unwrap_or(out.len());
        if at < k {
            out.insert(at, j);
            out.truncate(k);
        }
    }
}

/// Choose the target to pursue, eqs. (24)–(31) with de-duplication and hysteresis (see the
/// module docs for the procedure).
pub fn select_target(inp: &SelectionInput, p: &Params) -> Selection {
    select_target_with(inp, p, &mut SelectionScratch::default())
}

/// [`select_target`] with working vectors the caller keeps (the agent's hot path).
pub fn select_target_with(
    inp: &SelectionInput,
    p: &Params,
    scratch: &mut SelectionScratch,
) -> Selection {
    let none = Selection {
        target: None,
        candidates: [None; 3],
        costs: [f64::INFINITY; 3],
    };
    let SelectionScratch {
        all,
        avail,
        lost,
        pool,
        to_anchor: anchor_d,
        margin,
        density,
    } = scratch;
    usable(inp.targets, all);
    let all = &all[..];
    let own_finite = inp.pos.iter().chain(inp.vel.iter()).all(|x| x.is_finite())
        && inp.anchor.iter().all(|x| x.is_finite());
    if all.is_empty() || !own_finite {
        return none;
    }

    // A target is claimed away when some claim that beats ours names it: the claims are
    // judged once, not once per target.
    lost.clear();
    lost.extend(
        inp.claims
            .iter()
            .filter(|c| outclaims(inp.id, inp.strength, c))
            .map(|c| c.target),
    );
    avail.clear();
    avail.extend((0..all.len()).filter(|&j| !lost.contains(&all[j].id)));
    if avail.is_empty() {
        avail.extend(0..all.len());
    }

    // Each distance once: the pool test, the fallback sort and T_i1 all read it. They read
    // it only for the pool, or for every available target when the pool is empty, so the
    // square root is taken only there: a target `surely_beyond` D_env from its square is
    // out of the pool without it (`norm()` is `norm_squared().sqrt()`, the same bits).
    anchor_d.clear();
    anchor_d.extend(all.iter().map(|t| (t.p - inp.anchor).norm_squared()));
    let far = surely_beyond(inp.d_env);
    pool.clear();
    for &j in avail.iter() {
        let sq = anchor_d[j];
        if sq > far {
            continue;
        }
        anchor_d[j] = sq.sqrt();
        if anchor_d[j] <= inp.d_env {
            pool.push(j);
        } else {
            anchor_d[j] = sq;
        }
    }
    // Now a root for every target of the pool, a square for every other.
    if pool.is_empty() {
        for &j in avail.iter() {
            anchor_d[j] = anchor_d[j].sqrt();
        }
    }
    let to_anchor = |j: usize| anchor_d[j];
    if pool.is_empty() {
        first_sorted_into(pool, avail, FALLBACK_NEAREST, |a, b| {
            to_anchor(a)
                .total_cmp(&to_anchor(b))
                .then(all[a].id.cmp(&all[b].id))
        });
    }

    let d_nei = p.D_nei;
    margin.clear();
    margin.resize(all.len(), 0.0);
    density.clear();
    density.resize(all.len(), 0.0);
    for &j in pool.iter() {
        let sums = neighbour_sums(j, all, d_nei);
        margin[j] = margin_from(j, all, &inp.pos, &sums);
        density[j] = density_from(j, all, &sums);
    }
    let picks = [
        arg_best(pool, all, |j| -to_anchor(j)),
        arg_best(pool, all, |j| margin[j]),
        arg_best(pool, all, |j| density[j]),
    ];

    // (29): J_d normalises each distance by the mean over the three candidates T_i.
    let dist = |j: usize| (inp.pos - all[j].p).norm();
    let chosen = picks.iter().flatten();
    let mean_d = chosen.clone().map(|&j| dist(j)).sum::<f64>() / chosen.count().max(1) as f64;
    let cost = |j: usize| {
        let j_d = if mean_d > 0.0 && mean_d.is_finite() {
            dist(j) / mean_d
        } else {
            1.0
        };
        j_d * orientation(&inp.pos, &inp.vel, &all[j].p)
    };

    let mut out = none;
    let mut best: Option<(usize, f64)> = None;
    for (slot, pick) in picks.iter().enumerate() {
        if let Some(j) = *pick {
            let c = cost(j);
            out.candidates[slot] = Some(all[j].id);
            out.costs[slot] = c;
            if best.is_none_or(|(_, bc)| c < bc) {
                best = Some((j, c));
            }
        }
    }

    let kept = inp.current.and_then(|cur| {
        let j = avail.iter().copied().find(|&j| all[j].id == cur)?;
        // `cost` depends on j alone: a candidate's is already known.
        let c_cur = match picks.iter().position(|&p| p == Some(j)) {
            Some(slot) => out.costs[slot],
            None => cost(j),
        };
        match best {
            Some((_, bc)) if bc < (1.0 - SWITCH_MARGIN) * c_cur => None,
            _ => Some(all[j].id),
        }
    });
    out.target = kept.or(best.map(|(j, _)| all[j].id));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_sorted_is_the_head_of_a_stable_sort() {
        // Keys with many ties (equal keys must keep their order in `items`), NaN and signed
        // zeros (`total_cmp` orders them), over every k up to past the length.
        let keys = [
            3.0,
            -0.0,
            1.0,
            f64::NAN,
            0.0,
            1.0,
            -2.0,
            1.0,
            f64::INFINITY,
            0.0,
            3.0,
            -2.0,
        ];
        let cmp = |a: usize, b: usize| keys[a].total_cmp(&keys[b]);
        let mut out = vec![7, 7];
        for rot in 0..keys.len() {
            let mut items: Vec<usize> = (0..keys.len()).collect();
            items.rotate_left(rot);
            items.truncate(keys.len() - rot % 3);
            for k in 0..=items.len() + 1 {
                let mut want = items.clone();
                want.sort_by(|&a, &b| cmp(a, b));
                want.truncate(k);
                first_sorted_into(&mut out, &items, k, cmp);
                assert_eq!(out, want, "rot {rot}, k {k}");
            }
        }
    }

    fn tg(id: u32, x: f64, y: f64) -> Tg {
        Tg {
            id,
            p: Vec3::new(x, y, 0.0),
        }
    }

    #[test]
    fn isolated_and_surrounded_targets() {
        let all = [tg(0, 0.0, 0.0), tg(1, 5000.0, 0.0)];
        let uav = Vec3::new(-1000.0, 0.0, 0.0);
        assert_eq!(margin_score(1, &all, &uav, 1600.0), 1.0);
        assert_eq!(density_score(1, &all, 1600.0), 0.0);
        // Evenly surrounded: no outward direction.
        let ring = [
            tg(0, 0.0, 0.0),
            tg(1, 100.0, 0.0),
            tg(2, -100.0, 0.0),
            tg(3, 0.0, 100.0),
            tg(4, 0.0, -100.0),
        ];
        assert_eq!(margin_score(0, &ring, &uav, 1600.0), 0.0);
        assert_eq!(density_score(0, &ring, 1600.0), 0.0);
    }

    #[test]
    fn density_denominator_prefers_crowded_neighbourhoods() {
        // Same offset from the neighbour mean (100 m), 1 vs 3 neighbours.
        let a = [tg(0, 0.0, 0.0), tg(1, 100.0, 0.0)];
        let b = [
            tg(0, 0.0, 0.0),
            tg(1, 100.0, 10.0),
            tg(2, 100.0, -10.0),
            tg(3, 100.0, 0.0),
        ];
        let sa = density_score(0, &a, 1600.0);
        let sb = density_score(0, &b, 1600.0);
        assert!((sa - 100.0 / (1.0 + (-1.0f64).exp())).abs() < 1e-9);
        assert!((sb - 100.0 / (1.0 + (-3.0f64).exp())).abs() < 1e-9);
        assert!(sb > sa);
    }

    #[test]
    fn beyond_the_bound_the_root_is_beyond_the_radius() {
        let radii = [0.0, -0.0, 1e-300, 5e-324, 1.0, 1600.0, 1e154, 1e300, -3.0];
        for d in radii {
            let far = surely_beyond(d);
            // The squares just above the bound, and just below it.
            let mut sq = far;
            for _ in 0..64 {
                sq = sq.next_up();
                assert!(sq.sqrt() > d, "d = {d}, sq = {sq}");
            }
        }
        // Nothing is ever beyond these bounds.
        assert_eq!(surely_beyond(f64::INFINITY), f64::INFINITY);
        assert!(surely_beyond(f64::NAN).is_nan());
    }

    proptest::proptest! {
        /// Skipping the root beyond the bound never skips a neighbour.
        #[test]
        fn the_bound_never_skips_a_neighbour(d in 0.0f64..1e6, sq in 0.0f64..1e13) {
            if sq > surely_beyond(d) {
                proptest::prop_assert!(sq.sqrt() > d);
            }
        }

        /// Near the radius, where the rounding matters: every square whose root is within
        /// stays under the bound.
        #[test]
        fn the_bound_is_above_every_square_within(d in 1.0f64..1e6, steps in 0u32..2000) {
            let mut x = d;
            for _ in 0..steps {
                x = x.next_down();
            }
            let sq = x * x;
            proptest::prop_assert!(sq.sqrt() > d || sq <= surely_beyond(d));
        }
    }

    #[test]
    fn claims_tie_break_on_lower_id() {
        let c = [Claim {
            sender: 2,
            target: 7,
            strength: 1.0,
        }];
        assert!(claimed_away(5, 1.0, 7, &c));
        assert!(!claimed_away(1, 1.0, 7, &c));
        assert!(claimed_away(1, 0.5, 7, &c));
        assert!(!claimed_away(5, 2.0, 7, &c));
        assert!(!claimed_away(5, 0.5, 8, &c));
        let nan = [Claim {
            sender: 2,
            target: 7,
            strength: f64::NAN,
        }];
        assert!(!claimed_away(5, 0.0, 7, &nan));
        // Own claims are not peers' claims.
        assert!(!claimed_away(2, 0.0, 7, &c));
    }
}
