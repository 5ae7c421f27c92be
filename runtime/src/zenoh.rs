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
use hawk_bus::zenoh::{
    join, Endpoint, JoinError, JoinRequest, Link, RunKey, Setup, ZenohAgent, ZenohWorld,
};
use std::time::Duration;

/// The world's link over zenoh: a router on `endpoint` that admits the run's agents.
pub struct ZenohWorldLink {
    /// Where to listen.
    pub endpoint: Endpoint,
    /// The run's key, if any (required off loopback: [`check_keyed`]).
    pub key: Option<RunKey>,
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
            proof: None,
        };
        let keyed = self.key.is_some();
        let link = Link::new(self.key).within(seconds(plan.duties.deadline));
        let mut port = ZenohWorld::listen(&endpoint, setup, link).runtime()?;
        let announce = self.announce && !plan.duties.quiet;
        if announce {
            eprintln!(
                "hawk world: run {run} listening on {endpoint}{}; waiting for {n} agent(s): \
                 hawk agent --connect {endpoint} --id I{} (I = 0..{})",
                if endpoint.is_loopback() {
                    " (loopback: agents of this host only)"
                } else {
                    ""
                },
                if keyed { " --key-file FILE" } else { "" },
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
    /// The run's key, if the world has one.
    pub key: Option<RunKey>,
}

impl AgentLink for ZenohAgentLink {
    type Port = ZenohAgent;

    fn connect(self, id: u32) -> Result<Joined<ZenohAgent>, Failure> {
        let request = JoinRequest::new(id, self.run.map(|r| r.to_string()), self.host);
        let link = Link::new(self.key);
        let joined = match join(&self.endpoint, &request, self.timeout, &link) {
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
        let port = ZenohAgent::open(joined, id, link.key.as_ref())
            .with_context(|| format!("agent {id}: opening ports"))
            .runtime()?;
        Ok(Joined { setup, spec, port })
    }
}

/// A world that listens off loopback needs a key: anyone who can reach it could join or
/// speak otherwise. The error says how to make one and pass it.
pub fn check_keyed(endpoint: &Endpoint, key: Option<&RunKey>) -> Result<(), Failure> {
    if key.is_some() || endpoint.is_loopback() {
        return Ok(());
    }
    Err(Failure::BadInput(anyhow!(
        "--listen {endpoint} is reachable from other hosts, so the run needs a key: give one \
         with --key-file FILE or in {} (make one: head -c 32 /dev/urandom | base64 > run.key; \
         every agent is given the same)",
        hawk_bus::zenoh::KEY_ENV
    )))
}

/// The key of `--key-file`, else of the environment, else none; a bad one is bad input.
pub fn given_key(file: Option<&std::path::Path>) -> Result<Option<RunKey>, Failure> {
    RunKey::given(file).map_err(|e| Failure::BadInput(anyhow!("--key-file {e}")))
}
