//! hawk's multi-process runtime (ARCHITECTURE.md): every UAV in its own OS process, a world
//! process that owns the ground truth, and the launcher that starts and watches them. They
//! talk in lockstep over iceoryx2 shared memory ([`hawk_bus::ipc`], one host) or zenoh
//! ([`hawk_bus::zenoh`], TCP, one host or many).
//!
//! All three are the one `hawk` executable: `hawk run` writes one run file
//! ([`setup::RunFile`]) and starts `hawk run-world` and `hawk run-agent --id i` (hidden
//! roles, [`role`]) — or, with `--transport zenoh`, `hawk run-world --listen` and the public
//! `hawk agent --connect`, which a user can also start by hand on several hosts beside
//! `hawk world` — via [`std::env::current_exe`], so a fresh build of `hawk` is all a run
//! needs. Every world is one entry ([`world::world_main`]) and every agent another
//! ([`agent::agent_main`]), over a transport's link ([`ipc`], `zenoh`).
//!
//! Lifecycle: each run has its own iceoryx2 namespace ([`hawk_bus::run::RunId`], passed to
//! every child); children die with the launcher (parent-death signal) and refuse a launcher
//! of another protocol version; SIGINT/SIGTERM to the launcher stops every child; the run's
//! shared memory is removed at the end whatever happened, and a crashed earlier run's at the
//! next start ([`stale`]).
//!
//! What every process of a run is told, and reads back to the very spec the launcher played:
//!
//! ```
//! use hawk_bus::run::RunId;
//! use hawk_engine::RunSpec;
//! use hawk_model::scenario::Scenario;
//! use hawk_runtime::setup::RunSetup;
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/smoke.toml");
//! let scenario = Scenario::from_toml_str(&std::fs::read_to_string(path).unwrap(), path).unwrap();
//! let scenario = hawk_engine::pilot::resolve_threats(&scenario, 4).unwrap();
//! let spec = RunSpec { method: scenario.safety, seed: 4, duration: 1.5, scenario };
//! let setup = RunSetup::of(&spec, &RunId::unique("doc"), None, false).unwrap();
//! let heard = RunSetup::from_json(&setup.to_json().unwrap()).unwrap();
//! let played = heard.spec().unwrap();
//! assert_eq!((played.seed, played.duration, played.method), (4, 1.5, spec.method));
//! assert_eq!(played.scenario.initial_state(4).uavs, spec.scenario.initial_state(4).uavs);
//! ```

#![warn(missing_docs)]

pub mod agent;
pub mod args;
pub mod child;
pub mod error;
pub mod ipc;
#[cfg(feature = "zenoh")]
pub mod join;
pub mod launch;
pub mod process;
pub mod role;
pub mod setup;
pub mod stale;
pub mod world;
#[cfg(feature = "zenoh")]
pub mod zenoh;

pub use args::{JoinArgs, RunAgentArgs, RunWorldArgs};
#[cfg(feature = "zenoh")]
pub use join::join_main;
pub use launch::{launch, LaunchOptions, Transport};
pub use role::{run_agent_main, run_world_main};

/// `hawk agent` in a build without the zenoh transport: exit 2, saying how to build it in.
#[cfg(not(feature = "zenoh"))]
pub fn join_main(_args: &JoinArgs) -> Result<(), error::Failure> {
    Err(crate::error::without_zenoh("hawk agent"))
}
