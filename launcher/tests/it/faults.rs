//! Faults in-process: lossy, bursty and late radio; killed and stalled agents; total loss.

use hawk_engine::pilot::resolve_threats;
use hawk_engine::{run_in_process_with, InProcessOptions, Recorder, RunSpec, Tap};
use hawk_launcher::input::{parse_kill, parse_stall};
use hawk_model::msg::{PeerMessage, Telemetry, WorldRow};
use hawk_model::scenario::Scenario;
use hawk_output::csv::{write_agents_csv, write_world_csv};
use hawk_output::summary::Summary;
use hawk_world::{UavStatus, World, WorldEventKind, LOST_AFTER_MISSED_DEFAULT};
use std::collections::{BTreeMap, BTreeSet};

fn spec(file: &str, sets: &[&str]) -> RunSpec {
    let path = format!("{}/../configs/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let overrides: Vec<(String, String)> = sets
        .iter()
        .map(|s| {
            let (k, v) = s.split_once('=').unwrap();
            (k.to_string(), v.to_string())
        })
        .collect();
    let scenario = Scenario::with_overrides(&text, &path, &overrides).unwrap();
    // Nominal-path threats are placed on the fault-free flight: the same for every fault.
    let scenario = resolve_threats(&scenario, scenario.seed).unwrap();
    RunSpec {
        seed: scenario.seed,
        method: scenario.safety,
        duration: scenario.duration,
        scenario,
    }
}

/// Everything a fault test looks at.
#[derive(Default)]
struct Rec {
    world: Vec<WorldRow>,
    agents: Vec<Telemetry>,
    /// (tick, receiver) → senders of tick − 1.
    on_time: BTreeMap<(u64, u32), Vec<u32>>,
    /// (tick, receiver) → (sender, tick sent) of delayed messages.
    late: BTreeMap<(u64, u32), Vec<(u32, u64)>>,
    /// (tick, receiver) → (sender, tick) of the messages the bus handed over.
    inbox: BTreeMap<(u64, u32), Vec<(u32, u64)>>,
    /// (tick, sender) → (generation, winners).
    sent: BTreeMap<(u64, u32), (u32, Vec<i32>)>,
}

impl Recorder for Rec {
    fn world_rows(&mut self, rows: &[WorldRow]) {
        self.world.extend_from_slice(rows);
    }
    fn agent_row(&mut self, row: &Telemetry) {
        self.agents.push(row.clone());
    }
    fn deliveries(&mut self, tick: u64, receiver: u32, from: &[u32]) {
        self.on_time.insert((tick, receiver), from.to_vec());
    }
    fn late_deliveries(&mut self, tick: u64, receiver: u32, late: &[(u32, u64)]) {
        self.late.insert((tick, receiver), late.to_vec());
    }
}

/// What the in-process agents heard and sent.
#[derive(Default)]
struct Heard {
    inbox: BTreeMap<(u64, u32), Vec<(u32, u64)>>,
    sent: BTreeMap<(u64, u32), (u32, Vec<i32>)>,
}

impl Tap for Heard {
    fn inbox(&mut self, tick: u64, receiver: u32, inbox: &[PeerMessage]) {
        let got = inbox.iter().map(|m| (m.sender, m.tick)).collect();
        self.inbox.insert((tick, receiver), got);
    }
    fn peer_message(&mut self, msg: &PeerMessage) {
        self.sent.insert(
            (msg.tick, msg.sender),
            (msg.cbba.generation, msg.cbba.winners.clone()),
        );
    }
}

fn run(s: &RunSpec) -> (World, Rec) {
    let mut rec = Rec::default();
    let mut heard = Heard::default();
    let opts = InProcessOptions {
        tap: Some(&mut heard),
        ..InProcessOptions::default()
    };
    let (world, _) = run_in_process_with(s, &mut rec, opts).unwrap();
    rec.inbox = heard.inbox;
    rec.sent = heard.sent;
    (world, rec)
}

fn bytes(world: &World, rec: &Rec, s: &RunSpec) -> Vec<u8> {
    let mut out = Vec::new();
    write_agents_csv(&mut out, &rec.agents).unwrap();
    write_world_csv(&mut out, &rec.world).unwrap();
    let summary = summary(world, s);
    out.extend(serde_json::to_vec(&summary).unwrap());
    out
}

fn summary(world: &World, s: &RunSpec) -> Summary {
    // Wall time is the one thing a replay may not reproduce.
    Summary::from_world(
        &s.scenario.name,
        s.seed,
        "in-process",
        s.method.name(),
        world,
        0.0,
    )
}

/// The last tick before the first arrival at which every agent in `ids` decided: the end of
/// the allocation (once UAVs arrive they fall silent and the others re-plan around them).
fn end_of_allocation(world: &World, rec: &Rec, ids: &[u32]) -> u64 {
    let first = world
        .uavs()
        .iter()
        .filter_map(|u| u.arrival_time)
        .fold(f64::INFINITY, f64::min);
    let dt = world.config().dt;
    let last = (first / dt).floor() as u64;
    (0..=last)
        .rev()
        .find(|&k| ids.iter().all(|&i| rec.sent.contains_key(&(k, i))))
        .expect("a tick at which everyone decided")
}

/// At tick `k`, agents `ids` hold `ids.len()` distinct anchors of an `ids.len()`-point sphere,
/// all in one generation with identical winner tables naming exactly them.
fn assert_conflict_free(rec: &Rec, ids: &[u32], k: u64) {
    let n = ids.len();
    let tables: Vec<&(u32, Vec<i32>)> = ids.iter().map(|&i| &rec.sent[&(k, i)]).collect();
    for t in &tables {
        assert_eq!(t, &tables[0], "tick {k}: tables differ: {tables:?}");
    }
    let (_, winners) = tables[0];
    assert_eq!(
        winners.len(),
        n,
        "tick {k}: {n} agents, anchors {winners:?}"
    );
    let named: BTreeSet<i32> = winners.iter().copied().collect();
    let want: BTreeSet<i32> = ids.iter().map(|&i| i as i32).collect();
    assert_eq!(named, want, "tick {k}: winners {winners:?}");
    let anchors: BTreeSet<i32> = rec
        .agents
        .iter()
        .filter(|r| r.tick == k && ids.contains(&r.id))
        .map(|r| r.anchor)
        .collect();
    assert_eq!(anchors.len(), n, "tick {k}: anchors {anchors:?}");
    assert!(anchors.iter().all(|&a| (0..n as i32).contains(&a)));
}

#[test]
fn twenty_percent_iid_loss_replays_byte_for_byte() {
    let s = spec("paper-4.1.toml", &["faults.drop_probability=0.2"]);
    let (w1, r1) = run(&s);
    let (w2, r2) = run(&s);
    assert_eq!(bytes(&w1, &r1, &s), bytes(&w2, &r2, &s));
    let c = w1.counts();
    assert_eq!(
        c.sent,
        c.delivered + c.dropped_range + c.dropped_fault + c.expired + c.in_flight
    );
    let in_range = c.delivered + c.dropped_fault;
    let rate = c.dropped_fault as f64 / in_range as f64;
    assert!((rate - 0.2).abs() < 0.01, "loss rate {rate}: {c:?}");
    // It is a different run from the clean one, and still a successful mission.
    let clean = spec("paper-4.1.toml", &[]);
    let (w0, r0) = run(&clean);
    assert_ne!(bytes(&w0, &r0, &clean), bytes(&w1, &r1, &s));
    assert!(w1.success(), "{:?}", summary(&w1, &s).failure);
}

#[test]
fn gilbert_elliott_run_replays_and_loses_in_bursts() {
    let s = spec(
        "paper-4.1.toml",
        &[
            "faults.gilbert_elliott.p_good_to_bad=0.02",
            "faults.gilbert_elliott.p_bad_to_good=0.2",
            "faults.gilbert_elliott.loss_bad=1.0",
        ],
    );
    let (w1, r1) = run(&s);
    let (w2, r2) = run(&s);
    assert_eq!(bytes(&w1, &r1, &s), bytes(&w2, &r2, &s));
    let c = w1.counts();
    let rate = c.dropped_fault as f64 / (c.delivered + c.dropped_fault) as f64;
    let want = s.scenario.faults.gilbert_elliott.unwrap().stationary_loss();
    assert!(
        (rate - want).abs() < 0.02,
        "loss {rate} vs stationary {want}"
    );
}

#[test]
fn killed_uav_is_detected_and_five_survivors_replan_and_arrive() {
    let dead = 2u32;
    let s = spec(
        "paper-4.1.toml",
        &[&format!("faults.kill=[{{agent = {dead}, at_s = 10.0}}]")],
    );
    let (world, rec) = run(&s);
    let dt = s.scenario.dt;
    // The dead agent never decided again from t = 10 s.
    assert!(rec
        .agents
        .iter()
        .filter(|r| r.id == dead)
        .all(|r| r.t < 10.0 - 1e-9));
    let survivors: Vec<u32> = (0..6).filter(|&i| i != dead).collect();
    for u in world.uavs() {
        let want = if u.id == dead {
            UavStatus::Lost
        } else {
            UavStatus::Arrived
        };
        assert_eq!(u.status, want, "UAV {}", u.id);
    }
    assert!(world.arrival_spread().unwrap() < 1.0);
    assert!(world.shared_targets().is_empty());
    let k = end_of_allocation(&world, &rec, &survivors);
    assert_conflict_free(&rec, &survivors, k);
    // The survivors' re-plan is in a newer generation than the six-agent one.
    assert!(rec.sent[&(k, survivors[0])].0 > rec.sent[&(900, survivors[0])].0);
    assert_eq!(rec.sent[&(900, survivors[0])].1.len(), 6);

    let sum = summary(&world, &s);
    assert_eq!(sum.faults.len(), 1);
    let f = &sum.faults[0];
    assert_eq!((f.kind.as_str(), f.agent, f.at_s), ("kill", dead, 10.0));
    let detected = f.detected_s.unwrap();
    let expect = 10.0 + LOST_AFTER_MISSED_DEFAULT as f64 * dt;
    assert!((detected - expect).abs() < 1e-6, "detected at {detected}");
    assert_eq!(f.readmitted_s, None);
    assert!(!sum.success);
    let why = sum.failure.unwrap();
    assert!(why.contains("UAV 2 lost"), "{why}");
    assert_eq!(sum.uavs[dead as usize].status, "lost");
}

#[test]
fn stalled_uav_is_lost_then_readmitted_and_the_allocation_ends_conflict_free() {
    let s = spec(
        "paper-4.1.toml",
        &["faults.stall=[{agent = 3, from_s = 20.0, duration_s = 2.0}]"],
    );
    let (world, rec) = run(&s);
    let dt = s.scenario.dt;
    // Silent exactly in [20, 22).
    let ticks3: BTreeSet<u64> = rec
        .agents
        .iter()
        .filter(|r| r.id == 3)
        .map(|r| r.tick)
        .collect();
    assert!(!ticks3.contains(&2000) && !ticks3.contains(&2199));
    assert!(ticks3.contains(&1999) && ticks3.contains(&2200));
    let ev = world.events();
    assert_eq!(ev.len(), 2, "{ev:?}");
    assert_eq!((ev[0].agent, ev[0].kind), (3, WorldEventKind::Lost));
    assert!((ev[0].t - (20.0 + LOST_AFTER_MISSED_DEFAULT as f64 * dt)).abs() < 1e-6);
    assert_eq!((ev[1].agent, ev[1].kind), (3, WorldEventKind::Readmitted));
    assert!((ev[1].t - 22.0).abs() < 1e-6);
    // The resumed agent continues from the airframe's true state, not from where it stalled.
    let before = rec
        .agents
        .iter()
        .find(|r| r.id == 3 && r.tick == 1999)
        .unwrap();
    let after = rec
        .agents
        .iter()
        .find(|r| r.id == 3 && r.tick == 2200)
        .unwrap();
    let moved = (0..3)
        .map(|i| (after.pos[i] - before.pos[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(moved > 2.0 * 0.9 * s.scenario.params.V_uav_min, "{moved} m");

    assert!(
        world.success(),
        "{:?}",
        world.uavs().iter().map(|u| u.status).collect::<Vec<_>>()
    );
    let all: Vec<u32> = (0..6).collect();
    let k = end_of_allocation(&world, &rec, &all);
    assert_conflict_free(&rec, &all, k);
    let sum = summary(&world, &s);
    let f = &sum.faults[0];
    assert_eq!(
        (f.kind.as_str(), f.agent, f.duration_s),
        ("stall", 3, Some(2.0))
    );
    assert!(f.detected_s.is_some() && (f.readmitted_s.unwrap() - 22.0).abs() < 1e-6);
}

#[test]
fn total_loss_flies_on_and_says_why_the_mission_failed() {
    let s = spec("paper-4.1.toml", &["faults.drop_probability=1.0"]);
    let (world, rec) = run(&s);
    let c = world.counts();
    assert!(c.sent > 0);
    assert_eq!(c.delivered, 0);
    assert!(rec.inbox.values().all(Vec::is_empty));
    assert!(rec.agents.iter().all(Telemetry::all_finite));
    // Every UAV flies a defined course: a target from the first second on, every tick until
    // it stops.
    for u in world.uavs() {
        let rows: Vec<&Telemetry> = rec.agents.iter().filter(|r| r.id == u.id).collect();
        assert!(rows.windows(2).all(|w| w[1].tick == w[0].tick + 1));
        assert!(rows.iter().filter(|r| r.t >= 1.0).all(|r| r.target >= 0));
        assert_ne!(u.status, UavStatus::Lost);
    }
    let sum = summary(&world, &s);
    assert!(!sum.success);
    let why = sum.failure.unwrap();
    assert!(why.contains("no peer message was delivered"), "{why}");
}

#[test]
fn fixed_delay_arrives_exactly_d_ticks_late() {
    let d = 3u64;
    let s = spec("paper-4.1.toml", &[&format!("faults.delay_ticks={d}")]);
    let (world, rec) = run(&s);
    let c = world.counts();
    assert!(c.delivered > 0);
    assert_eq!(c.delivered, c.delivered_late);
    assert!(rec.on_time.values().all(Vec::is_empty));
    let mut n = 0;
    for (&(k, r), late) in &rec.late {
        for &(sender, sent) in late {
            assert_eq!(sent + 1 + d, k, "{sender} -> {r} sent {sent}, arrived {k}");
            // The bus handed over exactly that message.
            n += 1;
        }
        assert_eq!(&rec.inbox[&(k, r)], late, "tick {k} receiver {r}");
    }
    assert_eq!(n, c.delivered);
    // Nothing sent after the last tick − 1 − d could arrive.
    let last = rec.late.keys().map(|&(k, _)| k).max().unwrap();
    assert_eq!(last + 1, world.tick());
}

#[test]
fn uniform_delay_stays_in_range_and_the_bus_hands_over_exactly_the_list() {
    let s = spec("far-apart.toml", &["faults.delay_ticks=[0, 4]"]);
    let (world, rec) = run(&s);
    let c = world.counts();
    assert!(
        c.delivered_late > 0 && c.delivered_late < c.delivered,
        "{c:?}"
    );
    let mut seen = BTreeSet::new();
    for (&(k, r), late) in &rec.late {
        let mut want: Vec<(u32, u64)> = rec.on_time[&(k, r)].iter().map(|&s| (s, k - 1)).collect();
        for &(sender, sent) in late {
            let delay = k - 1 - sent;
            assert!((1..=4).contains(&delay), "delay {delay}");
            assert!(seen.insert((sender, r, sent)), "delivered twice");
            want.push((sender, sent));
        }
        want.sort_unstable();
        assert_eq!(rec.inbox[&(k, r)], want, "tick {k} receiver {r}");
    }
    // Both runs of the same seed decide the same delays.
    let (_, again) = run(&s);
    assert_eq!(again.late, rec.late);
}

#[test]
fn fault_flags_parse() {
    let k = parse_kill("2@10.5").unwrap();
    assert_eq!((k.agent, k.at_s), (2, 10.5));
    let st = parse_stall("3@20+2").unwrap();
    assert_eq!((st.agent, st.from_s, st.duration_s), (3, 20.0, 2.0));
    for bad in ["2", "x@1", "2@y", "@1"] {
        assert!(parse_kill(bad).is_err(), "{bad}");
    }
    for bad in ["3@20", "3@x+2", "3@20+y", "a@1+2"] {
        assert!(parse_stall(bad).is_err(), "{bad}");
    }
}

#[test]
fn a_long_stall_replans_to_five_and_the_returning_uav_brings_it_back_to_six() {
    let s = spec(
        "paper-4.1.toml",
        &["faults.stall=[{agent = 1, from_s = 15.0, duration_s = 4.0}]"],
    );
    let (world, rec) = run(&s);
    let others: Vec<u32> = (0..6).filter(|&i| i != 1).collect();
    // Past T_loss (2 s) the five others hold five anchors.
    assert_conflict_free(&rec, &others, 1850);
    let all: Vec<u32> = (0..6).collect();
    let k = end_of_allocation(&world, &rec, &all);
    assert_conflict_free(&rec, &all, k);
    assert!(rec.sent[&(k, 0)].0 > rec.sent[&(1850, 0)].0);
    assert!(world.success(), "{:?}", summary(&world, &s).failure);
}
