//! The `hawk` launcher as a library: the CLI, the in-process engine, run folders and outputs.

pub mod bench;
pub mod campaign;
pub mod cli;
pub mod command;
pub mod diagnose;
pub mod engine;
pub mod error;
pub mod input;
pub mod latency;
pub mod output;
pub mod pace;
pub mod pilot;
pub mod placement;
pub mod process;
pub mod runtime;
pub mod summary;
