//! One engine over two transports: the lockstep loop ([`play`]) driving the agents over
//! iceoryx2 (each agent a thread of this test with its own node, serving ticks with the same
//! `serve` loop and agent step as an agent process) hands its [`Recorder`] the same events in
//! the same order as the in-process engine — with message loss, delays, a stall and a kill.

use hawk_agent::decide::Memory;
use hawk_bus::ipc::{self, TickLimits};
use hawk_bus::run::RunId;
use hawk_engine::pilot::resolve_threats;
use hawk_engine::step::AgentStep;
use hawk_engine::{play, run_in_process, Pace, Recorder, RunSpec};
use hawk_model::msg::{Telemetry, WorldRow};
use hawk_model::scenario::{DelayTicks, Kill, Scenario, Stall};
use hawk_model::SafetyMethod;
use hawk_runtime::agent::serve;
use std::time::Duration;

/// Every event a recorder is shown, in order, as text (f64 by their bits).
#[derive(Default, PartialEq)]
struct EventLog(Vec<String>);

impl std::fmt::Debug for EventLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "EventLog({} events)", self.0.len())
    }
}

impl Recorder for EventLog {
    fn world_rows(&mut self, rows: &[WorldRow]) {
        self.0.push(format!("world {rows:?}"));
    }
    fn agent_row(&mut self, row: &Telemetry) {
        self.0.push(format!("agent {row:?}"));
    }
    fn deliveries(&mut self, tick: u64, receiver: u32, from: &[u32]) {
        self.0.push(format!("deliver {tick} {receiver} {from:?}"));
    }
    fn late_deliveries(&mut self, tick: u64, receiver: u32, late: &[(u32, u64)]) {
        self.0.push(format!("late {tick} {receiver} {late:?}"));
    }
}

/// Paper 4.1 at its seed for `duration` s, its threats placed, with the given faults.
fn spec(duration: f64, faulty: bool) -> RunSpec {
    let path = format!("{}/../configs/paper-4.1.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut s = Scenario::from_toml_str(&text, &path).unwrap();
    if faulty {
        s.faults.drop_probability = 0.2;
        s.faults.delay_ticks = DelayTicks::Uniform([0, 2]);
        s.faults.stall.push(Stall {
            agent: 3,
            from_s: 1.0,
            duration_s: 0.8,
        });
        s.faults.kill.push(Kill {
            agent: 2,
            at_s: 1.5,
        });
    }
    s.validate().unwrap();
    let s = resolve_threats(&s, s.seed).unwrap();
    RunSpec {
        seed: s.seed,
        method: SafetyMethod::PROPOSED,
        duration,
        scenario: s,
    }
}

/// The loop over iceoryx2, the agents as threads. A killed agent's thread is simply never
/// ticked again (no process to SIGKILL), as in-process; it ends with the run.
fn over_iceoryx2(spec: &RunSpec) -> EventLog {
    let run = RunId::unique("transports");
    let init = spec.scenario.initial_state(spec.seed);
    let n = init.uavs.len();
    let max_delay = spec.scenario.faults.max_delay();
    let agents: Vec<_> = init
        .uavs
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let id = i as u32;
            let mem = Memory::new(spec.agent_config(id, n), *s);
            let run = run.clone();
            std::thread::spawn(move || {
                let mut port = ipc::agent_port_with(&run, id, n, max_delay).expect("agent port");
                let mut step = AgentStep::new(mem, false, false);
                serve(&mut port, &mut step, Duration::from_secs(30), &mut None)
                    .expect("agent serves");
            })
        })
        .collect();
    let limits = TickLimits {
        targets: spec.scenario.n_targets,
        threats: spec.scenario.n_threats,
        max_delay,
    };
    let mut log = EventLog::default();
    {
        let mut port = ipc::world_port_with(&run, n, &limits).expect("world port");
        port.wait_for_agents(Duration::from_secs(30))
            .expect("agents connect");
        let pace = Pace {
            deadline: Duration::from_secs(30),
            pacer: None,
            timed: false,
        };
        play(spec, &mut port, &mut (), &mut log, pace).expect("play");
        port.end_ticks();
        for a in agents {
            a.join().expect("agent thread");
        }
    }
    ipc::remove_run(&run).expect("clean up the run");
    log
}

fn in_process(spec: &RunSpec) -> EventLog {
    let mut log = EventLog::default();
    run_in_process(spec, &mut log).unwrap();
    log
}

#[test]
fn iceoryx2_and_in_process_show_the_recorder_the_same_events() {
    let s = spec(3.0, false);
    let a = in_process(&s);
    let b = over_iceoryx2(&s);
    assert!(a.0.len() > 100, "a real run");
    assert_eq!(a.0.len(), b.0.len());
    assert!(a == b, "first difference at event {:?}", first_diff(&a, &b));
}

#[test]
fn with_loss_delay_stall_and_kill_the_events_are_the_same() {
    let s = spec(3.0, true);
    let a = in_process(&s);
    let b = over_iceoryx2(&s);
    assert!(
        a.0.iter()
            .any(|e| e.starts_with("late ") && !e.ends_with("[]")),
        "the delays deliver late messages"
    );
    assert!(a == b, "first difference at event {:?}", first_diff(&a, &b));
}

fn first_diff(a: &EventLog, b: &EventLog) -> Option<(usize, String, String)> {
    a.0.iter()
        .zip(&b.0)
        .enumerate()
        .find(|(_, (x, y))| x != y)
        .map(|(i, (x, y))| (i, x.clone(), y.clone()))
}
