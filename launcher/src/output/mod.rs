//! What a run leaves behind for a person to read: telemetry CSVs, the paper-style figures
//! (Figures 6–9) and the terminal outcome table.

pub mod csv;
pub mod plots;
pub mod table;

pub use csv::{
    write_agents_csv, write_world_csv, AgentsCsv, WorldCsv, AGENT_COLUMNS, WORLD_COLUMNS,
};
pub use plots::{render_all, PlotError, PlotOptions};
pub use table::{outcome_table, UavOutcomeRow};
