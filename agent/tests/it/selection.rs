//! Target selection (24)–(31): each hawk criterion on a cloud whose pick is known, the
//! evaluation J, claims, hysteresis and the fallbacks.

use hawk_agent::allocation::selection::{select_target, Claim, Selection, SelectionInput};
use hawk_model::msg::Track;
use hawk_model::{Params, Vec3};
use proptest::prelude::*;

fn tr(id: u32, x: f64, y: f64) -> Track {
    Track {
        id,
        pos: [x, y, -1000.0],
        vel: [7.07, -7.07, 0.0],
    }
}

fn at(x: f64, y: f64) -> Vec3 {
    Vec3::new(x, y, -1000.0)
}

fn input<'a>(
    targets: &'a [Track],
    claims: &'a [Claim],
    pos: Vec3,
    vel: Vec3,
    anchor: Vec3,
) -> SelectionInput<'a> {
    SelectionInput {
        id: 0,
        pos,
        vel,
        anchor,
        targets,
        d_env: 5000.0,
        claims,
        strength: 1.0,
        current: None,
    }
}

fn sel(inp: &SelectionInput) -> Selection {
    select_target(inp, &Params::default())
}

#[test]
fn proximity_picks_the_target_nearest_the_anchor() {
    let t = [tr(9, 500.0, 0.0), tr(2, 0.0, 300.0), tr(5, -60.0, 80.0)];
    let s = sel(&input(
        &t,
        &[],
        at(-8000.0, 0.0),
        Vec3::new(300.0, 0.0, 0.0),
        at(0.0, 0.0),
    ));
    assert_eq!(s.candidates[0], Some(5));
}

#[test]
fn margin_picks_the_target_whose_outward_direction_is_along_the_los() {
    // UAV far out on −x looking along +x: id 2 is the rim target whose neighbours all lie
    // behind it (outward ≈ +x); id 3 sits on the flank (outward +y ⊥ LOS), id 0 faces the UAV.
    let t = [
        tr(0, 0.0, 0.0),
        tr(1, 200.0, 0.0),
        tr(2, 400.0, 0.0),
        tr(3, 200.0, 200.0),
    ];
    let s = sel(&input(
        &t,
        &[],
        at(-10_000.0, 0.0),
        Vec3::new(300.0, 0.0, 0.0),
        at(0.0, 0.0),
    ));
    assert_eq!(s.candidates[1], Some(2));
    assert_eq!(
        s.candidates[0],
        Some(0),
        "proximity differs from margin here"
    );
}

#[test]
fn density_picks_the_edge_of_the_crowd_facing_the_blank_area() {
    // Four targets in a 100 m square and one 800 m out: every target neighbours all the others
    // (D_nei = 1600 m), so the denominators are equal and the one farthest from the mean of its
    // neighbours — id 14 — has the largest blank area.
    let t = [
        tr(10, 0.0, 0.0),
        tr(11, 100.0, 0.0),
        tr(12, 0.0, 100.0),
        tr(13, 100.0, 100.0),
        tr(14, 900.0, 0.0),
    ];
    let s = sel(&input(
        &t,
        &[],
        at(450.0, -6000.0),
        Vec3::new(0.0, 300.0, 0.0),
        at(450.0, 0.0),
    ));
    assert_eq!(s.candidates[2], Some(14));
    assert_eq!(s.candidates[0], Some(11));
}

/// (29)–(31) recomputed from the definitions.
fn expected_costs(s: &Selection, t: &[Track], pos: Vec3, vel: Vec3) -> [f64; 3] {
    let p = |id: u32| {
        let tr = t.iter().find(|x| x.id == id).unwrap();
        Vec3::new(tr.pos[0], tr.pos[1], tr.pos[2])
    };
    let d: Vec<f64> = s
        .candidates
        .iter()
        .map(|c| (p(c.unwrap()) - pos).norm())
        .collect();
    let mean = d.iter().sum::<f64>() / 3.0;
    let mut out = [0.0; 3];
    for k in 0..3 {
        let los = p(s.candidates[k].unwrap()) - pos;
        let cos = los.dot(&vel) / (los.norm() * vel.norm());
        out[k] = d[k] / mean * (1.0 - cos / std::f64::consts::PI);
    }
    out
}

#[test]
fn evaluation_takes_the_minimum_cost() {
    // B (id 0) is the nearest to the anchor but behind the UAV's velocity; A (id 1) is ahead
    // (and the margin pick). J must prefer A.
    let t = [tr(0, -500.0, 0.0), tr(1, 800.0, 0.0)];
    let (pos, vel) = (at(0.0, -2000.0), Vec3::new(300.0, 0.0, 0.0));
    let s = sel(&input(&t, &[], pos, vel, at(0.0, 0.0)));
    assert_eq!(s.candidates[0], Some(0));
    assert_eq!(s.candidates[1], Some(1));
    let exp = expected_costs(&s, &t, pos, vel);
    for k in 0..3 {
        assert!(
            (s.costs[k] - exp[k]).abs() < 1e-12,
            "{:?} vs {exp:?}",
            s.costs
        );
    }
    let k_min = (0..3)
        .min_by(|&a, &b| s.costs[a].total_cmp(&s.costs[b]))
        .unwrap();
    assert_eq!(s.target, s.candidates[k_min]);
    assert_eq!(s.target, Some(1));
}

#[test]
fn claimed_targets_are_avoided_only_by_weaker_agents() {
    let t = [tr(9, 500.0, 0.0), tr(2, 0.0, 300.0), tr(5, -60.0, 80.0)];
    let (pos, vel, anchor) = (at(-8000.0, 0.0), Vec3::new(300.0, 0.0, 0.0), at(0.0, 0.0));
    let strong = [Claim {
        sender: 3,
        target: 5,
        strength: 2.0,
    }];
    let s = sel(&input(&t, &strong, pos, vel, anchor));
    assert!(s.candidates.iter().all(|c| *c != Some(5)));
    assert_ne!(s.target, Some(5));
    assert_eq!(s.candidates[0], Some(2), "next nearest the anchor");

    let weak = [Claim {
        sender: 3,
        target: 5,
        strength: 0.5,
    }];
    assert_eq!(
        sel(&input(&t, &weak, pos, vel, anchor)).candidates[0],
        Some(5)
    );
}

#[test]
fn two_agents_with_identical_inputs_end_on_distinct_targets() {
    let t = [
        tr(0, 0.0, 0.0),
        tr(1, 300.0, 100.0),
        tr(2, -200.0, 400.0),
        tr(3, 600.0, -300.0),
        tr(4, 100.0, -500.0),
    ];
    let (pos, vel, anchor) = (
        at(-9000.0, 1000.0),
        Vec3::new(290.0, -30.0, 0.0),
        at(-800.0, 0.0),
    );
    for (s0, s1) in [(2.0, 1.0), (1.0, 1.0), (0.5, 3.0)] {
        let strengths = [s0, s1];
        let mut current = [None, None];
        let mut claims: [Vec<Claim>; 2] = [vec![], vec![]];
        for _round in 0..4 {
            let picks: Vec<Option<u32>> = (0..2)
                .map(|i| {
                    let mut inp = input(&t, &claims[i], pos, vel, anchor);
                    inp.id = i as u32;
                    inp.strength = strengths[i];
                    inp.current = current[i];
                    sel(&inp).target
                })
                .collect();
            for i in 0..2 {
                current[i] = picks[i];
                claims[1 - i] = vec![Claim {
                    sender: i as u32,
                    target: picks[i].unwrap(),
                    strength: strengths[i],
                }];
            }
        }
        assert!(current[0].is_some() && current[1].is_some());
        assert_ne!(current[0], current[1], "strengths {strengths:?}");
        // The stronger (tie: lower id) agent keeps the target both wanted first.
        let first = sel(&input(&t, &[], pos, vel, anchor)).target;
        let winner = if s1 > s0 { 1 } else { 0 };
        assert_eq!(current[winner], first);
    }
}

#[test]
fn duplicates_are_allowed_when_every_target_is_claimed() {
    let t = [tr(4, 100.0, 0.0)];
    let claims = [Claim {
        sender: 1,
        target: 4,
        strength: 9.0,
    }];
    let s = sel(&input(
        &t,
        &claims,
        at(-5000.0, 0.0),
        Vec3::new(300.0, 0.0, 0.0),
        at(0.0, 0.0),
    ));
    assert_eq!(s.target, Some(4));
}

#[test]
fn hysteresis_keeps_a_nearly_as_good_target_and_drops_a_clearly_worse_one() {
    let t = [tr(1, 1000.0, 0.0), tr(2, 1100.0, 0.0), tr(3, 3000.0, 0.0)];
    let (pos, vel, anchor) = (at(0.0, 0.0), Vec3::new(300.0, 0.0, 0.0), at(1000.0, 0.0));
    let mut inp = input(&t, &[], pos, vel, anchor);
    inp.d_env = 500.0;
    assert_eq!(sel(&inp).target, Some(1));
    inp.current = Some(2);
    assert_eq!(sel(&inp).target, Some(2), "10 % worse: kept");
    inp.current = Some(3);
    assert_eq!(sel(&inp).target, Some(1), "3× worse: switched");
    inp.current = Some(77);
    assert_eq!(sel(&inp).target, Some(1), "no longer observed: switched");
    let claims = [Claim {
        sender: 5,
        target: 2,
        strength: 3.0,
    }];
    inp.claims = &claims;
    inp.current = Some(2);
    assert_eq!(sel(&inp).target, Some(1), "claimed away: switched");
}

#[test]
fn empty_candidate_set_falls_back_to_the_nearest_targets() {
    let t = [tr(1, 0.0, 0.0), tr(2, 2000.0, 0.0), tr(3, 4000.0, 0.0)];
    let mut inp = input(
        &t,
        &[],
        at(-9000.0, 0.0),
        Vec3::new(300.0, 0.0, 0.0),
        at(9000.0, 0.0),
    );
    inp.d_env = 0.0;
    let s = sel(&inp);
    assert_eq!(s.candidates[0], Some(3));
    assert!(s.target.is_some());
    inp.targets = &[];
    assert_eq!(sel(&inp).target, None);
}

proptest! {
    #[test]
    fn selection_is_total_and_respects_claims(
        pts in proptest::collection::vec((-3000.0..3000.0f64, -3000.0..3000.0f64), 1..12),
        claimed in proptest::collection::vec((0u32..12, 0.0..3.0f64, 1u32..6), 0..8),
        own in 0.0..3.0f64,
        vx in -300.0..300.0f64,
        d_env in 0.0..4000.0f64,
        current in proptest::option::of(0u32..12),
    ) {
        let t: Vec<Track> = pts.iter().enumerate().map(|(i, (x, y))| tr(i as u32, *x, *y)).collect();
        let claims: Vec<Claim> = claimed
            .iter()
            .map(|&(target, strength, sender)| Claim { sender, target, strength })
            .collect();
        let mut inp = input(&t, &claims, at(-8000.0, 0.0), Vec3::new(vx, 0.0, 0.0), at(0.0, 0.0));
        inp.d_env = d_env;
        inp.strength = own;
        inp.current = current;
        let s = sel(&inp);
        let chosen = s.target.expect("a target whenever one is observed");
        prop_assert!(t.iter().any(|x| x.id == chosen));
        for k in 0..3 {
            prop_assert!(s.candidates[k].is_some());
            prop_assert!(s.costs[k].is_finite() && s.costs[k] > 0.0);
        }
        let lost = |id: u32| claims.iter().any(|c| c.target == id && (c.strength > own || (c.strength == own && c.sender < inp.id)));
        if !t.iter().all(|x| lost(x.id)) {
            prop_assert!(!lost(chosen), "chose a target claimed away");
        }
    }
}
