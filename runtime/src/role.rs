//! The hidden roles the launcher starts its children as: `hawk run-world` and
//! `hawk run-agent`. Each reads the run file and enters the one world or agent entry over the
//! run's transport; `hawk world` and `hawk agent` are the same entries started by hand.

use super::agent::agent_main;
use super::args::{RunAgentArgs, RunWorldArgs};
use super::child::start_child;
use super::ipc::{IpcAgentLink, IpcWorldLink};
use super::setup::seconds;
use super::world::{world_main, WorldPlan};
use crate::error::{decision_fault, Classify, Failure};

/// `hawk run-world`: the world of a run the launcher started; Ok(true) on mission success.
pub fn run_world_main(args: &RunWorldArgs) -> Result<bool, Failure> {
    let file = start_child(&args.run, args.parent)?;
    let plan = WorldPlan {
        spec: file.setup.spec().bad_input()?,
        setup: file.setup,
        duties: file.world,
        parent: Some(args.parent),
    };
    match &args.listen {
        None => world_main(
            IpcWorldLink {
                agent_pids: args.agent_pids.clone(),
            },
            plan,
        ),
        Some(listen) => zenoh_world(listen, plan),
    }
}

#[cfg(feature = "zenoh")]
fn zenoh_world(listen: &str, plan: WorldPlan) -> Result<bool, Failure> {
    let endpoint = hawk_bus::zenoh::Endpoint::parse(listen)
        .map_err(|e| anyhow::anyhow!("--listen {e}"))
        .bad_input()?;
    // The launcher hands a keyed run's key to its world in the environment.
    let key = super::zenoh::given_key(None)?;
    super::zenoh::check_keyed(&endpoint, key.as_ref())?;
    let link = super::zenoh::ZenohWorldLink {
        endpoint,
        key,
        announce: false,
    };
    world_main(link, plan)
}

#[cfg(not(feature = "zenoh"))]
fn zenoh_world(_listen: &str, _plan: WorldPlan) -> Result<bool, Failure> {
    Err(crate::error::without_zenoh("hawk run-world --listen"))
}

/// `hawk run-agent --id I`: one UAV of a run the launcher started, over iceoryx2.
/// A decision of its own that failed (a user's layer) is left in the run's fault file for
/// the launcher, which fails the run with it: the process then exits 3 saying nothing more.
pub fn run_agent_main(args: &RunAgentArgs) -> Result<(), Failure> {
    let file = start_child(&args.run, args.parent)?;
    let startup = seconds(file.startup_timeout);
    match agent_main(IpcAgentLink { setup: file.setup }, args.id, startup) {
        Err(Failure::Runtime(e)) => match decision_fault(&e).map(str::to_owned) {
            Some(reason) => {
                let path = super::stale::fault_file(&args.run, args.id);
                match hawk_output::atomic::write_atomic(&path, reason) {
                    Ok(()) => Err(Failure::Told(e)),
                    Err(_) => Err(Failure::Runtime(e)),
                }
            }
            None => Err(Failure::Runtime(e)),
        },
        other => other,
    }
}
