//! The engine's one-tick-at-a-time episode ([`hawk_engine::env::Env`]) for Python: the
//! PettingZoo environment (`hawkswarm.env`) is built on it.

use hawk_engine::env::{ActionMode, Env};
use hawk_engine::RunSpec;
use hawk_model::frame::{arr, v3};
use hawk_model::scenario::Scenario;
use hawk_model::{SafetyMethod, Vec3};
use hawk_world::UavStatus;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

type Row = (u32, [f64; 3], [f64; 3]);

/// One UAV's view of a tick: (id, tick, pos, vel, u_nom, u_hawk, threats, heard, targets);
/// threats, heard and targets are (id, pos, vel) rows.
type View = (
    u32,
    u64,
    [f64; 3],
    [f64; 3],
    [f64; 3],
    [f64; 3],
    Vec<Row>,
    Vec<Row>,
    Vec<Row>,
);

fn status_name(s: UavStatus) -> &'static str {
    match s {
        UavStatus::Flying => "flying",
        UavStatus::Arrived => "arrived",
        UavStatus::Killed => "killed",
        UavStatus::Collided => "collided",
        UavStatus::Lost => "lost",
    }
}

/// A scenario's episodes, one tick at a time.
#[pyclass(unsendable, module = "hawkswarm._hawkswarm")]
pub struct Episode {
    scenario: Scenario,
    method: SafetyMethod,
    mode: ActionMode,
    env: Option<Env>,
}

fn runtime(e: anyhow::Error) -> PyErr {
    PyRuntimeError::new_err(format!("{e:#}"))
}

#[pymethods]
impl Episode {
    /// The scenario `config` with `sets` overrides, flown with `safety` (default: the
    /// scenario's) where no action is given; actions are `"correction"`s added to u_nom or
    /// `"command"`s.
    #[new]
    #[pyo3(signature = (config, sets = Vec::new(), safety = None, action = "correction"))]
    fn new(config: &str, sets: Vec<String>, safety: Option<&str>, action: &str) -> PyResult<Self> {
        crate::layer::install();
        let scenario = hawk_launcher::input::load_scenario(std::path::Path::new(config), &sets)
            .map_err(|e| PyValueError::new_err(format!("{e:#}")))?;
        let method = match safety {
            Some(name) => hawk_agent::safety::methods::resolve(name)
                .map_err(|e| PyValueError::new_err(e.to_string()))?,
            None => scenario.safety,
        };
        let mode = match action {
            "correction" => ActionMode::Correction,
            "command" => ActionMode::Command,
            other => {
                return Err(PyValueError::new_err(format!(
                    "action {other:?}: expected \"correction\" or \"command\""
                )))
            }
        };
        Ok(Episode {
            scenario,
            method,
            mode,
            env: None,
        })
    }

    /// Starts an episode of `seed` (default: the scenario's): the seed draws the initial
    /// state and every fault decision, and places the threats.
    #[pyo3(signature = (seed = None))]
    fn reset(&mut self, seed: Option<u64>) -> PyResult<()> {
        let seed = seed.unwrap_or(self.scenario.seed);
        let placed = hawk_engine::pilot::resolve_threats(&self.scenario, seed).map_err(runtime)?;
        let env = Env::new(RunSpec {
            duration: placed.duration,
            scenario: placed,
            seed,
            method: self.method,
        })
        .map_err(runtime)?;
        self.env = Some(env);
        Ok(())
    }

    /// The views of the tick to play, one per UAV that gets a tick.
    fn observe(&mut self) -> PyResult<Vec<View>> {
        let views = self.started()?.observe().map_err(runtime)?;
        let row = |id: u32, p: [f64; 3], v: [f64; 3]| (id, p, v);
        Ok(views
            .iter()
            .map(|v| {
                let o = &v.observation;
                (
                    o.agent,
                    o.tick,
                    arr(&v.pos),
                    arr(&v.vel),
                    arr(&v.u_nom),
                    arr(&v.u_hawk),
                    o.threats.iter().map(|t| row(t.id, t.pos, t.vel)).collect(),
                    v.heard
                        .iter()
                        .map(|m| row(m.sender, m.pos, m.vel))
                        .collect(),
                    o.targets.iter().map(|t| row(t.id, t.pos, t.vel)).collect(),
                )
            })
            .collect())
    }

    /// Plays the tick with `actions[i]` for UAV i (None: hawk's own command). Returns whether
    /// the episode is over.
    fn act(&mut self, actions: Vec<Option<[f64; 3]>>) -> PyResult<bool> {
        let mode = self.mode;
        let env = self.started()?;
        let actions: Vec<Option<Vec3>> = actions.into_iter().map(|a| a.map(v3)).collect();
        let result = env
            .act(&actions, mode)
            .map_err(|e| PyValueError::new_err(format!("{e:#}")))?;
        Ok(result.done)
    }

    /// Each UAV's status: flying, arrived, killed, collided or lost.
    fn statuses(&mut self) -> PyResult<Vec<&'static str>> {
        Ok(self
            .started()?
            .statuses()
            .into_iter()
            .map(status_name)
            .collect())
    }

    /// The tick about to be played and its time (s).
    fn clock(&mut self) -> PyResult<(u64, f64)> {
        let w = self.started()?.world();
        Ok((w.tick(), w.time()))
    }

    /// Whether the episode is over.
    fn done(&mut self) -> PyResult<bool> {
        Ok(self.started()?.is_done())
    }

    /// (number of UAVs, number of threats, a_uav,max, dt, duration).
    fn shape(&self) -> (usize, usize, f64, f64, f64) {
        let s = &self.scenario;
        (s.n_uavs, s.n_threats, s.params.a_uav_max, s.dt, s.duration)
    }
}

impl Episode {
    fn started(&mut self) -> PyResult<&mut Env> {
        self.env
            .as_mut()
            .ok_or_else(|| PyRuntimeError::new_err("reset the episode first"))
    }
}
