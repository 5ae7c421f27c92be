//! `hawk agent --id i`: one UAV in its own process. It builds its initial state from the
//! seed with the same pure code as the world, then answers ticks with the one agent step
//! ([`AgentStep`], which also re-syncs over ticks the world played without it) until the
//! world says stop or leaves; then it sends the world its account ([`AgentFinal`]: latency
//! and transport counters). It only ever blocks in the transport's timed event wait.

use super::args::{seconds, AgentArgs};
use super::child::start_child;
use crate::engine::step::AgentStep;
use crate::error::{Classify, Failure};
use crate::latency::{peak_rss_kib, AgentTimings};
use anyhow::{anyhow, bail, Context};
use hawk_agent::decide::Memory;
use hawk_bus::ipc::{self, RunId};
use hawk_bus::transport::{AgentPort, AgentTick, ProcessAgent, TransportError};
use hawk_model::msg::AgentFinal;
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

/// `hawk agent`: plays one UAV's agent process until the world stops the run or leaves it.
pub fn agent_main(args: &AgentArgs) -> Result<(), Failure> {
    start_child(&args.child)?;
    let spec = args.child.spec().bad_input()?;
    let run = RunId::new(&args.child.run_id).bad_input()?;
    let init = spec.scenario.initial_state(spec.seed);
    let n = init.uavs.len();
    let id = args.id;
    let Some(initial) = init.uavs.get(id as usize) else {
        return Err(Failure::BadInput(anyhow!("agent id {id} in a run of {n}")));
    };
    let mem = Memory::new(spec.agent_config(id, n), *initial);
    let mut port = ipc::agent_port_with(&run, id, n, spec.scenario.faults.max_delay())
        .with_context(|| format!("agent {id}: opening ports"))
        .runtime()?;
    let hold = args.child.realtime_speed.is_some();
    let mut step = AgentStep::new(mem, hold, !args.child.no_latency);
    serve(&mut port, &mut step, seconds(args.startup_timeout))
        .with_context(|| format!("agent {id}"))
        .runtime()?;
    let timings = step.timings().cloned().unwrap_or_default();
    // The world may have gone already; an account nobody reads is no failure.
    let _ = port.send_final(&final_account(&port, &timings));
    Ok(())
}

/// This agent's end-of-run account.
pub fn final_account<P: ProcessAgent>(port: &P, timings: &AgentTimings) -> AgentFinal {
    let stats = port.stats();
    let mut account = timings.account(port.id(), peak_rss_kib());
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
pub fn serve<P: AgentPort>(
    port: &mut P,
    step: &mut AgentStep,
    startup_timeout: Duration,
) -> anyhow::Result<AgentEnd> {
    let started = Instant::now();
    let every = liveness_every(step.mem.cfg.n_agents);
    let mut looked: Option<Instant> = None;
    let mut served = 0u64;
    // Reused from tick to tick, like the peer message's tables (`AgentStep::recycle`):
    // serving a tick allocates nothing.
    let mut tick = AgentTick::default();
    let mut inbox = Vec::new();
    loop {
        match port.next_into(POLL, &mut tick, &mut inbox) {
            Ok(()) => {
                let (_, peer) = step.answer(port, &tick, &inbox)?;
                step.recycle(peer);
                served += 1;
                if tick.stop {
                    return Ok(AgentEnd::Stopped);
                }
            }
            Err(TransportError::Closed) => return Ok(AgentEnd::WorldLeft),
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
