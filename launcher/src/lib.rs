//! The `hawk` launcher as a library: the CLI, the in-process engine, run folders and outputs.

pub mod bench;
pub mod campaign;
pub mod cli;
pub mod diagnose;
pub mod engine;
pub mod error;
pub mod latency;
pub mod output;
pub mod pace;
pub mod pilot;
pub mod run;
pub mod runtime;
pub mod summary;
