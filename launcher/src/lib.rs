//! The `hawk` command line as a library: its commands, campaigns and benchmarks.
//!
//! From the top down: [`cli`] parses the command line into a [`command`] (or a campaign,
//! bench or process command) and maps its `hawk_runtime::error::Failure` to the exit code;
//! commands read their input through [`input`], play it with the engine (`hawk-engine`) in
//! this process or with the runtime (`hawk-runtime`) in one process per UAV, and write
//! through `hawk-output`. The crates stand in that order, each importing only those below it.
//!
//! A scenario's flags read as `hawk run` reads them:
//!
//! ```
//! use hawk_launcher::input::{load_run_scenario, spec_from_args, FaultFlags, SpecFlags};
//! let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/smoke.toml"));
//! let kills = vec!["1@2.5".to_owned()];
//! let faults = FaultFlags { drop: Some(0.1), delay: None, kill: &kills, stall: &[] };
//! let scenario = load_run_scenario(path, &[], &faults).unwrap();
//! assert_eq!(scenario.faults.drop_probability, 0.1);
//! let flags = SpecFlags { seed: Some(9), safety: Some("apf"), duration: None };
//! let spec = spec_from_args(scenario, &flags).unwrap();
//! assert_eq!((spec.seed, spec.method.name()), (9, "apf"));
//! ```

#![warn(missing_docs)]

pub mod bench;
pub mod campaign;
pub mod cli;
pub mod command;
pub mod input;
pub mod log;
