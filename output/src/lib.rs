//! hawk's outputs: what a run leaves behind for a person to read — the run folder
//! ([`folder`]) with its telemetry CSVs and the paper-style figures (Figures 6–9), its
//! `summary.json` ([`summary`]) and the causes of its failures ([`diagnose`]), the report
//! printed at the end of a run ([`report`]) with its outcome table — and hawk's own JSON
//! files, written and read back typed ([`json_file`]), appearing whole or not at all
//! ([`atomic`]).
//!
//! A run's agent rows as `agents.csv` holds them, one line per agent and tick:
//!
//! ```
//! use hawk_engine::{run_in_process, MemoryRecorder, RunSpec};
//! use hawk_model::scenario::Scenario;
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/smoke.toml");
//! let scenario = Scenario::from_toml_str(&std::fs::read_to_string(path).unwrap(), path).unwrap();
//! let spec = RunSpec { method: scenario.safety, seed: 1, duration: 0.5, scenario };
//! let mut rec = MemoryRecorder::default();
//! run_in_process(&spec, &mut rec).unwrap();
//! let mut csv = Vec::new();
//! hawk_output::write_agents_csv(&mut csv, &rec.agents).unwrap();
//! let text = String::from_utf8(csv).unwrap();
//! let header = text.lines().next().unwrap();
//! assert_eq!(header.split(',').count(), hawk_output::AGENT_COLUMNS.len());
//! assert_eq!(text.lines().count(), 1 + rec.agents.len());
//! ```

#![warn(missing_docs)]

pub mod atomic;
pub mod csv;
pub mod diagnose;
pub mod folder;
pub mod json_file;
pub mod plots;
pub mod report;
pub mod summary;
pub mod table;

pub use csv::{
    write_agents_csv, write_world_csv, AgentsCsv, WorldCsv, AGENT_COLUMNS, WORLD_COLUMNS,
};
pub use plots::{render_all, PlotError, PlotOptions};
pub use table::{outcome_table, UavOutcomeRow};
