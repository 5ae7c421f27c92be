//! The zenoh transport end to end: the same bytes out as iceoryx2 and in-process, faults and
//! kills, a lost agent seen through liveliness, a vanished world, two runs at once, and
//! every error path giving one clear line and exit 2 or 3. All traffic on 127.0.0.1, on
//! ports chosen free at run time.
#![cfg(feature = "zenoh")]

use crate::common;

use common::{assert_same_run, out_dir, run, run_mode, summary, Group, WATCHDOG};
use nix::sys::signal::{kill, killpg, Signal};
use std::io::{BufRead, BufReader};
use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::{ChildStderr, Output};
use std::sync::mpsc;
use std::time::{Duration, Instant};

fn code(o: &Output) -> Option<i32> {
    o.status.code()
}

/// A TCP port on 127.0.0.1 that was free a moment ago.
fn free_port() -> u16 {
    let l = std::net::TcpListener::bind(("127.0.0.1", 0)).unwrap();
    l.local_addr().unwrap().port()
}

/// The three modes of one run, compared; returns the zenoh run's folder.
fn three_modes(config: &str, extra: &[&str], name: &str) -> common::OutDir {
    let z = out_dir(&format!("{name}-zenoh"));
    let i = out_dir(&format!("{name}-ipc"));
    let p = out_dir(&format!("{name}-inproc"));
    run_mode(config, &["--transport", "zenoh"], extra, &z);
    run_mode(config, &[], extra, &i);
    run_mode(config, &["--in-process"], extra, &p);
    assert_same_run(&z, &p);
    assert_same_run(&i, &p);
    let s = summary(&z);
    assert_eq!(s["processes"]["transport"], "zenoh", "{s}");
    assert_eq!(summary(&i)["processes"]["transport"], "iceoryx2");
    z
}

#[test]
fn paper_4_1_is_byte_identical_over_zenoh_iceoryx2_and_in_process() {
    let z = three_modes("configs/paper-4.1.toml", &["--duration", "4"], "same");
    let s = summary(&z);
    let pids = s["processes"]["agent_pids"].as_array().unwrap();
    assert_eq!(pids.len(), 6);
    assert!(pids.iter().all(|p| p.as_u64().unwrap() > 0), "{s}");
    assert!(s["bus"]["world"]["rejected"]
        .as_object()
        .unwrap()
        .is_empty());
    // An honest run rejects nothing on the agents' side either (an agent hearing its own
    // radio frames would count them as an impostor's).
    for a in s["bus"]["agents"].as_array().unwrap() {
        assert!(a["rejected"].as_object().unwrap().is_empty(), "{a}");
    }
}

#[test]
fn loss_and_a_kill_are_the_same_over_zenoh_iceoryx2_and_in_process() {
    let extra = ["--duration", "3", "--drop", "0.2", "--kill", "2@1"];
    let z = three_modes("configs/paper-4.1.toml", &extra, "faults");
    let s = summary(&z);
    // The lost tick is in the replayable summary (its events), compared above; the process
    // was SIGKILLed (the agent runs on this host) and seen dead.
    let deaths = s["processes"]["deaths"].as_array().unwrap();
    assert_eq!(deaths.len(), 1, "{deaths:?}");
    assert_eq!(deaths[0]["agent"], 2);
    assert_eq!(deaths[0]["scheduled"], true);
    assert_eq!(s["uavs"][2]["status"], "lost");
}

/// A world started by hand (`hawk world … --listen`), with its stderr read line by line.
struct World {
    group: Group,
    lines: mpsc::Receiver<String>,
}

impl World {
    fn start(config: &str, extra: &[&str], port: u16, out: &Path) -> World {
        let listen = format!("tcp/127.0.0.1:{port}");
        let mut a = vec![
            "world",
            config,
            "--listen",
            &listen,
            "--no-plots",
            "--out",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        let mut group = Group::start(&a);
        let stderr: ChildStderr = group.0.stderr.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        World { group, lines }
    }

    /// Waits (under the watchdog) for a line of stderr containing `what`.
    fn wait_for(&self, what: &str) -> String {
        let start = Instant::now();
        loop {
            let left = WATCHDOG.saturating_sub(start.elapsed());
            match self.lines.recv_timeout(left) {
                Ok(line) if line.contains(what) => return line,
                Ok(_) => {}
                Err(_) => panic!("the world never printed {what:?}"),
            }
        }
    }

    /// The world's exit and the rest of its stderr.
    fn finish(self) -> (Output, String) {
        let o = self.group.finish();
        let rest: Vec<String> = self.lines.try_iter().collect();
        (o, rest.join("\n"))
    }
}

fn agent(port: u16, id: u32, extra: &[&str]) -> Group {
    let connect = format!("tcp/127.0.0.1:{port}");
    let id = id.to_string();
    let mut a = vec!["agent", "--connect", &connect, "--id", &id];
    a.extend_from_slice(extra);
    Group::start(&a)
}

/// A smoke run long enough to be hit while it plays.
const LONG_SMOKE: [&str; 4] = [
    "--duration",
    "60",
    "--set",
    "init.uav_region.distance=[30000.0, 40000.0]",
];

#[test]
fn agents_started_by_hand_as_if_on_other_hosts_play_the_same_run() {
    // Remote agents (another host name): the scheduled kill is an order over zenoh.
    let port = free_port();
    let out = out_dir("by-hand");
    let extra = ["--kill", "1@1", "--duration", "3"];
    let world = World::start("configs/smoke.toml", &extra, port, &out);
    world.wait_for("waiting for 2 agent(s)");
    let agents: Vec<Group> = (0..2)
        .map(|i| agent(port, i, &["--as-host", "far-away"]))
        .collect();
    world.wait_for("playing");
    let (o, _) = world.finish();
    assert!(matches!(code(&o), Some(0 | 1)), "{o:?}");
    let ends: Vec<Output> = agents.into_iter().map(Group::finish).collect();
    assert_eq!(code(&ends[0]), Some(0), "{:?}", ends[0]);
    // Agent 1 died of the world's order as a SIGKILLed process does.
    assert_eq!(ends[1].status.signal(), Some(9), "{:?}", ends[1]);
    let reference = out_dir("by-hand-inproc");
    run_mode("configs/smoke.toml", &["--in-process"], &extra, &reference);
    assert_same_run(&out, &reference);
    let s = summary(&out);
    assert_eq!(s["processes"]["agent_hosts"][1], "far-away", "{s}");
    let deaths = s["processes"]["deaths"].as_array().unwrap();
    assert_eq!(deaths.len(), 1, "{deaths:?}");
    assert_eq!(deaths[0]["agent"], 1);
    assert_eq!(deaths[0]["scheduled"], true);
}

#[test]
fn a_crashed_agent_is_seen_through_liveliness_and_recorded_lost() {
    let port = free_port();
    let out = out_dir("crash-z");
    let world = World::start("configs/smoke.toml", &LONG_SMOKE, port, &out);
    let a0 = agent(port, 0, &[]);
    let a1 = agent(port, 1, &[]);
    world.wait_for("playing");
    std::thread::sleep(Duration::from_millis(200));
    killpg(a1.pid(), Signal::SIGKILL).unwrap();
    let (o, _) = world.finish();
    assert!(matches!(code(&o), Some(0 | 1)), "{o:?}");
    drop((a0, a1));
    let s = summary(&out);
    assert_eq!(s["uavs"][1]["status"], "lost", "{s}");
    let deaths = s["processes"]["deaths"].as_array().unwrap();
    assert_eq!(deaths.len(), 1, "{deaths:?}");
    assert_eq!(deaths[0]["agent"], 1);
    assert_eq!(deaths[0]["scheduled"], false);
}

#[test]
fn a_killed_world_makes_every_agent_exit_within_two_seconds() {
    let port = free_port();
    let out = out_dir("world-killed");
    let world = World::start("configs/smoke.toml", &LONG_SMOKE, port, &out);
    let mut agents: Vec<Group> = (0..2).map(|i| agent(port, i, &[])).collect();
    world.wait_for("playing");
    std::thread::sleep(Duration::from_millis(200));
    kill(world.group.pid(), Signal::SIGKILL).unwrap();
    let killed = Instant::now();
    for a in &mut agents {
        while a.0.try_wait().unwrap().is_none() {
            assert!(
                killed.elapsed() < Duration::from_secs(2),
                "an agent outlived its world by 2 s"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    for a in agents {
        let o = a.finish();
        assert_eq!(code(&o), Some(3), "{o:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("the world is gone"), "{err}");
    }
    drop(world);
    assert!(!out.exists(), "a killed world leaves no run folder");
}

#[test]
fn two_zenoh_runs_at_once_do_not_interfere() {
    let (a, b) = (out_dir("twice-a"), out_dir("twice-b"));
    let args = |out: &Path| {
        vec![
            "run".to_owned(),
            "configs/paper-4.1.toml".into(),
            "--transport".into(),
            "zenoh".into(),
            "--duration".into(),
            "3".into(),
            "--no-plots".into(),
            "--quiet".into(),
            "--out".into(),
            out.to_str().unwrap().into(),
        ]
    };
    let (xa, xb) = (args(&a), args(&b));
    let ga = Group::start(&xa.iter().map(String::as_str).collect::<Vec<_>>());
    let gb = Group::start(&xb.iter().map(String::as_str).collect::<Vec<_>>());
    for (g, x) in [(ga, &xa), (gb, &xb)] {
        let o = g.finish();
        assert!(matches!(code(&o), Some(0 | 1)), "{x:?}: {o:?}");
    }
    let p = out_dir("twice-inproc");
    run_mode(
        "configs/paper-4.1.toml",
        &["--in-process"],
        &["--duration", "3"],
        &p,
    );
    assert_same_run(&a, &p);
    assert_same_run(&b, &p);
    assert_ne!(
        summary(&a)["processes"]["run_id"],
        summary(&b)["processes"]["run_id"]
    );
}

/// One line on stderr, naming the problem, and the exit code.
fn refused(o: &Output, exit: i32, says: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(code(o), Some(exit), "{o:?}");
    assert!(err.contains(says), "expected {says:?} in {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
}

#[test]
fn an_unreachable_world_is_one_line_and_exit_three() {
    let connect = format!("tcp/127.0.0.1:{}", free_port());
    let start = Instant::now();
    let o = run(&[
        "agent",
        "--connect",
        &connect,
        "--id",
        "0",
        "--startup-timeout",
        "1",
    ]);
    refused(&o, 3, "cannot reach the world at tcp/127.0.0.1:");
    assert!(start.elapsed() < Duration::from_secs(30), "no hang");
}

#[test]
fn a_port_in_use_is_one_line_and_exit_three() {
    let taken = std::net::TcpListener::bind(("127.0.0.1", 0)).unwrap();
    let listen = format!("tcp/127.0.0.1:{}", taken.local_addr().unwrap().port());
    let out = out_dir("in-use");
    let o = run(&[
        "world",
        "configs/smoke.toml",
        "--listen",
        &listen,
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    refused(&o, 3, &format!("cannot listen on {listen}"));
    drop(taken);
}

#[test]
fn bad_endpoints_are_bad_input() {
    let o = run(&["agent", "--connect", "udp/127.0.0.1:1", "--id", "0"]);
    refused(
        &o,
        2,
        "--connect \"udp/127.0.0.1:1\": an endpoint is tcp/HOST:PORT",
    );
    let o = run(&["world", "configs/smoke.toml", "--listen", "tcp/127.0.0.1"]);
    refused(&o, 2, "no :PORT");
}

#[test]
fn a_second_agent_for_one_id_another_run_or_an_id_out_of_range_is_refused() {
    let port = free_port();
    let out = out_dir("refusals");
    // Long enough for a twin to ask while the run plays.
    let duration = ["--duration", "30"];
    let world = World::start("configs/smoke.toml", &duration, port, &out);
    world.wait_for("waiting for 2 agent(s)");
    let a0 = agent(port, 0, &[]);
    let far = agent(port, 7, &[]).finish();
    refused(&far, 2, "agent id 7 is out of range: the run has 2 agents");
    let other = agent(port, 1, &["--run-id", "someone-else"]).finish();
    refused(&other, 2, "not run someone-else");
    let a1 = agent(port, 1, &[]);
    // The refusals before the start, in the world's log (`HAWK_LOG` unset: hawk's warnings).
    let line = world.wait_for("refused an agent");
    assert!(line.contains("WARN"), "{line}");
    assert!(line.contains("agent id 7 is out of range"), "{line}");
    world.wait_for("playing");
    let twin = agent(port, 0, &[]).finish();
    refused(&twin, 2, "agent id 0 is already taken");
    let (o, _) = world.finish();
    assert!(matches!(code(&o), Some(0 | 1)), "the run went on: {o:?}");
    for a in [a0, a1] {
        let o = a.finish();
        assert_eq!(code(&o), Some(0), "{o:?}");
    }
    let reference = out_dir("refusals-inproc");
    run_mode(
        "configs/smoke.toml",
        &["--in-process"],
        &duration,
        &reference,
    );
    assert_same_run(&out, &reference);
}

#[test]
fn a_stall_with_delayed_messages_over_zenoh_is_the_in_process_run() {
    let extra = [
        "--delay",
        "0..3",
        "--stall",
        "3@5+2",
        "--duration",
        "10",
        "--log-deliveries",
    ];
    let z = out_dir("stall-zenoh");
    let p = out_dir("stall-inproc");
    run_mode(
        "configs/paper-4.1.toml",
        &["--transport", "zenoh"],
        &extra,
        &z,
    );
    run_mode("configs/paper-4.1.toml", &["--in-process"], &extra, &p);
    assert_same_run(&z, &p);
    let log = std::fs::read(z.join("deliveries.csv")).unwrap();
    assert!(log == std::fs::read(p.join("deliveries.csv")).unwrap());
    let s = summary(&z);
    assert!(s["messages"]["delivered_late"].as_u64().unwrap() > 0, "{s}");
    for a in s["bus"]["agents"].as_array().unwrap() {
        assert_eq!(
            a["missing_peers"], 0,
            "every delivered message was there: {a}"
        );
    }
}

#[test]
fn a_realtime_run_over_zenoh_completes_with_every_agents_latency() {
    let out = out_dir("realtime-zenoh");
    let started = Instant::now();
    run_mode(
        "configs/smoke.toml",
        &["--transport", "zenoh"],
        &["--realtime", "--speed", "2"],
        &out,
    );
    let s = summary(&out);
    let simulated = s["end_time_s"].as_f64().unwrap();
    assert!(simulated > 4.9, "{s}");
    assert!(started.elapsed().as_secs_f64() >= simulated / 2.0);
    assert_eq!(s["realtime"]["speed"], 2.0);
    let agents = s["latency"]["agents"].as_array().unwrap();
    assert_eq!(agents.len(), 2, "every agent's account arrived: {s}");
    for a in agents {
        assert!(a["decide"]["p50"].as_f64().unwrap() > 0.0, "{a}");
    }
}
