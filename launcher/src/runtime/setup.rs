//! What the world tells an agent that joins it over zenoh ([`hawk_bus::zenoh::Setup`]'s
//! payload): the effective scenario, as TOML, and how to play it — the same things a
//! launcher puts on an iceoryx2 child's command line ([`super::ChildArgs`]), so an agent on
//! another host needs no file from the world's.

use crate::engine::RunSpec;
use crate::output::folder::scenario_toml;
use anyhow::{anyhow, Context};
use hawk_model::scenario::Scenario;
use hawk_model::SafetyMethod;
use serde::{Deserialize, Serialize};

/// A run, as the world describes it to its agents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSetup {
    /// The effective scenario (file, `--set`s, fault flags, threats placed), as TOML.
    pub scenario: String,
    /// The run's seed.
    pub seed: u64,
    /// The safety method, by name.
    pub safety: String,
    /// Sim time to play (s).
    pub duration: f64,
    /// `--realtime --speed X`: the world ticks on the wall clock.
    pub realtime_speed: Option<f64>,
    /// `--no-latency`: the agents time nothing per tick.
    #[serde(default)]
    pub no_latency: bool,
}

impl RunSetup {
    /// The setup of `spec` (whose nominal-path threats are already placed).
    pub fn of(
        spec: &RunSpec,
        realtime_speed: Option<f64>,
        no_latency: bool,
    ) -> anyhow::Result<RunSetup> {
        Ok(RunSetup {
            scenario: scenario_toml(&spec.scenario)?,
            seed: spec.seed,
            safety: spec.method.name().to_owned(),
            duration: spec.duration,
            realtime_speed,
            no_latency,
        })
    }

    /// As JSON, for the join answer.
    pub fn to_json(&self) -> anyhow::Result<String> {
        serde_json::to_string(self).context("describing the run")
    }

    /// Read back from the join answer.
    pub fn from_json(text: &str) -> anyhow::Result<RunSetup> {
        serde_json::from_str(text).context("the world's description of the run is not readable")
    }

    /// The run spec, built exactly as the world built it (serde_json writes an f64 in its
    /// shortest round-trip form: the same bits come back).
    pub fn spec(&self) -> anyhow::Result<RunSpec> {
        let scenario = Scenario::with_overrides(&self.scenario, "the world's scenario", &[])?;
        scenario.validate()?;
        crate::placement::ensure_resolved(&scenario)?;
        let method = self
            .safety
            .parse::<SafetyMethod>()
            .map_err(|e| anyhow!("safety {:?}: {e}", self.safety))?;
        anyhow::ensure!(
            self.duration.is_finite() && self.duration > 0.0,
            "the duration must be positive"
        );
        Ok(RunSpec {
            scenario,
            seed: self.seed,
            method,
            duration: self.duration,
        })
    }
}
