//! The contract every process transport keeps, written once over the port traits
//! ([`ProcessWorld`], [`ProcessAgent`]) and run for each transport: iceoryx2, and zenoh with
//! its feature. The world and the agents are ports of the one test thread, each case a run of
//! its own, so the cases go in parallel.
//!
//! An agent process that dies is the process tests' business (its death is seen through the
//! transport's registry or presence, tests/it/multiprocess.rs and tests/it/zenoh.rs); here an
//! agent that left is one whose port was dropped.

use crate::common::{account, peer_message, report};
use hawk_bus::codec;
use hawk_bus::run::OwnService;
use hawk_bus::transport::{
    AgentPort, AgentStats, AgentTick, ProcessAgent, ProcessWorld, TransportError, WorldPort,
};
use hawk_model::msg::{AgentFinal, AgentReport, Observation, PeerMessage};
use std::time::Duration;

/// Long enough for anything that should arrive.
const WAIT: Duration = Duration::from_secs(10);
/// The tick deadline of the cases where an agent does not answer.
const DEADLINE: Duration = Duration::from_millis(300);

/// A transport under test: a connected run of `n` agents.
pub trait Fixture {
    /// The world's side.
    type World: ProcessWorld + RawWorld;
    /// An agent's side.
    type Agent: ProcessAgent + RawAgent;
    /// Opens a run of `n` agents (its name starts with `label`) and waits until the world
    /// has seen every agent.
    fn open(label: &str, n: usize) -> (Self::World, Vec<Self::Agent>);
}

/// The bytes a broken or hostile agent could send, past every check of the port.
pub trait RawAgent {
    /// Publishes `frame` as it is on one of the agent's own channels.
    fn raw(&mut self, to: OwnService, frame: &[u8]) -> Result<(), TransportError>;
}

/// The bytes a world of another build could send.
pub trait RawWorld {
    /// Sends `frames[i]` to agent i as it is.
    fn raw(&mut self, frames: &[Vec<u8>]) -> Result<(), TransportError>;
}

fn tick(k: u64, agent: u32, deliver_from: Vec<u32>) -> AgentTick {
    AgentTick {
        observation: Observation {
            tick: k,
            t: k as f64 * 0.1,
            agent,
            ..Observation::default()
        },
        deliver_from,
        late: vec![],
        stop: false,
    }
}

/// Every agent reads its tick and answers it.
fn answer_all<A: ProcessAgent>(agents: &mut [A], k: u64) {
    for a in agents.iter_mut() {
        let (t, _) = a.next(WAIT).expect("tick");
        assert_eq!(t.observation.tick, k);
        let id = a.id();
        a.send(&report(k, id), &peer_message(k, id)).expect("send");
    }
}

fn reports(k: u64, ids: &[u32]) -> Vec<AgentReport> {
    ids.iter().map(|&i| report(k, i)).collect()
}

/// A frame of another protocol version: `msg` encoded, its version field replaced.
fn foreign<M: codec::Wire>(msg: &M, n: usize) -> Vec<u8> {
    let mut frame = codec::encode(msg, n).unwrap();
    frame[4..8].copy_from_slice(&999u32.to_le_bytes());
    frame
}

/// Lockstep delivery: each agent gets its own tick and exactly the peer messages of tick
/// k − 1 the tick lists, sorted by sender; the world gets the reports of tick k, sorted.
pub fn lockstep_delivery<F: Fixture>() {
    let n = 3;
    let (mut world, mut agents) = F::open("lockstep", n);
    for k in 0..5u64 {
        let ticks: Vec<AgentTick> = (0..n as u32)
            .map(|i| {
                let from = (0..n as u32)
                    .filter(|&s| k > 0 && s != i && (u64::from(s) + k) % 3 != 0)
                    .collect();
                tick(k, i, from)
            })
            .collect();
        world.publish(&ticks).unwrap();
        for (i, a) in agents.iter_mut().enumerate() {
            let (got, inbox) = a.next(WAIT).unwrap();
            assert_eq!(got, ticks[i]);
            let heard: Vec<PeerMessage> = got
                .deliver_from
                .iter()
                .map(|&s| peer_message(k - 1, s))
                .collect();
            assert_eq!(inbox, heard, "agent {i}, tick {k}");
            a.send(&report(k, i as u32), &peer_message(k, i as u32))
                .unwrap();
        }
        assert_eq!(
            world.collect(k, &[0, 1, 2], WAIT).unwrap(),
            reports(k, &[0, 1, 2])
        );
    }
    for a in &agents {
        let s: &AgentStats = a.stats();
        assert!(s.rejected.is_empty() && s.missing_peers == 0, "{s:?}");
    }
}

/// The deadline: a silent agent is waited for no longer than the deadline, the others'
/// reports are there; its report of that tick, sent late, is never taken for a later tick.
pub fn a_silent_agent_costs_the_deadline_only<F: Fixture>() {
    let (mut world, mut agents) = F::open("silent", 2);
    world
        .publish(&[tick(0, 0, vec![]), tick(0, 1, vec![])])
        .unwrap();
    let _ = agents[1].next(WAIT).unwrap();
    let (_, _) = agents[0].next(WAIT).unwrap();
    agents[0].send(&report(0, 0), &peer_message(0, 0)).unwrap();
    assert_eq!(
        world.collect(0, &[0, 1], DEADLINE).unwrap(),
        reports(0, &[0])
    );
    // Agent 1 answers tick 0 after its deadline, then both answer tick 1.
    agents[1].send(&report(0, 1), &peer_message(0, 1)).unwrap();
    world
        .publish(&[tick(1, 0, vec![1]), tick(1, 1, vec![0])])
        .unwrap();
    answer_all(&mut agents, 1);
    assert_eq!(
        world.collect(1, &[0, 1], WAIT).unwrap(),
        reports(1, &[0, 1])
    );
}

/// An agent that left (its port dropped) costs the deadline of one tick; the others fly on.
pub fn an_agent_that_left_does_not_stop_the_run<F: Fixture>() {
    let (mut world, mut agents) = F::open("left", 3);
    drop(agents.pop());
    let ticks: Vec<AgentTick> = (0..3).map(|i| tick(0, i, vec![])).collect();
    world.publish(&ticks).unwrap();
    answer_all(&mut agents, 0);
    assert_eq!(
        world.collect(0, &[0, 1, 2], DEADLINE).unwrap(),
        reports(0, &[0, 1])
    );
    world
        .publish(&[tick(1, 0, vec![1]), tick(1, 1, vec![0])])
        .unwrap();
    answer_all(&mut agents, 1);
    assert_eq!(
        world.collect(1, &[0, 1], WAIT).unwrap(),
        reports(1, &[0, 1])
    );
}

/// Frames of another protocol version are refused on both sides, counted, and a wait that
/// got nothing else says which version it saw.
pub fn another_version_is_refused<F: Fixture>() {
    let n = 2;
    let (mut world, mut agents) = F::open("version", n);
    world
        .publish(&[tick(0, 0, vec![]), tick(0, 1, vec![])])
        .unwrap();
    for a in agents.iter_mut() {
        let _ = a.next(WAIT).unwrap();
    }
    agents[0]
        .raw(OwnService::Report, &foreign(&report(0, 0), n))
        .unwrap();
    agents[1].send(&report(0, 1), &peer_message(0, 1)).unwrap();
    // A wait that ends short of what it awaited, with frames of another version seen,
    // says so rather than time out silently.
    match world.collect(0, &[0, 1], DEADLINE) {
        Err(TransportError::VersionMismatch { found: 999, .. }) => {}
        other => panic!("expected a version mismatch, got {other:?}"),
    }
    assert_eq!(
        world.stats().rejected.get("version"),
        Some(&1),
        "{:?}",
        world.stats()
    );
    let frames: Vec<Vec<u8>> = (0..n as u32)
        .map(|i| foreign(&tick(1, i, vec![]), n))
        .collect();
    world.raw(&frames).unwrap();
    match agents[0].next(DEADLINE) {
        Err(TransportError::VersionMismatch { found: 999, .. }) => {}
        other => panic!("expected a version mismatch, got {other:?}"),
    }
}

/// An agent speaks only as itself: its port refuses to send another's report, and the world
/// refuses another's report on its channel (counted), leaving the agent's slot empty.
pub fn an_agent_speaks_only_as_itself<F: Fixture>() {
    let n = 3;
    let (mut world, mut agents) = F::open("impostor", n);
    let ticks: Vec<AgentTick> = (0..n as u32).map(|i| tick(0, i, vec![])).collect();
    world.publish(&ticks).unwrap();
    for a in agents.iter_mut() {
        let _ = a.next(WAIT).unwrap();
    }
    match agents[1].send(&report(0, 2), &peer_message(0, 1)) {
        Err(TransportError::NotOwn { id: 1, claimed: 2 }) => {}
        other => panic!("agent 1 sent as agent 2: {other:?}"),
    }
    agents[1]
        .raw(
            OwnService::Report,
            &codec::encode(&report(0, 2), n).unwrap(),
        )
        .unwrap();
    for i in [0, 2] {
        agents[i as usize]
            .send(&report(0, i), &peer_message(0, i))
            .unwrap();
    }
    assert_eq!(
        world.collect(0, &[0, 1, 2], DEADLINE).unwrap(),
        reports(0, &[0, 2])
    );
    assert_eq!(
        world.stats().rejected.get("impostor"),
        Some(&1),
        "{:?}",
        world.stats()
    );
}

/// Copies of an agent's old reports that land behind its report of the tick being collected
/// (a replay by another session on the router) are counted stale and do not push that report
/// out of what the world keeps between collects: the world does not wait its deadline for a
/// report it has. Over zenoh only: an iceoryx2 report service has one publisher, the agent's
/// own, and an honest agent reports its ticks in order, so its subscriber's bounded buffer
/// (safe overflow drops the oldest) only ever drops what is older.
#[cfg(feature = "zenoh")]
pub fn old_reports_behind_the_current_one_do_not_push_it_out<F: Fixture>() {
    let (mut world, mut agents) = F::open("replayed", 2);
    for k in 0..2u64 {
        world
            .publish(&[tick(k, 0, vec![]), tick(k, 1, vec![])])
            .unwrap();
        answer_all(&mut agents, k);
        assert_eq!(
            world.collect(k, &[0, 1], WAIT).unwrap(),
            reports(k, &[0, 1])
        );
    }
    world
        .publish(&[tick(2, 0, vec![]), tick(2, 1, vec![])])
        .unwrap();
    answer_all(&mut agents, 2);
    let old = codec::encode(&report(1, 0), 2).unwrap();
    for _ in 0..8 {
        agents[0].raw(OwnService::Report, &old).unwrap();
    }
    // Everything in before the world looks: the copies arrive in one batch with the report.
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(
        world.collect(2, &[0, 1], DEADLINE).unwrap(),
        reports(2, &[0, 1]),
        "{:?}",
        world.stats()
    );
    assert!(world.stats().stale_reports >= 8, "{:?}", world.stats());
}

/// The end of the run: every agent waiting sees it, and each agent's account, and only its
/// own, reaches the world.
pub fn the_end_of_the_run_brings_the_accounts<F: Fixture>() {
    let (mut world, mut agents) = F::open("end", 2);
    world
        .publish(&[tick(0, 0, vec![]), tick(0, 1, vec![])])
        .unwrap();
    answer_all(&mut agents, 0);
    assert_eq!(
        world.collect(0, &[0, 1], WAIT).unwrap(),
        reports(0, &[0, 1])
    );
    world.end_ticks();
    for a in agents.iter_mut() {
        match a.next(WAIT) {
            Err(TransportError::Closed) => {}
            other => panic!("agent {} after the last tick: {other:?}", a.id()),
        }
    }
    assert!(matches!(
        agents[0].send_final(&account(1)),
        Err(TransportError::NotOwn { id: 0, claimed: 1 })
    ));
    for a in agents.iter_mut() {
        let id = a.id();
        a.send_final(&account(id)).unwrap();
    }
    let finals: Vec<AgentFinal> = world.collect_finals(&[0, 1], WAIT).unwrap();
    assert_eq!(finals, vec![account(0), account(1)]);
}

/// The raw sends of a transport's ports (`send_raw`, `publish_raw`: every transport has them,
/// for the floor and the tests) as [`RawAgent`] and [`RawWorld`].
macro_rules! raw_ports {
    ($world:ty, $agent:ty) => {
        impl RawAgent for $agent {
            fn raw(&mut self, to: OwnService, frame: &[u8]) -> Result<(), TransportError> {
                self.send_raw(to, frame)
            }
        }

        impl RawWorld for $world {
            fn raw(&mut self, frames: &[Vec<u8>]) -> Result<(), TransportError> {
                self.publish_raw(frames)
            }
        }
    };
}

/// Runs every case of the contract for one fixture.
macro_rules! contract {
    ($module:ident, $fixture:ty) => {
        mod $module {
            use super::*;
            #[test]
            fn lockstep_delivery() {
                super::lockstep_delivery::<$fixture>();
            }
            #[test]
            fn a_silent_agent_costs_the_deadline_only() {
                super::a_silent_agent_costs_the_deadline_only::<$fixture>();
            }
            #[test]
            fn an_agent_that_left_does_not_stop_the_run() {
                super::an_agent_that_left_does_not_stop_the_run::<$fixture>();
            }
            #[test]
            fn another_version_is_refused() {
                super::another_version_is_refused::<$fixture>();
            }
            #[test]
            fn an_agent_speaks_only_as_itself() {
                super::an_agent_speaks_only_as_itself::<$fixture>();
            }
            #[test]
            fn the_end_of_the_run_brings_the_accounts() {
                super::the_end_of_the_run_brings_the_accounts::<$fixture>();
            }
        }
    };
}

mod over_iceoryx2 {
    use super::*;
    use hawk_bus::ipc::{self, IpcAgent, IpcWorld};
    use hawk_bus::run::RunId;

    pub struct Iceoryx2;

    impl Fixture for Iceoryx2 {
        type World = IpcWorld;
        type Agent = IpcAgent;
        fn open(label: &str, n: usize) -> (IpcWorld, Vec<IpcAgent>) {
            let run = RunId::unique(label);
            let mut world = ipc::world_port(&run, n).expect("world port");
            let agents = (0..n as u32)
                .map(|i| ipc::agent_port(&run, i, n).expect("agent port"))
                .collect();
            world.wait_for_agents(WAIT).expect("every agent connected");
            (world, agents)
        }
    }

    raw_ports!(IpcWorld, IpcAgent);

    contract!(keeps, Iceoryx2);
}

#[cfg(feature = "zenoh")]
mod over_zenoh {
    use super::*;
    use hawk_bus::zenoh::{join, Endpoint, JoinRequest, Link, Setup, ZenohAgent, ZenohWorld};

    pub struct Zenoh;

    fn free_endpoint() -> Endpoint {
        let probe = std::net::TcpListener::bind(("127.0.0.1", 0)).unwrap();
        let port = probe.local_addr().unwrap().port();
        drop(probe);
        Endpoint::parse(&format!("tcp/127.0.0.1:{port}")).unwrap()
    }

    impl Fixture for Zenoh {
        type World = ZenohWorld;
        type Agent = ZenohAgent;
        fn open(label: &str, n: usize) -> (ZenohWorld, Vec<ZenohAgent>) {
            let endpoint = free_endpoint();
            let setup = Setup {
                run: hawk_bus::run::RunId::unique(label).to_string(),
                protocol: hawk_model::msg::PROTOCOL_VERSION,
                n_agents: n,
                max_delay: 0,
                payload: String::new(),
                proof: None,
            };
            let mut world = ZenohWorld::listen(&endpoint, setup, Link::new(None)).expect("listen");
            let agents = (0..n as u32)
                .map(|i| {
                    let request = JoinRequest::new(i, None, "contract".to_owned());
                    let joined = join(&endpoint, &request, WAIT, &Link::new(None)).expect("join");
                    ZenohAgent::open(joined, i, None).expect("agent port")
                })
                .collect();
            world.wait_for_agents(WAIT).expect("every agent joined");
            (world, agents)
        }
    }

    raw_ports!(ZenohWorld, ZenohAgent);

    contract!(keeps, Zenoh);

    #[test]
    fn old_reports_behind_the_current_one_do_not_push_it_out() {
        super::old_reports_behind_the_current_one_do_not_push_it_out::<Zenoh>();
    }
}

/// The suite has teeth: an agent port that skips the own-id check (it sends whatever it is
/// given, as raw frames) breaks [`an_agent_speaks_only_as_itself`], and the case says so.
mod mutant {
    use super::over_iceoryx2::Iceoryx2;
    use super::*;

    /// An agent port that sends any report and peer message, whoever they claim to be from.
    pub struct Unchecked<A> {
        port: A,
        n: usize,
    }

    impl<A: ProcessAgent + RawAgent> AgentPort for Unchecked<A> {
        fn next_into(
            &mut self,
            timeout: Duration,
            tick: &mut AgentTick,
            inbox: &mut Vec<PeerMessage>,
        ) -> Result<(), TransportError> {
            self.port.next_into(timeout, tick, inbox)
        }
        fn send(&mut self, report: &AgentReport, peer: &PeerMessage) -> Result<(), TransportError> {
            // No own-id check: the rule the mutant breaks.
            let n = self.n;
            self.port
                .raw(OwnService::Radio, &codec::encode(peer, n).unwrap())?;
            self.port
                .raw(OwnService::Report, &codec::encode(report, n).unwrap())
        }
    }

    impl<A: ProcessAgent + RawAgent> ProcessAgent for Unchecked<A> {
        fn id(&self) -> u32 {
            self.port.id()
        }
        fn stats(&self) -> &AgentStats {
            self.port.stats()
        }
        fn send_final(&mut self, account: &AgentFinal) -> Result<(), TransportError> {
            self.port.send_final(account)
        }
    }

    impl<A: RawAgent> RawAgent for Unchecked<A> {
        fn raw(&mut self, to: OwnService, frame: &[u8]) -> Result<(), TransportError> {
            self.port.raw(to, frame)
        }
    }

    struct Mutant;

    impl Fixture for Mutant {
        type World = <Iceoryx2 as Fixture>::World;
        type Agent = Unchecked<<Iceoryx2 as Fixture>::Agent>;
        fn open(label: &str, n: usize) -> (Self::World, Vec<Self::Agent>) {
            let (world, agents) = Iceoryx2::open(label, n);
            let agents = agents
                .into_iter()
                .map(|port| Unchecked { port, n })
                .collect();
            (world, agents)
        }
    }

    #[test]
    fn the_contract_fails_a_port_that_lets_an_agent_speak_as_another() {
        let caught = std::panic::catch_unwind(an_agent_speaks_only_as_itself::<Mutant>);
        let message = caught.expect_err("the mutant passed the contract");
        let text = message
            .downcast_ref::<String>()
            .cloned()
            .unwrap_or_default();
        assert!(text.contains("agent 1 sent as agent 2"), "{text}");
    }
}
