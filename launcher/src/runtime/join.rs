//! `hawk agent --connect tcp/ADDR:PORT --id I`: one UAV's agent joining a world over zenoh,
//! on the world's host or any other. It is sent the run by the world (the effective
//! scenario, seed, method, duration), builds its initial state from the seed with the same
//! pure code as the world, and serves ticks with the one agent step, as an iceoryx2 agent.

use super::agent::{final_account, serve, AgentEnd};
use super::args::{host_name, seconds, JoinArgs};
use super::child::tie_to_parent;
use super::setup::RunSetup;
use crate::engine::step::AgentStep;
use crate::error::{Classify, Failure};
use crate::latency::AgentTimings;
use anyhow::{anyhow, Context};
use hawk_agent::decide::Memory;
use hawk_bus::ipc::RunId;
use hawk_bus::zenoh::{join, Endpoint, JoinError, JoinRequest, ZenohAgent};
use nix::sys::signal::{raise, Signal};

/// Runs `hawk agent` until the world stops the run or leaves it.
pub fn join_main(args: &JoinArgs) -> Result<(), Failure> {
    if let Some(parent) = args.parent {
        tie_to_parent(parent)?;
    }
    let id = args.id;
    let endpoint = Endpoint::parse(&args.connect)
        .map_err(|e| anyhow!("--connect {e}"))
        .bad_input()?;
    if let Some(run) = &args.run_id {
        RunId::new(run).bad_input()?;
    }
    let host = args.as_host.clone().unwrap_or_else(host_name);
    let request = JoinRequest::new(id, args.run_id.clone(), host);
    let joined = match join(&endpoint, &request, seconds(args.startup_timeout)) {
        Ok(joined) => joined,
        Err(e @ JoinError::Unreachable(_)) => {
            return Err(Failure::Runtime(anyhow!("agent {id}: {e}")))
        }
        Err(e) => return Err(Failure::BadInput(anyhow!("agent {id}: {e}"))),
    };
    let setup = RunSetup::from_json(&joined.setup.payload).bad_input()?;
    let spec = setup.spec().bad_input()?;
    let init = spec.scenario.initial_state(spec.seed);
    let n = init.uavs.len();
    if n != joined.setup.n_agents {
        return Err(Failure::BadInput(anyhow!(
            "agent {id}: the world's scenario has {n} UAVs but its run {}",
            joined.setup.n_agents
        )));
    }
    let Some(initial) = init.uavs.get(id as usize) else {
        return Err(Failure::BadInput(anyhow!("agent id {id} in a run of {n}")));
    };
    let mem = Memory::new(spec.agent_config(id, n), *initial);
    let mut port = ZenohAgent::open(joined.session, &joined.setup, id)
        .with_context(|| format!("agent {id}: opening ports"))
        .runtime()?;
    let mut step = AgentStep::new(mem, setup.realtime_speed.is_some(), !setup.no_latency);
    let end = serve(&mut port, &mut step, seconds(args.startup_timeout))
        .with_context(|| format!("agent {id}"))
        .runtime()?;
    if end == AgentEnd::Killed {
        // A scheduled kill: die as a SIGKILLed process does, at once and without an account.
        let _ = raise(Signal::SIGKILL);
        return Err(Failure::Runtime(anyhow!("agent {id}: killed")));
    }
    let timings = step
        .timings()
        .cloned()
        .unwrap_or_else(AgentTimings::default);
    // The world may have gone already; an account nobody reads is no failure.
    let _ = port.send_final(&final_account(&port, &timings));
    Ok(())
}
