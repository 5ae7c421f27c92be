//! The `hawk` launcher as a library: the CLI, the in-process engine, run folders and outputs.
//!
//! From the top down: [`cli`] parses the command line into a [`command`] (or a campaign,
//! bench or process command) and maps its [`error::Failure`] to the exit code; commands read
//! their input through [`input`], play it with the [`engine`] in this process or with the
//! [`runtime`] in one process per UAV, and write through [`output`]; hawk's own JSON files
//! are written and read back through [`json_file`]. No module imports one above it.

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
pub mod output;
pub mod pace;
pub mod pilot;
pub mod placement;
pub mod process;
pub mod runtime;
pub mod summary;
