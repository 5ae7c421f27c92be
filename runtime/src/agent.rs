//! One UAV in its own process, over any transport (an [`AgentLink`]). It builds its initial state from the
//! seed with the same pure code as the world, then answers ticks with the one agent step
//! ([`AgentStep`], which also re-syncs over ticks the world played without it) until the
//! world says stop or leaves; then it sends the world its account ([`AgentFinal`]: latency
//! and transport counters). It only ever blocks in the transport's timed event wait.

use super::setup::RunSetup;
use crate::error::{Classify, Failure};
use crate::process::raise_open_files;
use anyhow::{anyhow, bail, Context};
use hawk_agent::decide::Memory;
use hawk_bus::transport::{AgentPort, AgentTick, ProcessAgent, TransportError};
use hawk_engine::latency::AgentTimings;
use hawk_engine::meter::{peak_rss_kib, CpuMeter};
use hawk_engine::step::AgentStep;
use hawk_engine::RunSpec;
use hawk_model::msg::{AgentFinal, ProcessCpu};
use nix::sys::signal::{raise, Signal};
use std::time::{Duration, Instant};

/// How long one wait for a tick lasts before the agent checks that the world still exists.
/// A landed (or lost) UAV gets no more ticks and waits here until the run ends.
const POLL: Duration = Duration::from_secs(1);

/// How often, at most, an agent waiting for a tick asks iceoryx2 whether the world is still
/// there: each look lists (and reads the files of) every node of the run, so N agents
/// looking every [`POLL`] cost O(N²) a second — at N = 256, where a tick takes seconds, 3 s of
/// CPU a tick, which made the ticks slower still. Every [`POLL`] up to 32 agents, then
/// proportionally less often (8 s at N = 256; the launcher stops every agent of a run whose
/// world died anyway).
fn liveness_every(n: usize) -> Duration {
    POLL.saturating_mul(u32::try_from(n.div_ceil(32)).unwrap_or(u32::MAX).max(1))
}

/// Why an agent stopped serving.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AgentEnd {
    /// The world's last tick said stop.
    Stopped,
    /// The world left the run cleanly.
    WorldLeft,
    /// The world ordered this agent's death (a scheduled kill over zenoh): the process must
    /// end at once, as a SIGKILLed one.
    Killed,
}

/// What an agent learns when it connects to its run: the run, the spec built from it, and
/// its side of the transport.
pub struct Joined<P> {
    /// The run, as the launcher or the world described it.
    pub setup: RunSetup,
    /// The run spec built from it.
    pub spec: RunSpec,
    /// The agent's side of the transport.
    pub port: P,
}

/// The transport between an agent process and its world, as the one agent entry
/// ([`agent_main`]) uses it: learn the run and open the agent's side.
pub trait AgentLink {
    /// The agent's side of the transport.
    type Port: ProcessAgent;
    /// Connects agent `id` to its run.
    fn connect(self, id: u32) -> Result<Joined<Self::Port>, Failure>;
}

/// One UAV's agent process, over any transport: plays it until the world stops the run or
/// leaves it, then sends the world its account. A scheduled kill the world orders over the
/// transport ends the process as a SIGKILL would, at once and without an account.
pub fn agent_main<L: AgentLink>(
    link: L,
    id: u32,
    startup_timeout: Duration,
) -> Result<(), Failure> {
    raise_open_files();
    let Joined {
        setup,
        spec,
        mut port,
    } = link.connect(id)?;
    let init = spec.scenario.initial_state(spec.seed);
    let n = init.uavs.len();
    let Some(initial) = init.uavs.get(id as usize) else {
        return Err(Failure::BadInput(anyhow!("agent id {id} in a run of {n}")));
    };
    let mem = Memory::new(spec.agent_config(id, n), *initial);
    let mut step = AgentStep::new(mem, setup.realtime_speed.is_some(), !setup.no_latency);
    let mut cpu = None;
    let end = serve(&mut port, &mut step, startup_timeout, &mut cpu)
        .with_context(|| format!("agent {id}"))
        .runtime()?;
    if end == AgentEnd::Killed {
        let _ = raise(Signal::SIGKILL);
        return Err(Failure::Runtime(anyhow!("agent {id}: killed")));
    }
    let timings = step.timings().cloned().unwrap_or_default();
    // The world may have gone already; an account nobody reads is no failure.
    let _ = port.send_final(&final_account(&port, &timings, cpu));
    Ok(())
}

/// This agent's end-of-run account, with its process's CPU time over the ticks it served.
pub fn final_account<P: ProcessAgent>(
    port: &P,
    timings: &AgentTimings,
    cpu: Option<ProcessCpu>,
) -> AgentFinal {
    let stats = port.stats();
    let mut account = timings.account(port.id(), peak_rss_kib());
    account.cpu = cpu;
    account.rejected = stats
        .rejected
        .iter()
        .map(|(cause, n)| ((*cause).to_owned(), *n))
        .collect();
    account.skipped_ticks = stats.skipped_ticks;
    account.missing_peers = stats.missing_peers;
    account.lost_wakeups = stats.lost_wakeups;
    account
}

/// Answers ticks with `step` until the world says stop or leaves. Gives up when the world
/// is gone (after `startup_timeout` before the first tick) or speaks another protocol.
/// `cpu` gets this process's CPU time (every thread) from its first tick to its last.
pub fn serve<P: AgentPort>(
    port: &mut P,
    step: &mut AgentStep,
    startup_timeout: Duration,
    cpu: &mut Option<ProcessCpu>,
) -> anyhow::Result<AgentEnd> {
    let started = Instant::now();
    let every = liveness_every(step.mem.cfg.n_agents);
    let mut looked: Option<Instant> = None;
    let mut served = 0u64;
    let mut meter: Option<CpuMeter> = None;
    let mut account = |meter: &Option<CpuMeter>, served: u64| {
        *cpu = meter
            .as_ref()
            .and_then(CpuMeter::finish)
            .map(|used| ProcessCpu {
                ns: used.own_ns,
                ticks: served,
            });
    };
    // Reused from tick to tick, like the peer message's tables (`AgentStep::recycle`):
    // serving a tick allocates nothing.
    let mut tick = AgentTick::default();
    let mut inbox = Vec::new();
    loop {
        match port.next_into(POLL, &mut tick, &mut inbox) {
            Ok(()) => {
                if meter.is_none() {
                    meter = Some(CpuMeter::start_all_threads(&[]));
                }
                let (_, peer) = step.answer(port, &tick, &inbox)?;
                step.recycle(peer);
                served += 1;
                if tick.stop {
                    account(&meter, served);
                    return Ok(AgentEnd::Stopped);
                }
            }
            Err(TransportError::Closed) => {
                account(&meter, served);
                return Ok(AgentEnd::WorldLeft);
            }
            Err(TransportError::Killed) => return Ok(AgentEnd::Killed),
            Err(TransportError::Timeout(_)) => {
                if looked.is_some_and(|at| at.elapsed() < every) {
                    continue;
                }
                looked = Some(Instant::now());
                if port.world_alive() {
                    continue;
                }
                // Before tick 0 the world may simply not have started yet.
                if served == 0 && started.elapsed() < startup_timeout {
                    continue;
                }
                bail!("the world is gone (after {served} ticks)");
            }
            Err(e) => return Err(e.into()),
        }
    }
}
