//! The iceoryx2 side of the process runtime: the [`WorldLink`] and [`AgentLink`] of a run
//! whose processes share one host's memory ([`hawk_bus::ipc`]).

use super::agent::{AgentLink, Joined};
use super::setup::{seconds, RunSetup};
use super::world::{Roster, WorldLink, WorldPlan};
use crate::error::{Classify, Failure};
use anyhow::{anyhow, Context};
use hawk_bus::ipc::{self, IpcAgent, IpcWorld};
use hawk_bus::run::RunId;

/// The limits the tick samples of a run are sized for.
pub fn tick_limits(spec: &hawk_engine::RunSpec) -> ipc::TickLimits {
    ipc::TickLimits {
        targets: spec.scenario.n_targets,
        threats: spec.scenario.n_threats,
        max_delay: spec.scenario.faults.max_delay(),
    }
}

/// The world's link over iceoryx2; the launcher started the agents and knows their pids.
pub struct IpcWorldLink {
    /// Agent i's process id at index i.
    pub agent_pids: Vec<u32>,
}

impl WorldLink for IpcWorldLink {
    type Port = IpcWorld;
    const NAME: &'static str = "iceoryx2";

    fn open(self, plan: &WorldPlan, run: &RunId) -> Result<(IpcWorld, Roster), Failure> {
        let n = plan.spec.scenario.n_uavs;
        if self.agent_pids.len() != n {
            return Err(Failure::BadInput(anyhow!(
                "{} agent pids for {n} UAVs",
                self.agent_pids.len()
            )));
        }
        let mut port = ipc::world_port_with(run, n, &tick_limits(&plan.spec))
            .context("opening the world's ports")
            .runtime()?;
        port.wait_for_agents(seconds(plan.duties.ready_timeout))
            .context("waiting for every agent to connect")
            .runtime()?;
        let roster = Roster {
            pids: self.agent_pids,
            hosts: Vec::new(),
            threads: false,
            #[cfg(feature = "zenoh")]
            remote: None,
        };
        Ok((port, roster))
    }
}

/// An agent's link over iceoryx2: the run comes from the launcher's run file.
pub struct IpcAgentLink {
    /// The run.
    pub setup: RunSetup,
}

impl AgentLink for IpcAgentLink {
    type Port = IpcAgent;

    fn connect(self, id: u32) -> Result<Joined<IpcAgent>, Failure> {
        let spec = self.setup.spec().bad_input()?;
        let run = self.setup.run().bad_input()?;
        let n = spec.scenario.n_uavs;
        let port = ipc::agent_port_with(&run, id, n, spec.scenario.faults.max_delay())
            .with_context(|| format!("agent {id}: opening ports"))
            .runtime()?;
        Ok(Joined {
            setup: self.setup,
            spec,
            port,
        })
    }
}
