//! What a run leaves behind for a person to read: the run folder ([`folder`]) with its
//! telemetry CSVs and the paper-style figures (Figures 6–9), the report printed at the end of
//! a run ([`report`]) with its outcome table, and files that appear whole or not at all
//! ([`atomic`]).

pub mod atomic;
pub mod csv;
pub mod folder;
pub mod plots;
pub mod report;
pub mod table;

pub use csv::{
    write_agents_csv, write_world_csv, AgentsCsv, WorldCsv, AGENT_COLUMNS, WORLD_COLUMNS,
};
pub use plots::{render_all, PlotError, PlotOptions};
pub use table::{outcome_table, UavOutcomeRow};
