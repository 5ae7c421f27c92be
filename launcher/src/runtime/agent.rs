//! `hawk agent --id i`: one UAV in its own process. It builds its initial state from the
//! seed with the same pure code as the world, then answers ticks until the world says stop
//! or leaves. It only ever blocks in the transport's timed event wait.

use super::args::{seconds, AgentArgs};
use super::child::start_child;
use crate::run::RunError;
use anyhow::{anyhow, bail, Context};
use hawk_agent::decide::{tick as agent_tick, Memory};
use hawk_bus::ipc::{self, IpcAgent, RunId};
use hawk_bus::transport::{AgentPort, TransportError};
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
    let mut port = ipc::agent_port(&run, id, n)
        .with_context(|| format!("agent {id}: opening ports"))
        .map_err(RunError::Runtime)?;
    serve(&mut port, &mut mem, &run, seconds(args.startup_timeout))
        .with_context(|| format!("agent {id}"))
        .map_err(RunError::Runtime)?;
    Ok(())
}

fn world_alive(run: &RunId) -> bool {
    ipc::alive_node_names(run).is_ok_and(|names| names.iter().any(|n| n == "hawk-world"))
}

/// Answers ticks: decide, integrate the own dynamics, send report and peer message.
pub fn serve(
    port: &mut IpcAgent,
    mem: &mut Memory,
    run: &RunId,
    startup_timeout: Duration,
) -> anyhow::Result<AgentEnd> {
    let started = Instant::now();
    let mut served = 0u64;
    loop {
        match port.next(POLL) {
            Ok((tick, inbox)) => {
                let (report, peer) = agent_tick(&tick.observation, &inbox, mem);
                port.send(&report, &peer)?;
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
