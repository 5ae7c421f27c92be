//! `hawk agent --connect tcp/ADDR:PORT --id I`: one UAV's agent joining a world over zenoh,
//! on the world's host or any other. The world tells it the run; from there it is the one
//! agent entry ([`super::agent::agent_main`]), as every agent process.

use super::agent::agent_main;
use super::args::{host_name, JoinArgs};
use super::child::tie_to_parent;
use super::setup::seconds;
use super::zenoh::ZenohAgentLink;
use crate::error::{Classify, Failure};
use anyhow::anyhow;
use hawk_bus::run::RunId;
use hawk_bus::zenoh::Endpoint;

/// Runs `hawk agent` until the world stops the run or leaves it.
pub fn join_main(args: &JoinArgs) -> Result<(), Failure> {
    if let Some(parent) = args.parent {
        tie_to_parent(parent)?;
    }
    let endpoint = Endpoint::parse(&args.connect)
        .map_err(|e| anyhow!("--connect {e}"))
        .bad_input()?;
    let run = match &args.run_id {
        Some(run) => Some(
            RunId::new(run)
                .map_err(|e| anyhow!("--run-id: {e}"))
                .bad_input()?,
        ),
        None => None,
    };
    let timeout = seconds(args.startup_timeout);
    let link = ZenohAgentLink {
        endpoint,
        run,
        host: args.as_host.clone().unwrap_or_else(host_name),
        timeout,
        key: super::zenoh::given_key(args.key_file.as_deref())?,
    };
    agent_main(link, args.id, timeout)
}
