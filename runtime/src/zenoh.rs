//! The zenoh side of the process runtime: the [`WorldLink`] and [`AgentLink`] of a run whose
//! agents join the world over TCP, from its host or others ([`hawk_bus::zenoh`]). An agent
//! learns the run from the world's join answer, which carries the same [`RunSetup`] a local
//! child reads from its run file.

use super::agent::{AgentLink, Joined};
use super::setup::{seconds, RunSetup};
use super::world::{Roster, WorldLink, WorldPlan};
use crate::error::{Classify, Failure};
use anyhow::{anyhow, Context};
use hawk_bus::run::RunId;
use hawk_bus::zenoh::{join, Endpoint, JoinError, JoinRequest, Setup, ZenohAgent, ZenohWorld};
use std::time::Duration;

/// The world's link over zenoh: a router on `endpoint` that admits the run's agents.
pub struct ZenohWorldLink {
    /// Where to listen.
    pub endpoint: Endpoint,
    /// Tell the user, on stderr, how agents join and when all have (a world started by hand).
    pub announce: bool,
}

impl WorldLink for ZenohWorldLink {
    type Port = ZenohWorld;
    const NAME: &'static str = "zenoh";

    fn open(self, plan: &WorldPlan, run: &RunId) -> Result<(ZenohWorld, Roster), Failure> {
        let endpoint = self.endpoint;
        let n = plan.spec.scenario.n_uavs;
        let setup = Setup {
            run: run.to_string(),
            protocol: plan.setup.protocol,
            n_agents: n,
            max_delay: plan.spec.scenario.faults.max_delay(),
            payload: plan.setup.to_json().bad_input()?,
        };
        let mut port = ZenohWorld::listen(&endpoint, setup).runtime()?;
        let announce = self.announce && !plan.duties.quiet;
        if announce {
            eprintln!(
                "hawk world: run {run} listening on {endpoint}{}; waiting for {n} agent(s): \
                 hawk agent --connect {endpoint} --id I (I = 0..{})",
                if endpoint.is_loopback() {
                    " (loopback: agents of this host only)"
                } else {
                    ""
                },
                n - 1
            );
        }
        let waited = port.wait_for_agents(seconds(plan.duties.ready_timeout));
        for refusal in port.refusals() {
            tracing::warn!("refused an agent: {refusal}");
        }
        waited
            .context("waiting for every agent to join")
            .runtime()?;
        if announce {
            eprintln!("hawk world: all {n} agent(s) joined; playing");
        }
        let me = super::args::host_name();
        let joined = port.joined();
        let pids: Vec<u32> = joined
            .iter()
            .map(|j| j.as_ref().map_or(0, |j| j.pid))
            .collect();
        let hosts: Vec<String> = joined
            .iter()
            .map(|j| j.as_ref().map_or_else(String::new, |j| j.host.clone()))
            .collect();
        let remote: Vec<bool> = hosts.iter().map(|h| *h != me).collect();
        let roster = Roster {
            pids,
            hosts,
            // zenoh's runtime works on threads of its own.
            threads: true,
            remote: Some((remote, port.killer())),
        };
        Ok((port, roster))
    }
}

/// An agent's link over zenoh: it joins the world at `endpoint` and is told the run.
pub struct ZenohAgentLink {
    /// The world's endpoint.
    pub endpoint: Endpoint,
    /// Join only this run (the world refuses the agent if it plays another).
    pub run: Option<RunId>,
    /// The host name told the world.
    pub host: String,
    /// How long to try to reach the world.
    pub timeout: Duration,
}

impl AgentLink for ZenohAgentLink {
    type Port = ZenohAgent;

    fn connect(self, id: u32) -> Result<Joined<ZenohAgent>, Failure> {
        let request = JoinRequest::new(id, self.run.map(|r| r.to_string()), self.host);
        let joined = match join(&self.endpoint, &request, self.timeout) {
            Ok(joined) => joined,
            Err(e @ JoinError::Unreachable(_)) => {
                return Err(Failure::Runtime(anyhow!("agent {id}: {e}")))
            }
            Err(e) => return Err(Failure::BadInput(anyhow!("agent {id}: {e}"))),
        };
        let setup = RunSetup::from_json(&joined.setup.payload).bad_input()?;
        let spec = setup.spec().bad_input()?;
        let n = spec.scenario.n_uavs;
        if n != joined.setup.n_agents {
            return Err(Failure::BadInput(anyhow!(
                "agent {id}: the world's scenario has {n} UAVs but its run {}",
                joined.setup.n_agents
            )));
        }
        let port = ZenohAgent::open(joined.session, &joined.setup, id)
            .with_context(|| format!("agent {id}: opening ports"))
            .runtime()?;
        Ok(Joined { setup, spec, port })
    }
}
