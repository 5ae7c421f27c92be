//! Where a run's rows go. A [`Recorder`] sees what the world sees — its rows, what the radio
//! delivered, the agents' reports — so it sees the same events in the same order whatever
//! the transport: in-process, multi-process, or any other port the lockstep loop drives.

use hawk_model::msg::{Telemetry, WorldRow};

/// Where the rows of a run go (files, memory, nowhere). The lockstep loop calls, each tick
/// k: [`Recorder::world_rows`] (the state tick k starts from), then per receiver ascending
/// [`Recorder::deliveries`] and [`Recorder::late_deliveries`] of the ticks it published,
/// then [`Recorder::agent_row`] per report, ascending by agent.
pub trait Recorder {
    /// The world's rows (UAVs, threats, targets) at the start of a tick.
    fn world_rows(&mut self, rows: &[WorldRow]);
    /// One agent's telemetry row of a tick, as its report carried it.
    fn agent_row(&mut self, row: &Telemetry);
    /// The radio delivered to `receiver` at `tick` the messages `from` sent at tick − 1.
    fn deliveries(&mut self, _tick: u64, _receiver: u32, _from: &[u32]) {}
    /// The radio delivered to `receiver` at `tick` the delayed messages `late` (sender, tick
    /// sent), each sent before tick − 1.
    fn late_deliveries(&mut self, _tick: u64, _receiver: u32, _late: &[(u32, u64)]) {}
}

/// Keeps nothing: for campaigns and benchmarks.
impl Recorder for () {
    fn world_rows(&mut self, _rows: &[WorldRow]) {}
    fn agent_row(&mut self, _row: &Telemetry) {}
}

/// Keeps every row in memory.
#[derive(Default)]
pub struct MemoryRecorder {
    /// Every world row, tick by tick.
    pub world: Vec<WorldRow>,
    /// Every agent row, tick by tick, ascending by agent within a tick.
    pub agents: Vec<Telemetry>,
}

impl Recorder for MemoryRecorder {
    fn world_rows(&mut self, rows: &[WorldRow]) {
        self.world.extend_from_slice(rows);
    }
    fn agent_row(&mut self, row: &Telemetry) {
        self.agents.push(row.clone());
    }
}
