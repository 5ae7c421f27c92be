//! The iceoryx2 transport end to end, with the world and the agents as threads of this test
//! process (each with its own iceoryx2 node, as separate processes would have). Every test
//! uses its own run id, so they run in parallel, and checks that the run leaves nothing in
//! shared memory.

use crate::common;

use common::{account, peer_message, report};

use hawk_bus::ipc;
use hawk_bus::run::RunId;
use hawk_bus::transport::{AgentPort, AgentTick, TransportError, WorldPort};
use hawk_model::msg::{AgentReport, Observation, PeerMessage, Track};
use std::time::Duration;

const WAIT: Duration = Duration::from_secs(10);

/// The radio's delivery decision for (tick, sender → receiver): a fixed pattern that drops
/// about a quarter of the links and changes every tick.
fn delivered(tick: u64, sender: u32, receiver: u32) -> bool {
    sender != receiver
        && tick > 0
        && !(tick + 3 * u64::from(sender) + 5 * u64::from(receiver)).is_multiple_of(4)
}

fn deliver_from(tick: u64, receiver: u32, n: usize) -> Vec<u32> {
    (0..n as u32)
        .filter(|&s| delivered(tick, s, receiver))
        .collect()
}

fn observation(tick: u64, agent: u32) -> Observation {
    Observation {
        tick,
        t: tick as f64 * 0.1,
        agent,
        targets: (0..3)
            .map(|j| Track {
                id: j,
                pos: [tick as f64, f64::from(j), -100.0],
                vel: [10.0, 0.0, 0.0],
            })
            .collect(),
        threats: vec![],
    }
}

/// Agent `id`: answer every tick until told to stop; check each inbox against the radio's
/// decision. Returns the number of ticks served.
fn run_agent(run: RunId, id: u32, n: usize) -> u64 {
    let mut port = ipc::agent_port(&run, id, n).expect("agent port");
    let mut served = 0;
    loop {
        let (tick, inbox) = port.next(WAIT).expect("tick");
        let k = tick.observation.tick;
        assert_eq!(tick.observation, observation(k, id));
        assert_eq!(tick.deliver_from, deliver_from(k, id, n));
        let expected: Vec<PeerMessage> = tick
            .deliver_from
            .iter()
            .map(|&s| peer_message(k - 1, s))
            .collect();
        assert_eq!(inbox, expected, "agent {id} tick {k}: {:?}", port.stats());
        port.send(&report(k, id), &peer_message(k, id))
            .expect("send");
        served += 1;
        if tick.stop {
            break;
        }
    }
    let stats = port.stats();
    assert!(stats.rejected.is_empty(), "{:?}", stats.rejected);
    assert_eq!(stats.missing_peers, 0);
    assert_eq!(stats.skipped_ticks, 0);
    served
}

fn assert_clean(run: &RunId) {
    let report = ipc::remove_run(run).expect("remove run");
    assert_eq!(report.alive, 0);
    assert_eq!(
        ipc::leftover_files(run).unwrap(),
        Vec::<std::path::PathBuf>::new()
    );
    let prefix = ipc::run_prefix(run);
    let shm: Vec<String> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|name| name.starts_with(&prefix))
        .collect();
    assert!(shm.is_empty(), "left in /dev/shm: {shm:?}");
}

/// A run's iceoryx2 objects — shared memory and iceoryx2's node and service files — are all
/// in tmpfs (none on a disk, where creating them made start-up slow), each listed once, and
/// gone with the run.
#[test]
fn a_runs_files_are_in_tmpfs_and_go_with_it() {
    let run = RunId::unique("tmpfs");
    let world = ipc::world_port(&run, 2).expect("world port");
    let agent = ipc::agent_port(&run, 0, 2).expect("agent port");
    let files = ipc::leftover_files(&run).unwrap();
    let root = std::path::Path::new(ipc::config::ROOT_PATH);
    assert!(files.iter().any(|f| f.starts_with(root)), "{files:?}");
    assert!(
        files.iter().all(|f| f.starts_with("/dev/shm/")),
        "{files:?}"
    );
    let mut once = files.clone();
    once.dedup();
    assert_eq!(once, files, "a file listed twice");
    drop(agent);
    drop(world);
    assert_clean(&run);
}

#[test]
fn six_agents_two_hundred_lockstep_ticks() {
    const N: usize = 6;
    const TICKS: u64 = 200;
    let run = RunId::unique("lockstep");
    let mut world = ipc::world_port(&run, N).expect("world port");
    let agents: Vec<_> = (0..N as u32)
        .map(|id| {
            let run = run.clone();
            std::thread::spawn(move || run_agent(run, id, N))
        })
        .collect();
    let all: Vec<u32> = (0..N as u32).collect();
    for k in 0..TICKS {
        let ticks: Vec<AgentTick> = all
            .iter()
            .map(|&i| AgentTick {
                observation: observation(k, i),
                deliver_from: deliver_from(k, i, N),
                late: vec![],
                stop: k + 1 == TICKS,
            })
            .collect();
        world.publish(&ticks).expect("publish");
        let reports = world.collect(k, &all, WAIT).expect("collect");
        let expected: Vec<AgentReport> = all.iter().map(|&i| report(k, i)).collect();
        assert_eq!(reports, expected, "tick {k}");
    }
    for a in agents {
        assert_eq!(a.join().expect("agent thread"), TICKS);
    }
    assert!(world.stats().rejected.is_empty());
    assert_eq!(world.stats().missed, 0);
    drop(world);
    assert_clean(&run);
}

/// iceoryx2 can lose a wake-up (a failed `sendto` is only logged). A lost one must cost a
/// re-check, not the deadline: the world withholds the wake-up of tick 3 and the agent the
/// one of its report of tick 5, each after the other side has long gone to sleep. Before
/// the re-check each lost wake-up stalled the run for the whole deadline (the sleeper found
/// the frame only when its wait ran out), so the bound below is a liveness check with 5 s
/// of slack over what the two sleeps take, not a speed claim.
#[test]
fn a_lost_wakeup_costs_a_recheck_not_the_run() {
    const TICKS: u64 = 8;
    // Long enough for the other side to be asleep on its event before the frame lands.
    const ASLEEP: Duration = Duration::from_secs(1);
    let run = RunId::unique("lostwake");
    let mut world = ipc::world_port(&run, 1).expect("world port");
    let run0 = run.clone();
    let agent = std::thread::spawn(move || {
        let mut port = ipc::agent_port(&run0, 0, 1).expect("agent port");
        loop {
            let (tick, _) = port.next(WAIT).expect("tick");
            let k = tick.observation.tick;
            if k == 5 {
                std::thread::sleep(ASLEEP);
                port.lose_wakeups(1);
            }
            port.send(&report(k, 0), &peer_message(k, 0)).expect("send");
            if tick.stop {
                return port.stats().clone();
            }
        }
    });
    let started = std::time::Instant::now();
    for k in 0..TICKS {
        let tick = AgentTick {
            observation: observation(k, 0),
            deliver_from: vec![],
            late: vec![],
            stop: k + 1 == TICKS,
        };
        if k == 3 {
            std::thread::sleep(ASLEEP);
            world.lose_wakeups(1);
        }
        world.publish(&[tick]).expect("publish");
        let reports = world.collect(k, &[0], WAIT).expect("collect");
        assert_eq!(reports, vec![report(k, 0)], "tick {k}");
    }
    let took = started.elapsed();
    let stats = agent.join().expect("agent thread");
    assert!(
        took < 2 * ASLEEP + WAIT / 2,
        "{took:?}: a lost wake-up stalled the run until a deadline"
    );
    assert_eq!(stats.lost_wakeups, 1, "{stats:?}");
    assert_eq!(world.stats().lost_wakeups, 1);
    assert_eq!(world.stats().missed, 0);
    drop(world);
    assert_clean(&run);
}

#[test]
fn a_silent_agent_is_absent_after_the_deadline() {
    let run = RunId::unique("silent");
    let mut world = ipc::world_port(&run, 2).expect("world port");
    // Both agents connect, only agent 0 answers. iceoryx2 ipc ports are not Send, so each
    // port is created on the thread that uses it.
    let a1 = ipc::agent_port(&run, 1, 2).expect("agent 1");
    let run0 = run.clone();
    let handle = std::thread::spawn(move || {
        let mut a0 = ipc::agent_port(&run0, 0, 2).expect("agent 0");
        let (tick, inbox) = a0.next(WAIT).expect("tick");
        assert!(inbox.is_empty());
        a0.send(&report(tick.observation.tick, 0), &peer_message(0, 0))
            .unwrap();
    });
    let ticks: Vec<AgentTick> = (0..2)
        .map(|i| AgentTick {
            observation: observation(0, i),
            deliver_from: vec![],
            late: vec![],
            stop: false,
        })
        .collect();
    world.publish(&ticks).unwrap();
    let reports = world.collect(0, &[0, 1], Duration::from_secs(3)).unwrap();
    assert_eq!(reports, vec![report(0, 0)]);
    assert_eq!(world.stats().missed, 1);
    handle.join().unwrap();
    drop(a1);
    drop(world);
    assert_clean(&run);
}

/// An agent sends its account right after its stop tick's report, so the world can find both
/// queued when it drains that tick's reports: the account must be kept for `collect_finals`,
/// not rejected as a malformed report (rejected, `hawk run --realtime` would lose every account).
#[test]
fn an_account_queued_behind_the_last_report_is_kept() {
    let run = RunId::unique("final");
    let mut world = ipc::world_port(&run, 1).expect("world port");
    let (sent, both_sent) = std::sync::mpsc::channel();
    let (done, world_done) = std::sync::mpsc::channel::<()>();
    let run0 = run.clone();
    let handle = std::thread::spawn(move || {
        let mut a0 = ipc::agent_port(&run0, 0, 1).expect("agent 0");
        let (tick, _) = a0.next(WAIT).expect("tick");
        assert!(tick.stop);
        a0.send(&report(0, 0), &peer_message(0, 0)).unwrap();
        a0.send_final(&account(0)).unwrap();
        sent.send(()).unwrap();
        // Stay connected until the world has read everything.
        world_done.recv().unwrap();
    });
    world
        .publish(&[AgentTick {
            observation: observation(0, 0),
            deliver_from: vec![],
            late: vec![],
            stop: true,
        }])
        .unwrap();
    both_sent.recv_timeout(WAIT).expect("agent sent both");
    assert_eq!(world.collect(0, &[0], WAIT).unwrap(), vec![report(0, 0)]);
    world.end_ticks();
    assert_eq!(
        world.collect_finals(&[0], Duration::from_secs(3)).unwrap(),
        vec![account(0)]
    );
    assert!(world.stats().rejected.is_empty(), "{:?}", world.stats());
    done.send(()).unwrap();
    handle.join().unwrap();
    drop(world);
    assert_clean(&run);
}

#[test]
fn agent_sees_the_world_leave() {
    let run = RunId::unique("closed");
    let world = ipc::world_port(&run, 1).expect("world port");
    let mut agent = ipc::agent_port(&run, 0, 1).expect("agent port");
    assert!(matches!(
        agent.next(Duration::from_millis(20)),
        Err(TransportError::Timeout(_))
    ));
    drop(world);
    assert!(matches!(agent.next(WAIT), Err(TransportError::Closed)));
    drop(agent);
    assert_clean(&run);
}

#[test]
fn a_second_publisher_cannot_join_a_radio_service() {
    let run = RunId::unique("impostor");
    let world = ipc::world_port(&run, 2).expect("world port");
    let a0 = ipc::agent_port(&run, 0, 2).expect("agent 0");
    // Another agent 0 (a rogue or misconfigured process) cannot claim agent 0's radio.
    assert!(ipc::agent_port(&run, 0, 2).is_err());
    drop(a0);
    drop(world);
    assert_clean(&run);
}

#[test]
fn remove_run_refuses_while_nodes_live() {
    let run = RunId::unique("live");
    let world = ipc::world_port(&run, 1).expect("world port");
    assert!(ipc::remove_run(&run).is_err());
    assert_eq!(
        ipc::alive_node_names(&run).unwrap(),
        vec!["hawk-world".to_owned()]
    );
    drop(world);
    assert_clean(&run);
}

#[test]
fn connected_counts_only_processes_with_all_their_ports() {
    let run = RunId::unique("connected");
    assert_eq!(ipc::connected(&run).unwrap(), ipc::Connected::default());
    let world = ipc::world_port(&run, 2).expect("world port");
    let expect = |agents| ipc::Connected {
        world: true,
        agents,
    };
    assert_eq!(ipc::connected(&run).unwrap(), expect(0));
    let a0 = ipc::agent_port(&run, 0, 2).expect("agent 0");
    assert_eq!(ipc::connected(&run).unwrap(), expect(1));
    drop(a0);
    assert_eq!(ipc::connected(&run).unwrap(), expect(0));
    drop(world);
    assert_clean(&run);
}

/// Samples are sized to the worst case exactly: a frame of that size goes out, one byte more
/// is refused with an error naming both sizes (never truncated), on the radio and on ticks.
#[test]
fn frames_up_to_the_bound_go_out_and_larger_ones_are_refused() {
    use hawk_bus::run::OwnService;
    const N: usize = 3;
    let run = RunId::unique("bounds");
    let limits = ipc::TickLimits {
        targets: 3,
        threats: 0,
        max_delay: 0,
    };
    let mut world = ipc::world_port_with(&run, N, &limits).expect("world port");
    let mut agents: Vec<_> = (0..N as u32)
        .map(|i| ipc::agent_port(&run, i, N).expect("agent port"))
        .collect();
    world.wait_for_agents(WAIT).expect("agents connect");
    let bound = ipc::max_radio_frame(N);
    agents[0]
        .send_raw(OwnService::Radio, &vec![0; bound])
        .expect("a frame of the bound fits");
    let refused = agents[0]
        .send_raw(OwnService::Radio, &vec![0; bound + 1])
        .expect_err("one byte more is refused");
    let text = refused.to_string();
    assert!(
        text.contains(&format!("{} bytes", bound + 1)) && text.contains(&format!("{bound}-byte")),
        "{text}"
    );
    // A tick with one track more than the limits allow does not fit its samples.
    let tick = |i: u32, tracks: u32| AgentTick {
        observation: Observation {
            targets: (0..tracks)
                .map(|j| Track {
                    id: u32::MAX - j,
                    pos: [1.0e300; 3],
                    vel: [1.0e300; 3],
                })
                .collect(),
            ..observation(0, i)
        },
        deliver_from: vec![],
        late: vec![],
        stop: false,
    };
    let fits: Vec<_> = (0..N as u32).map(|i| tick(i, 3)).collect();
    world.publish(&fits).expect("ticks within the limits");
    let too_big: Vec<_> = (0..N as u32).map(|i| tick(i, 4)).collect();
    let refused = world
        .publish(&too_big)
        .expect_err("a tick beyond the limits");
    assert!(refused.to_string().contains("exceeds"), "{refused}");
    drop(agents);
    drop(world);
    assert_clean(&run);
}

/// Only agent 0 of two connects: the world's wait ends at its timeout and names agent 1.
#[test]
fn a_wait_that_times_out_names_the_agents_missing() {
    let run = RunId::unique("missing");
    let mut world = ipc::world_port(&run, 2).expect("world port");
    let a0 = ipc::agent_port(&run, 0, 2).expect("agent 0");
    let err = world
        .wait_for_agents(Duration::from_millis(300))
        .expect_err("agent 1 never comes");
    assert!(
        err.to_string().contains("agents [1] had not connected"),
        "{err}"
    );
    drop(a0);
    drop(world);
    assert_clean(&run);
}

const DYING_AGENT_RUN: &str = "HAWK_TEST_DYING_AGENT_RUN";

/// The child process of `an_agent_that_dies_before_connecting_stops_the_start_at_once`: the
/// node of agent 1, then an abort (no clean-up), as a crash during start-up leaves it.
#[test]
#[ignore = "the child of an_agent_that_dies_before_connecting_stops_the_start_at_once"]
fn dying_agent_child() {
    let Ok(id) = std::env::var(DYING_AGENT_RUN) else {
        return;
    };
    let run = RunId::new(&id).unwrap();
    let config = ipc::run_config(&run).unwrap();
    let _node = iceoryx2::prelude::NodeBuilder::new()
        .config(&config)
        .name(&iceoryx2::prelude::NodeName::new("hawk-agent-1").unwrap())
        .create::<iceoryx2::prelude::ipc::Service>()
        .unwrap();
    std::process::abort();
}

/// An agent process that dies before it has its ports fails the world's wait at once, naming
/// it, instead of leaving the world to wait out its timeout.
#[test]
fn an_agent_that_dies_before_connecting_stops_the_start_at_once() {
    let run = RunId::unique("dying");
    let mut world = ipc::world_port(&run, 2).expect("world port");
    let a0 = ipc::agent_port(&run, 0, 2).expect("agent 0");
    let child = std::process::Command::new(std::env::current_exe().unwrap())
        // The test's path in this binary: its module, then its name.
        .args([
            "--ignored",
            "--exact",
            "ipc_lockstep::dying_agent_child",
            "--nocapture",
        ])
        .env(DYING_AGENT_RUN, run.as_str())
        .output()
        .expect("child test process");
    assert!(!child.status.success(), "the child aborts: {child:?}");
    assert_eq!(ipc::dead_node_names(&run).unwrap(), vec!["hawk-agent-1"]);
    // A generous timeout: the wait must end long before it, on the dead node.
    let err = world
        .wait_for_agents(Duration::from_secs(60))
        .expect_err("agent 1 is dead");
    assert!(
        err.to_string().contains("[1] died before the run started"),
        "{err}"
    );
    ipc::clean_dead_nodes(&run).unwrap();
    drop(a0);
    drop(world);
    assert_clean(&run);
}
