//! `hawk agent --id i`: one UAV in its own process. It builds its initial state from the
//! seed with the same pure code as the world, then answers ticks until the world says stop
//! or leaves, timing each; then it sends the world its account ([`AgentFinal`]: latency
//! and transport counters). It only ever blocks in the transport's timed event wait.
//!
//! A tick that is not the successor of the last one served means the world played ticks
//! without this agent (a stall, or real-time ticks it fell behind on). The world flew the
//! airframe on meanwhile — straight in lockstep, on the last command in real time — so the
//! agent integrates its own state over the gap the same way, from the same state: its state
//! equals the world's truth again, bit for bit, as the in-process engine's re-synchronised
//! agent does.

use super::args::{seconds, AgentArgs};
use super::child::start_child;
use crate::latency::{peak_rss_kib, record, AgentTimings};
use crate::run::RunError;
use anyhow::{anyhow, bail, Context};
use hawk_agent::decide::Memory;
use hawk_bus::ipc::{self, IpcAgent, RunId};
use hawk_bus::transport::{AgentPort, AgentTick, TransportError};
use hawk_model::dynamics;
use hawk_model::msg::AgentFinal;
use hawk_model::Vec3;
use std::time::{Duration, Instant};

/// How long one wait for a tick lasts before the agent checks that the world still exists.
/// A landed (or lost) UAV gets no more ticks and waits here until the run ends.
const POLL: Duration = Duration::from_secs(1);

/// Why an agent stopped serving.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AgentEnd {
    /// The world's last tick said stop.
    Stopped,
    /// The world left the run cleanly.
    WorldLeft,
}

pub fn agent_main(args: &AgentArgs) -> Result<(), RunError> {
    start_child(&args.child)?;
    let spec = args.child.spec().map_err(RunError::BadInput)?;
    let run = RunId::new(&args.child.run_id).map_err(|e| RunError::BadInput(e.into()))?;
    let init = spec.scenario.initial_state(spec.seed);
    let n = init.uavs.len();
    let id = args.id;
    let Some(initial) = init.uavs.get(id as usize) else {
        return Err(RunError::BadInput(anyhow!("agent id {id} in a run of {n}")));
    };
    let mut mem = Memory::new(spec.agent_config(id, n), *initial);
    let mut port = ipc::agent_port_with(&run, id, n, spec.scenario.faults.max_delay())
        .with_context(|| format!("agent {id}: opening ports"))
        .map_err(RunError::Runtime)?;
    let hold = args.child.realtime_speed.is_some();
    let mut timings = AgentTimings::default();
    serve(
        &mut port,
        &mut mem,
        &mut timings,
        hold,
        &run,
        seconds(args.startup_timeout),
    )
    .with_context(|| format!("agent {id}"))
    .map_err(RunError::Runtime)?;
    // The world may have gone already; an account nobody reads is no failure.
    let _ = port.send_final(&final_account(&port, &timings));
    Ok(())
}

/// This agent's end-of-run account.
pub fn final_account(port: &IpcAgent, timings: &AgentTimings) -> AgentFinal {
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

fn world_alive(run: &RunId) -> bool {
    ipc::alive_node_names(run).is_ok_and(|names| names.iter().any(|n| n == "hawk-world"))
}

/// Answers ticks: decide, integrate the own dynamics, send report and peer message. `hold`:
/// the world flies missed ticks on the last command (real time), else straight.
pub fn serve(
    port: &mut IpcAgent,
    mem: &mut Memory,
    timings: &mut AgentTimings,
    hold: bool,
    run: &RunId,
    startup_timeout: Duration,
) -> anyhow::Result<AgentEnd> {
    let started = Instant::now();
    let mut served = 0u64;
    let mut last: Option<(u64, Vec3)> = None;
    // Reused from tick to tick, like the peer message's tables (`Memory::recycle`): serving a
    // tick allocates nothing.
    let mut tick = AgentTick::default();
    let mut inbox = Vec::new();
    loop {
        match port.next_into(POLL, &mut tick, &mut inbox) {
            Ok(()) => {
                let observed = Instant::now();
                let k = tick.observation.tick;
                let expected = last.map_or(0, |(prev, _)| prev.saturating_add(1));
                let u = match last {
                    Some((_, u)) if hold => u,
                    _ => Vec3::zeros(),
                };
                for _ in expected..k {
                    mem.state = dynamics::step(&mem.state, &u, mem.cfg.dt, &mem.cfg.params);
                }
                let (report, peer) = timings.tick(&tick.observation, &inbox, mem);
                port.send(&report, &peer)?;
                record(&mut timings.observe_to_publish, observed.elapsed());
                mem.recycle(peer);
                last = Some((k, Vec3::from(report.telemetry.u)));
                served += 1;
                if tick.stop {
                    return Ok(AgentEnd::Stopped);
                }
            }
            Err(TransportError::Closed) => return Ok(AgentEnd::WorldLeft),
            Err(TransportError::Timeout(_)) => {
                let rejected = &port.stats().rejected;
                if rejected.contains_key("version") {
                    bail!("protocol version mismatch: ticks from the world were rejected ({rejected:?})");
                }
                if world_alive(run) {
                    continue;
                }
                // Before tick 0 the world may simply not have started yet.
                if served == 0 && started.elapsed() < startup_timeout {
                    continue;
                }
                bail!("the world is gone (after {served} ticks, rejected frames: {rejected:?})");
            }
            Err(e) => return Err(e.into()),
        }
    }
}
