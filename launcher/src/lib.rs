//! The `hawk` launcher as a library: the CLI, the in-process engine, run folders and outputs.
//!
//! From the top down: [`cli`] parses the command line into a [`command`] (or a campaign,
//! bench or process command) and maps its [`error::Failure`] to the exit code; commands read
//! their input through [`input`], play it with the [`engine`] in this process or with the
//! [`runtime`] in one process per UAV, and write through [`output`]; hawk's own JSON files
//! are written and read back through [`json_file`]. No module imports one above it.
//!
//! The one lockstep loop over the in-process port, as `hawk run --in-process` plays it:
//!
//! ```
//! use hawk_launcher::engine::{run_in_process, MemoryRecorder, RunSpec};
//! use hawk_launcher::input::load_scenario;
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/smoke.toml");
//! let scenario = load_scenario(std::path::Path::new(path), &[]).unwrap();
//! let spec = RunSpec {
//!     method: scenario.safety,
//!     seed: 3,
//!     duration: 2.0,
//!     scenario,
//! };
//! let mut rec = MemoryRecorder::default();
//! let world = run_in_process(&spec, &mut rec).unwrap();
//! assert!(world.time() >= 2.0 || world.is_done());
//! // Same seed, same bytes.
//! let mut again = MemoryRecorder::default();
//! run_in_process(&spec, &mut again).unwrap();
//! assert_eq!(rec.agents, again.agents);
//! ```

#![warn(missing_docs)]

pub mod bench;
pub mod campaign;
pub mod cli;
pub mod command;
pub mod diagnose;
pub mod engine;
pub mod error;
pub mod input;
pub mod json_file;
pub mod latency;
pub mod meter;
pub mod output;
pub mod pace;
pub mod pilot;
pub mod placement;
pub mod process;
pub mod runtime;
pub mod summary;
