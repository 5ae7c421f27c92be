//! The in-process engine end to end: determinism, limited communication, finite outputs.

use hawk_engine::pilot::resolve_threats;
use hawk_engine::{run_in_process, MemoryRecorder, Recorder, RunSpec};
use hawk_model::msg::{Telemetry, WorldRow};
use hawk_model::scenario::Scenario;
use hawk_model::SafetyMethod;
use hawk_output::csv::{write_agents_csv, write_world_csv};

fn scenario(file: &str) -> Scenario {
    let path = format!("{}/../configs/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let s = Scenario::from_toml_str(&text, &path).unwrap();
    s.validate().unwrap();
    s
}

/// The run of `file` for `seed`, its nominal-path threats placed (as `hawk run` does).
fn spec(file: &str, method: SafetyMethod, seed: Option<u64>) -> RunSpec {
    let scenario = scenario(file);
    let seed = seed.unwrap_or(scenario.seed);
    let scenario = resolve_threats(&scenario, seed).unwrap();
    RunSpec {
        seed,
        method,
        duration: scenario.duration,
        scenario,
    }
}

fn csv_bytes(rec: &MemoryRecorder) -> (Vec<u8>, Vec<u8>) {
    let mut a = Vec::new();
    write_agents_csv(&mut a, &rec.agents).unwrap();
    let mut w = Vec::new();
    write_world_csv(&mut w, &rec.world).unwrap();
    (a, w)
}

fn all_finite_world(r: &WorldRow) -> bool {
    r.pos.iter().chain(r.vel.iter()).all(|x| x.is_finite()) && r.t.is_finite()
}

#[test]
fn same_seed_gives_identical_bytes() {
    let s = spec("paper-4.1.toml", SafetyMethod::PROPOSED, None);
    let mut r1 = MemoryRecorder::default();
    let w1 = run_in_process(&s, &mut r1).unwrap();
    let mut r2 = MemoryRecorder::default();
    let w2 = run_in_process(&s, &mut r2).unwrap();
    assert!(!r1.agents.is_empty());
    assert_eq!(csv_bytes(&r1), csv_bytes(&r2));
    assert_eq!(w1.tick(), w2.tick());
    // A different seed is a different run.
    let mut r3 = MemoryRecorder::default();
    let s3 = spec("paper-4.1.toml", SafetyMethod::PROPOSED, Some(s.seed + 1));
    run_in_process(&s3, &mut r3).unwrap();
    assert_ne!(csv_bytes(&r1).0, csv_bytes(&r3).0);
}

/// Records every delivery and every agent position, to check them after the run.
#[derive(Default)]
struct Deliveries {
    pos: std::collections::HashMap<(u64, u32), [f64; 3]>,
    delivered: Vec<(u64, u32, u32)>,
}

impl Recorder for Deliveries {
    fn world_rows(&mut self, _rows: &[WorldRow]) {}
    fn agent_row(&mut self, row: &Telemetry) {
        self.pos.insert((row.tick, row.id), row.pos);
    }
    fn deliveries(&mut self, tick: u64, receiver: u32, from: &[u32]) {
        self.delivered
            .extend(from.iter().map(|&s| (tick, s, receiver)));
    }
}

#[test]
fn no_message_crosses_more_than_d_com() {
    let s = spec("far-apart.toml", SafetyMethod::PROPOSED, None);
    let d_com = s.scenario.params.D_com;
    let mut rec = Deliveries::default();
    let world = run_in_process(&s, &mut rec).unwrap();
    let c = world.counts();
    assert!(
        c.dropped_range > 0,
        "the UAVs must start out of range: {c:?}"
    );
    assert!(c.delivered > 0, "the UAVs must close and talk: {c:?}");
    assert_eq!(c.sent, c.delivered + c.dropped_range);
    assert_eq!(c.delivered, rec.delivered.len() as u64);
    // A message sent at tick k−1 is judged on the positions at send time: the states after
    // integrating tick k−1, which are the positions logged at the start of tick k.
    for &(tick, from, to) in &rec.delivered {
        let a = rec.pos[&(tick, from)];
        let b = rec.pos[&(tick, to)];
        let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
        assert!(
            d <= d_com,
            "tick {tick}: {from} -> {to} delivered at {d:.1} m"
        );
    }
    let first = rec.delivered.iter().map(|d| d.0).min().unwrap();
    assert!(
        first > 10,
        "nothing may be delivered while the UAVs are apart (first at tick {first})"
    );
}

#[test]
fn outputs_are_finite_for_every_method_and_scenario() {
    for file in [
        "smoke.toml",
        "far-apart.toml",
        "paper-4.1.toml",
        "paper-4.2.toml",
    ] {
        for method in hawk_agent::safety::methods::builtin() {
            let s = spec(file, method, None);
            let mut rec = MemoryRecorder::default();
            run_in_process(&s, &mut rec).unwrap();
            assert!(
                rec.agents.iter().all(Telemetry::all_finite),
                "{file} {method}: non-finite telemetry"
            );
            assert!(
                rec.world.iter().all(all_finite_world),
                "{file} {method}: non-finite world rows"
            );
        }
    }
}

#[test]
fn paper_scenarios_succeed_with_the_proposed_method() {
    for file in ["paper-4.1.toml", "paper-4.2.toml"] {
        let s = spec(file, SafetyMethod::PROPOSED, None);
        let world = run_in_process(&s, &mut ()).unwrap();
        let statuses: Vec<_> = world.uavs().iter().map(|u| u.status).collect();
        assert!(world.success(), "{file}: {statuses:?}");
        // Synchronised: the UAVs start 18–24 km out at 300–380 m/s, tens of seconds apart
        // unsynchronised. This was < 1 s with threats aimed at the target centre's line;
        // with threats on the flown paths (placement = "nominal-path") UAV 5 of paper-4.1's
        // demo seed arrives 0.9 s after the rest (spread 1.84 s; paper-4.2: 0.42 s).
        let spread = world.arrival_spread().unwrap();
        assert!(spread < 2.0, "{file}: arrival spread {spread} s");
    }
}

#[test]
fn without_safety_the_threats_kill_within_ten_seeds() {
    for file in ["paper-4.1.toml", "paper-4.2.toml"] {
        let base = scenario(file).seed;
        let killed = (0..10).any(|k| {
            let s = spec(file, SafetyMethod::NONE, Some(base + k));
            let world = run_in_process(&s, &mut ()).unwrap();
            world
                .uavs()
                .iter()
                .any(|u| u.status == hawk_world::UavStatus::Killed)
        });
        assert!(killed, "{file}: no UAV killed without safety in ten seeds");
    }
}

/// Seeds on which, without a threat layer, the nominal-path threats kill (RESULTS.md).
const KILLING_SEEDS: [(&str, u64); 6] = [
    ("paper-4.1.toml", 10),
    ("paper-4.1.toml", 12),
    ("paper-4.1.toml", 15),
    ("paper-4.2.toml", 10),
    ("paper-4.2.toml", 12),
    ("paper-4.2.toml", 18),
];

#[test]
fn the_scenario_stays_adversarial_and_the_threat_layer_saves_every_uav() {
    for (file, seed) in KILLING_SEEDS {
        for method in hawk_agent::safety::methods::builtin() {
            let s = spec(file, method, Some(seed));
            let world = run_in_process(&s, &mut ()).unwrap();
            let killed = world
                .uavs()
                .iter()
                .filter(|u| u.status == hawk_world::UavStatus::Killed)
                .count();
            match method {
                SafetyMethod::NONE => {
                    assert!(
                        killed > 0,
                        "{file} seed {seed}: no UAV killed without safety"
                    )
                }
                SafetyMethod::PROPOSED
                | SafetyMethod::VO_CBF_HORIZON
                | SafetyMethod::VO_CBF_MULTI => {
                    assert_eq!(killed, 0, "{file} seed {seed}: {method} lost a UAV")
                }
                _ => {}
            }
        }
    }
}

/// Every UAV's target over the run, from its telemetry.
#[derive(Default)]
struct Targets {
    rows: Vec<(f64, u32, i32, bool)>,
}

impl Recorder for Targets {
    fn world_rows(&mut self, _rows: &[WorldRow]) {}
    fn agent_row(&mut self, row: &Telemetry) {
        self.rows
            .push((row.t, row.id, row.target, row.cbba_converged));
    }
}

#[test]
fn freeze_selection_keeps_the_first_converged_target() {
    // A kill at 10 s makes the survivors re-plan their anchors (N − 1 points) and re-select.
    let switches = |freeze: bool| {
        let mut s = spec("paper-4.1.toml", SafetyMethod::PROPOSED, None);
        s.scenario.params.freeze_selection = freeze;
        s.scenario.faults.kill.push(hawk_model::scenario::Kill {
            agent: 2,
            at_s: 10.0,
        });
        let mut rec = Targets::default();
        run_in_process(&s, &mut rec).unwrap();
        let mut last = vec![-1; s.scenario.n_uavs];
        let mut n = 0;
        for &(t, id, target, _) in &rec.rows {
            let l = &mut last[id as usize];
            if t > 12.0 && *l >= 0 && target != *l {
                n += 1;
            }
            *l = target;
        }
        n
    };
    assert!(switches(false) > 0, "the re-plan must switch some target");
    assert_eq!(switches(true), 0);
}

/// An episode stepped one tick at a time without actions flies hawk's own commands: the same
/// rows as the run, on both paper scenarios (paper-4.1 with its faults on: drops and delays).
#[test]
fn an_env_episode_without_actions_is_the_run() {
    use hawk_engine::env::{ActionMode, Env};
    let mut s41 = spec("paper-4.1.toml", SafetyMethod::PROPOSED, None);
    s41.scenario.faults.drop_probability = 0.2;
    s41.scenario.faults.delay_ticks = hawk_model::scenario::DelayTicks::Uniform([0, 3]);
    for s in [s41, spec("paper-4.2.toml", SafetyMethod::PROPOSED, None)] {
        let mut rec = MemoryRecorder::default();
        let w = run_in_process(&s, &mut rec).unwrap();
        let mut env = Env::new(s.clone()).unwrap();
        let mut rows: Vec<Telemetry> = Vec::new();
        while !env.is_done() {
            let views = env.observe().unwrap();
            assert!(views.iter().all(|v| v.u_nom.iter().all(|x| x.is_finite())));
            let none = vec![None; s.scenario.n_uavs];
            env.act(&none, ActionMode::Correction).unwrap();
            rows.extend(env.reports().iter().map(|r| r.telemetry.clone()));
        }
        assert_eq!(rows, rec.agents);
        assert_eq!(env.world().tick(), w.tick());
        assert_eq!(
            env.statuses(),
            w.uavs().iter().map(|u| u.status).collect::<Vec<_>>()
        );
    }
}

/// An action changes the flight, is bounded by a_uav,max, and a non-finite one is refused
/// without playing the tick.
#[test]
fn env_actions_are_flown_bounded_and_checked() {
    use hawk_engine::env::{ActionMode, Env};
    use hawk_model::Vec3;
    let s = spec("smoke.toml", SafetyMethod::PROPOSED, None);
    let mut env = Env::new(s.clone()).unwrap();
    let n = s.scenario.n_uavs;
    let huge = vec![Some(Vec3::new(0.0, 0.0, -1e6)); n];
    env.act(&huge, ActionMode::Command).unwrap();
    let a_max = s.scenario.params.a_uav_max;
    for r in env.reports() {
        let u = Vec3::from(r.telemetry.u);
        assert!((u.norm() - a_max).abs() < 1e-9 * a_max, "{u:?}");
        assert!(u.z < 0.0);
    }
    let tick = env.world().tick();
    let bad = vec![Some(Vec3::new(f64::NAN, 0.0, 0.0)); n];
    let e = env.act(&bad, ActionMode::Correction).unwrap_err();
    assert!(e.to_string().contains("not finite"), "{e}");
    assert_eq!(env.world().tick(), tick, "a refused action plays no tick");
    // The same tick is still to be played, with the same views.
    let before = env.observe().unwrap().to_vec();
    assert_eq!(env.observe().unwrap(), &before[..]);
}
