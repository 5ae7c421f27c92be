//! CBBA and its re-planning rounds (`allocation::replan`), exercised over message exchanges
//! on graphs built here (each agent hears exactly its neighbours' tables from the previous
//! round).

use hawk_agent::allocation::cbba::Cbba;
use hawk_agent::allocation::replan::{Allocator, T_LOSS_DEFAULT};
use hawk_agent::allocation::sphere::{anchor_points, anchor_score, task_sphere, EMPTY_ANCHOR_EPS};
use hawk_model::msg::CbbaTables;
use hawk_model::{Params, Vec3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

type Adjacency = Vec<Vec<usize>>;

fn full(n: usize) -> Adjacency {
    (0..n)
        .map(|i| (0..n).filter(|&j| j != i).collect())
        .collect()
}

fn line(n: usize) -> Adjacency {
    (0..n)
        .map(|i| {
            let mut v = Vec::new();
            if i > 0 {
                v.push(i - 1);
            }
            if i + 1 < n {
                v.push(i + 1);
            }
            v
        })
        .collect()
}

fn ring(n: usize) -> Adjacency {
    if n < 3 {
        return line(n);
    }
    (0..n).map(|i| vec![(i + n - 1) % n, (i + 1) % n]).collect()
}

fn none(n: usize) -> Adjacency {
    vec![Vec::new(); n]
}

/// Random geometric graph in the unit square, redrawn until connected.
fn geometric(n: usize, radius: f64, rng: &mut ChaCha8Rng) -> Adjacency {
    loop {
        let pts: Vec<(f64, f64)> = (0..n).map(|_| (rng.random(), rng.random())).collect();
        let adj: Adjacency = (0..n)
            .map(|i| {
                (0..n)
                    .filter(|&j| {
                        j != i && {
                            let (dx, dy) = (pts[i].0 - pts[j].0, pts[i].1 - pts[j].1);
                            (dx * dx + dy * dy).sqrt() <= radius
                        }
                    })
                    .collect()
            })
            .collect();
        if diameter(&adj).is_some() {
            return adj;
        }
    }
}

/// Graph diameter (hops), None when disconnected.
fn diameter(adj: &Adjacency) -> Option<usize> {
    let n = adj.len();
    let mut d = 0;
    for s in 0..n {
        let mut dist = vec![usize::MAX; n];
        dist[s] = 0;
        let mut queue = std::collections::VecDeque::from([s]);
        while let Some(u) = queue.pop_front() {
            for &v in &adj[u] {
                if dist[v] == usize::MAX {
                    dist[v] = dist[u] + 1;
                    queue.push_back(v);
                }
            }
        }
        let far = *dist.iter().max()?;
        if far == usize::MAX {
            return None;
        }
        d = d.max(far);
    }
    Some(d)
}

/// Sequential greedy assignment: repeatedly take the globally best (agent, task) pair among
/// unassigned agents and tasks (ties: lower agent, then lower task — CBBA's order).
fn sequential_greedy(scores: &[Vec<f64>], n_tasks: usize) -> Vec<Option<usize>> {
    let n = scores.len();
    let mut agent_task = vec![None; n];
    let mut task_taken = vec![false; n_tasks];
    loop {
        let mut best: Option<(usize, usize, f64)> = None;
        for (a, row) in scores.iter().enumerate() {
            if agent_task[a].is_some() {
                continue;
            }
            for (j, &c) in row.iter().enumerate() {
                if !task_taken[j] && c > 0.0 && best.is_none_or(|(_, _, b)| c > b) {
                    best = Some((a, j, c));
                }
            }
        }
        match best {
            Some((a, j, _)) => {
                agent_task[a] = Some(j);
                task_taken[j] = true;
            }
            None => return agent_task,
        }
    }
}

/// `rounds` synchronous CBBA rounds (bundle, broadcast, consensus), then a last bundle build.
fn run_cbba(scores: &[Vec<f64>], n_tasks: usize, adj: &Adjacency, rounds: usize) -> Vec<Cbba> {
    let n = scores.len();
    let mut agents: Vec<Cbba> = (0..n).map(|i| Cbba::new(i as u32, n, n_tasks)).collect();
    for r in 0..rounds {
        for (a, s) in agents.iter_mut().zip(scores) {
            a.build_bundle(s);
        }
        let tabs: Vec<CbbaTables> = agents.iter().map(Cbba::tables).collect();
        for (i, a) in agents.iter_mut().enumerate() {
            let msgs: Vec<(u32, &CbbaTables)> =
                adj[i].iter().map(|&k| (k as u32, &tabs[k])).collect();
            a.consensus((r + 1) as f64, &msgs);
        }
    }
    for (a, s) in agents.iter_mut().zip(scores) {
        a.build_bundle(s);
    }
    agents
}

fn assert_agreed(agents: &[Cbba]) {
    let tabs: Vec<CbbaTables> = agents.iter().map(Cbba::tables).collect();
    let refs: Vec<&CbbaTables> = tabs.iter().collect();
    for (i, a) in agents.iter().enumerate() {
        assert!(a.conflict_free_with(&refs), "agent {i} disagrees: {tabs:?}");
        if let Some(j) = a.assigned() {
            assert_eq!(tabs[0].winners[j], i as i32);
        }
    }
    let mut held: Vec<usize> = agents.iter().filter_map(Cbba::assigned).collect();
    let n_held = held.len();
    held.sort_unstable();
    held.dedup();
    assert_eq!(held.len(), n_held, "two agents hold one task");
}

fn random_scores(rng: &mut ChaCha8Rng, n: usize, m: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|_| (0..m).map(|_| rng.random_range(0.01..10.0)).collect())
        .collect()
}

proptest! {
    #[test]
    fn fully_connected_equals_sequential_greedy(
        n in 1usize..8,
        m in 1usize..8,
        seed in any::<u64>(),
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let scores = random_scores(&mut rng, n, m);
        // Fully connected: diameter 1, so N_tasks rounds suffice.
        let agents = run_cbba(&scores, m, &full(n), m);
        assert_agreed(&agents);
        let got: Vec<Option<usize>> = agents.iter().map(Cbba::assigned).collect();
        prop_assert_eq!(got, sequential_greedy(&scores, m));
    }
}

#[test]
fn sparse_graphs_agree_within_tasks_times_diameter() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for case in 0..60 {
        let n = 2 + case % 8;
        let adj = match case % 3 {
            0 => ring(n),
            1 => line(n),
            _ => geometric(n, 0.45, &mut rng),
        };
        let d = diameter(&adj).unwrap();
        let scores = random_scores(&mut rng, n, n);
        let agents = run_cbba(&scores, n, &adj, n * d);
        assert_agreed(&agents);
        let got: Vec<Option<usize>> = agents.iter().map(Cbba::assigned).collect();
        assert_eq!(
            got,
            sequential_greedy(&scores, n),
            "case {case} adj {adj:?}"
        );
        assert!(got.iter().all(Option::is_some));
    }
}

#[test]
fn no_links_everyone_picks_and_conflict_is_visible() {
    // Everyone prefers task 0.
    let n = 4;
    let scores: Vec<Vec<f64>> = (0..n)
        .map(|i| vec![5.0 + i as f64, 1.0, 1.0, 1.0])
        .collect();
    let agents = run_cbba(&scores, n, &none(n), 10);
    let tabs: Vec<CbbaTables> = agents.iter().map(Cbba::tables).collect();
    for (i, a) in agents.iter().enumerate() {
        assert_eq!(a.assigned(), Some(0));
        assert_eq!(a.winning_bid(), scores[i][0]);
        let others: Vec<&CbbaTables> = tabs
            .iter()
            .enumerate()
            .filter(|&(k, _)| k != i)
            .map(|(_, t)| t)
            .collect();
        assert!(!a.conflict_free_with(&others));
    }
}

// ---------- sphere ----------

fn target_disc(rng: &mut ChaCha8Rng, n: usize, center: Vec3, radius: f64) -> Vec<Vec3> {
    (0..n)
        .map(|_| {
            let r = radius * rng.random::<f64>().sqrt();
            let a = rng.random_range(0.0..std::f64::consts::TAU);
            center + Vec3::new(r * a.cos(), r * a.sin(), rng.random_range(-200.0..200.0))
        })
        .collect()
}

#[test]
fn anchors_identical_across_agents_and_on_sphere() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let targets = target_disc(&mut rng, 16, Vec3::new(0.0, 0.0, -1000.0), 1500.0);
    let mut shuffled = targets.clone();
    shuffled.reverse();
    shuffled.swap(0, 5);
    let p = Params::default();
    let s1 = task_sphere(&targets, p.D_bound).unwrap();
    let s2 = task_sphere(&shuffled, p.D_bound).unwrap();
    assert_eq!(s1, s2);
    let a1 = anchor_points(&s1, 6);
    let a2 = anchor_points(&s2, 6);
    assert_eq!(a1, a2);
    for a in &a1 {
        assert!(((a - s1.center).norm() - s1.d_task).abs() < 1e-6);
    }
    // The same through two allocators of different agents.
    let mut x = Allocator::new(0, 6);
    let mut y = Allocator::new(5, 6);
    let sx = x.step(0.0, &Vec3::new(20_000.0, 0.0, -2000.0), &targets, &[], &p);
    let sy = y.step(0.0, &Vec3::new(-20_000.0, 0.0, -2000.0), &shuffled, &[], &p);
    assert_eq!(sx.sphere, sy.sphere);
    assert_eq!(sx.anchor_pos.unwrap(), a1[sx.anchor.unwrap()]);
    assert_eq!(sy.anchor_pos.unwrap(), a1[sy.anchor.unwrap()]);
}

// ---------- replan ----------

/// Agents on a radio graph: each step every live agent hears the tables its live neighbours
/// broadcast on the previous step.
struct Swarm {
    allocs: Vec<Allocator>,
    pos: Vec<Vec3>,
    vel: Vec<Vec3>,
    alive: Vec<bool>,
    adj: Adjacency,
    last: Vec<Option<CbbaTables>>,
    p: Params,
}

impl Swarm {
    fn new(pos: Vec<Vec3>, vel: Vec<Vec3>, adj: Adjacency) -> Swarm {
        let n = pos.len();
        Swarm {
            allocs: (0..n).map(|i| Allocator::new(i as u32, n)).collect(),
            pos,
            vel,
            alive: vec![true; n],
            adj,
            last: vec![None; n],
            p: Params::default(),
        }
    }

    fn step(&mut self, t: f64, dt: f64, targets: &[Vec3]) -> Vec<Option<(Option<usize>, bool)>> {
        let n = self.allocs.len();
        let mut out = vec![None; n];
        let mut next = vec![None; n];
        for i in 0..n {
            if !self.alive[i] {
                continue;
            }
            let inbox: Vec<(u32, &CbbaTables)> = self.adj[i]
                .iter()
                .filter_map(|&k| self.last[k].as_ref().map(|t| (k as u32, t)))
                .collect();
            let s = self.allocs[i].step(t, &self.pos[i], targets, &inbox, &self.p);
            out[i] = Some((s.anchor, s.converged));
            next[i] = Some(self.allocs[i].tables());
        }
        for i in 0..n {
            self.pos[i] += self.vel[i] * dt;
        }
        self.last = next;
        out
    }
}

/// Six UAVs on an arc ~20 km from a 16-target disc, heading for it at 300 m/s.
fn paper_like(seed: u64) -> (Vec<Vec3>, Vec<Vec3>, Vec<Vec3>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let c = Vec3::new(0.0, 0.0, -1000.0);
    let targets = target_disc(&mut rng, 16, c, 1500.0);
    let mut pos = Vec::new();
    let mut vel = Vec::new();
    for i in 0..6 {
        let b = (i as f64 * 15.0_f64).to_radians();
        let r = rng.random_range(18_000.0..24_000.0);
        let p = Vec3::new(r * b.cos(), r * b.sin(), -rng.random_range(1500.0..3500.0));
        vel.push((c - p).normalize() * 300.0);
        pos.push(p);
    }
    (targets, pos, vel)
}

fn check_distinct(out: &[Option<(Option<usize>, bool)>]) {
    let mut a: Vec<usize> = out.iter().flatten().filter_map(|o| o.0).collect();
    let n = a.len();
    a.sort_unstable();
    a.dedup();
    assert_eq!(a.len(), n, "shared anchor: {out:?}");
}

#[test]
fn static_geometry_converges_then_holds() {
    let (targets, pos, _) = paper_like(1);
    let n = pos.len();
    let mut swarm = Swarm::new(pos, vec![Vec3::zeros(); n], line(n));
    let dt = 0.01;
    let mut first: Option<(usize, Vec<Option<usize>>)> = None;
    for k in 0..1000 {
        let out = swarm.step(k as f64 * dt, dt, &targets);
        let all_conv = out.iter().all(|o| o.unwrap().1);
        let anchors: Vec<Option<usize>> = out.iter().map(|o| o.unwrap().0).collect();
        match &first {
            None if all_conv => first = Some((k, anchors)),
            None => {}
            Some((_, held)) => {
                assert_eq!(&anchors, held, "anchor changed at step {k}");
                assert!(all_conv, "lost convergence at step {k}");
            }
        }
    }
    let (k, held) = first.expect("never converged");
    assert!(k < 200, "converged only at step {k}");
    assert!(held.iter().all(Option::is_some));
    let mut h: Vec<usize> = held.iter().flatten().copied().collect();
    h.sort_unstable();
    h.dedup();
    assert_eq!(h.len(), n);
    let g = swarm.allocs[0].generation();
    assert!(swarm.allocs.iter().all(|a| a.generation() == g));
}

#[test]
fn moving_targets_do_not_cause_chattering() {
    let (mut targets, pos, vel) = paper_like(2);
    let n = pos.len();
    let (s, c) = (-45f64).to_radians().sin_cos();
    let tv = Vec3::new(10.0 * c, 10.0 * s, 0.0);
    let mut swarm = Swarm::new(pos, vel, full(n));
    let dt = 0.01;
    let mut prev: Vec<Option<usize>> = vec![None; n];
    let mut changes = vec![Vec::new(); n];
    let mut settled = false;
    let mut reopens_at_settle = 0;
    for k in 0..6000 {
        // 60 s
        let t = k as f64 * dt;
        let out = swarm.step(t, dt, &targets);
        let all_conv = out.iter().all(|o| o.unwrap().1);
        if all_conv {
            check_distinct(&out);
        }
        for i in 0..n {
            let a = out[i].unwrap().0;
            if settled && a != prev[i] {
                changes[i].push(t);
            }
            prev[i] = a;
        }
        if !settled && all_conv {
            settled = true;
            reopens_at_settle = swarm.allocs[0].reopens();
        }
        for tg in targets.iter_mut() {
            *tg += tv * dt;
        }
    }
    assert!(settled);
    // 60 s at 10 m/s translates the sphere 600 m. The anchors ride with it, so a translating
    // group is no material change: no re-plan, no anchor change after settling.
    let replans = swarm.allocs[0].reopens() - reopens_at_settle;
    assert_eq!(replans, 0, "re-planned {replans} times");
    for (i, c) in changes.iter().enumerate() {
        assert!(c.is_empty(), "agent {i} changed anchor at {c:?}");
    }
    assert!(prev.iter().all(Option::is_some));
}

#[test]
fn lost_peer_triggers_reopen_and_survivors_reconverge() {
    let (targets, pos, _) = paper_like(3);
    let n = pos.len();
    let mut swarm = Swarm::new(pos, vec![Vec3::zeros(); n], ring(n));
    let dt = 0.01;
    let mut k = 0;
    while k < 300 {
        swarm.step(k as f64 * dt, dt, &targets);
        k += 1;
    }
    let g0 = swarm.allocs[0].generation();
    assert!(swarm.allocs.iter().all(|a| a.generation() == g0));
    let dead = 2;
    assert!(swarm.allocs[dead].cbba().assigned().is_some());
    swarm.alive[dead] = false;
    swarm.last[dead] = None;
    let t_dead = k as f64 * dt;
    let mut reopened_at = None;
    let mut last = Vec::new();
    while k < 300 + 400 {
        let t = k as f64 * dt;
        last = swarm.step(t, dt, &targets);
        if reopened_at.is_none() && swarm.allocs[0].generation() > g0 {
            reopened_at = Some(t);
        }
        k += 1;
    }
    let tr = reopened_at.expect("no re-open after a peer was lost");
    assert!(tr - t_dead >= T_LOSS_DEFAULT - 0.05 && tr - t_dead <= T_LOSS_DEFAULT + 0.2);
    let survivors: Vec<usize> = (0..n).filter(|&i| i != dead).collect();
    let g = swarm.allocs[survivors[0]].generation();
    for &i in &survivors {
        assert_eq!(swarm.allocs[i].generation(), g);
        let o = last[i].unwrap();
        assert!(o.1, "agent {i} not converged");
        assert!(o.0.is_some());
        // The dead agent's claim is gone from every survivor's tables.
        assert!(swarm.allocs[i]
            .tables()
            .winners
            .iter()
            .all(|&w| w != dead as i32));
    }
    check_distinct(&last);
}

#[test]
fn newer_generation_resets_and_older_is_ignored() {
    let (targets, pos, _) = paper_like(4);
    let p = Params::default();
    let mut a = Allocator::new(0, 3);
    a.step(0.0, &pos[0], &targets, &[], &p);
    let g = a.generation();
    // A newer-generation table claiming every anchor for agent 1 with a huge bid.
    let newer = CbbaTables {
        generation: g + 3,
        winners: vec![1, 1, 1],
        bids: vec![1e9; 3],
        stamps: vec![0.0, 0.5, 0.0],
    };
    let s = a.step(1.0, &pos[0], &targets, &[(1, &newer)], &p);
    assert_eq!(a.generation(), g + 3);
    assert_eq!(
        s.anchor, None,
        "agent 1 outbids everything in the new generation"
    );
    // An older-generation table is ignored, however strong.
    let older = CbbaTables {
        generation: g,
        winners: vec![2, 2, 2],
        bids: vec![1e12; 3],
        stamps: vec![0.0, 0.0, 1.5],
    };
    a.step(1.5, &pos[0], &targets, &[(2, &older)], &p);
    assert_eq!(a.generation(), g + 3);
    assert!(a.tables().winners.iter().all(|&w| w != 2));
}

#[test]
fn every_agent_gets_an_anchor_when_most_anchors_are_empty() {
    // A tight target cluster far below the sphere's anchors: with N = 8 anchors on a sphere of
    // radius D_env + D_bound, only anchors within D_env of a target score |N_em| > 0.
    let p = Params::default();
    let targets: Vec<Vec3> = (0..3)
        .map(|i| Vec3::new(i as f64 * 10.0, 0.0, -1000.0))
        .collect();
    let s = task_sphere(&targets, p.D_bound).unwrap();
    let anchors = anchor_points(&s, 8);
    let empty = anchors
        .iter()
        .filter(|a| targets.iter().all(|t| (*t - *a).norm() > s.d_env))
        .count();
    assert!(empty >= 7, "test geometry: only {empty} empty anchors");
    for a in &anchors {
        let b = anchor_score(
            &Vec3::new(9000.0, 0.0, -3000.0),
            a,
            &targets,
            s.d_env,
            p.K_bid,
        );
        assert!(b >= p.K_bid * EMPTY_ANCHOR_EPS / 20_000.0);
    }
    let pos: Vec<Vec3> = (0..8)
        .map(|i| {
            let b = (i as f64 * 45.0_f64).to_radians();
            Vec3::new(20_000.0 * b.cos(), 20_000.0 * b.sin(), -2000.0)
        })
        .collect();
    let mut swarm = Swarm::new(pos, vec![Vec3::zeros(); 8], full(8));
    let mut out = Vec::new();
    for k in 0..100 {
        out = swarm.step(k as f64 * 0.01, 0.01, &targets);
    }
    assert!(out.iter().all(|o| o.unwrap().0.is_some()), "{out:?}");
    check_distinct(&out);
}

#[test]
fn set_agents_reopens_with_fewer_anchors() {
    let (targets, pos, _) = paper_like(5);
    let n = pos.len();
    let mut swarm = Swarm::new(pos, vec![Vec3::zeros(); n], full(n));
    for k in 0..50 {
        swarm.step(k as f64 * 0.01, 0.01, &targets);
    }
    let g = swarm.allocs[0].generation();
    swarm.allocs[0].set_agents(&[0, 1, 2, 3]);
    let mut out = Vec::new();
    for k in 50..150 {
        out = swarm.step(k as f64 * 0.01, 0.01, &targets);
    }
    for a in &swarm.allocs {
        assert!(a.generation() > g);
        assert_eq!(a.tables().winners.len(), 4);
    }
    assert_eq!(out.iter().filter(|o| o.unwrap().0.is_some()).count(), 4);
    check_distinct(&out);
}
