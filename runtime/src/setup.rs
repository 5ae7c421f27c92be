//! The one description of a run that every process of it gets ([`RunSetup`]): the effective
//! scenario, the seed, method and duration, the pacing, the run's id and protocol. A local
//! child reads it from the run file the launcher writes ([`RunFile`], with the world's duties
//! beside it); an agent that joins a world over zenoh, from any host, gets the same value in
//! the join answer. Its identity (its id, the launcher's pid, an endpoint) is all a child
//! takes on its command line.

use anyhow::{anyhow, Context};
use hawk_bus::run::RunId;
use hawk_engine::RunSpec;
use hawk_model::msg::PROTOCOL_VERSION;
use hawk_model::scenario::Scenario;
use hawk_output::folder::{scenario_toml, FolderOptions};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A run, as every process of it is told.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSetup {
    /// The run's id: its shared-memory namespace and its zenoh key prefix.
    pub run_id: String,
    /// The wire protocol the run speaks; a process of another build refuses it.
    pub protocol: u32,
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
    /// `--no-latency`: time nothing per tick.
    pub no_latency: bool,
}

impl RunSetup {
    /// The setup of `spec` (whose nominal-path threats are already placed) as run `run`.
    pub fn of(
        spec: &RunSpec,
        run: &RunId,
        realtime_speed: Option<f64>,
        no_latency: bool,
    ) -> anyhow::Result<RunSetup> {
        Ok(RunSetup {
            run_id: run.to_string(),
            protocol: PROTOCOL_VERSION,
            scenario: scenario_toml(&spec.scenario)?,
            seed: spec.seed,
            safety: spec.method.name().to_owned(),
            duration: spec.duration,
            realtime_speed,
            no_latency,
        })
    }

    /// As JSON (for the join answer; serde_json writes an f64 in its shortest round-trip
    /// form, so the same bits come back).
    pub fn to_json(&self) -> anyhow::Result<String> {
        serde_json::to_string(self).context("describing the run")
    }

    /// Read back from the join answer.
    pub fn from_json(text: &str) -> anyhow::Result<RunSetup> {
        serde_json::from_str(text).context("the world's description of the run is not readable")
    }

    /// The run's id, checked.
    pub fn run(&self) -> anyhow::Result<RunId> {
        RunId::new(&self.run_id).map_err(|e| anyhow!("run_id: {e}"))
    }

    /// A process of this build can play the run only if it speaks the run's protocol.
    pub fn check_protocol(&self) -> anyhow::Result<()> {
        anyhow::ensure!(
            self.protocol == PROTOCOL_VERSION,
            "protocol version mismatch: the run speaks {}, this hawk binary speaks {PROTOCOL_VERSION}",
            self.protocol
        );
        Ok(())
    }

    /// The run spec, built exactly as the launcher (or the world) built it.
    pub fn spec(&self) -> anyhow::Result<RunSpec> {
        let scenario = Scenario::with_overrides(&self.scenario, "the run's scenario", &[])?;
        scenario.validate()?;
        hawk_engine::placement::ensure_resolved(&scenario)?;
        let method = hawk_agent::safety::methods::resolve(&self.safety)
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

/// What the world process does besides playing: the run folder it writes and how long it
/// waits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldDuties {
    /// The run folder (already checked writable by whoever prepared the run).
    pub out: PathBuf,
    /// Replace an existing folder.
    pub force: bool,
    /// Draw the PNG plots.
    pub plots: bool,
    /// Print nothing but errors.
    pub quiet: bool,
    /// Also write deliveries.csv.
    pub log_deliveries: bool,
    /// Also write anchors.csv.
    pub log_anchors: bool,
    /// How long to wait for every agent before tick 0 (s).
    pub ready_timeout: f64,
    /// How long to wait for the agents' reports of one tick (s).
    pub deadline: f64,
}

impl WorldDuties {
    /// The run folder and what is shown of it.
    pub fn folder(&self) -> FolderOptions {
        FolderOptions {
            out: self.out.clone(),
            plots: self.plots,
            force: self.force,
            quiet: self.quiet,
        }
    }
}

/// What the launcher writes for the local children of one run: the run, the world's duties,
/// and how long an agent waits for the world to appear.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunFile {
    /// The run.
    pub setup: RunSetup,
    /// The world's duties.
    pub world: WorldDuties,
    /// How long an agent waits for the world before giving up (s).
    pub startup_timeout: f64,
}

impl RunFile {
    /// Writes the file (JSON).
    pub fn write(&self, path: &Path) -> anyhow::Result<()> {
        let text = serde_json::to_string_pretty(self).context("describing the run")?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
    }

    /// Reads the file back; an error names the file and, for a bad value, its key.
    pub fn read(path: &Path) -> anyhow::Result<RunFile> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let de = &mut serde_json::Deserializer::from_str(&text);
        serde_path_to_error::deserialize(de)
            .map_err(|e| anyhow!("{}: key `{}`: {}", path.display(), e.path(), e.inner()))
    }
}

/// How long a world waits for the agents' reports of one tick unless told otherwise (s).
pub const TICK_DEADLINE_S: f64 = 10.0;

/// Seconds as a [`Duration`] (non-finite or negative → zero).
pub fn seconds(s: f64) -> Duration {
    Duration::try_from_secs_f64(s).unwrap_or(Duration::ZERO)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hawk_model::SafetyMethod;

    fn setup() -> RunSetup {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/smoke.toml");
        let text = std::fs::read_to_string(path).unwrap();
        let scenario = Scenario::from_toml_str(&text, path).unwrap();
        let spec = RunSpec {
            scenario: hawk_engine::pilot::resolve_threats(&scenario, 7).unwrap(),
            seed: 7,
            method: SafetyMethod::PROPOSED,
            duration: 0.1 + 0.2,
        };
        RunSetup::of(&spec, &RunId::unique("setup"), Some(2.5), true).unwrap()
    }

    #[test]
    fn a_run_file_reads_back_to_the_same_spec() {
        let file = RunFile {
            setup: setup(),
            world: WorldDuties {
                out: "runs/x".into(),
                force: false,
                plots: true,
                quiet: true,
                log_deliveries: false,
                log_anchors: true,
                ready_timeout: 61.5,
                deadline: 10.0,
            },
            startup_timeout: 63.0,
        };
        let dir = std::env::temp_dir().join(format!("hawk-runfile-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("run.json");
        file.write(&path).unwrap();
        let back = RunFile::read(&path).unwrap();
        assert_eq!(back, file);
        // Bit for bit: a duration that is no short decimal survives the trip.
        assert_eq!(back.setup.spec().unwrap().duration, 0.1 + 0.2);
        assert_eq!(
            back.setup.spec().unwrap().scenario,
            file.setup.spec().unwrap().scenario
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_bad_run_file_names_the_file_and_the_key() {
        let dir = std::env::temp_dir().join(format!("hawk-runfile-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("run.json");
        let mut json: serde_json::Value =
            serde_json::from_str(&serde_json::to_string(&setup()).unwrap()).unwrap();
        json["seed"] = "seven".into();
        let text = format!(r#"{{"setup": {json}, "world": {{}}, "startup_timeout": 1.0}}"#);
        std::fs::write(&path, text).unwrap();
        let err = RunFile::read(&path).unwrap_err().to_string();
        assert!(
            err.contains("run.json") && err.contains("setup.seed"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn another_protocol_is_refused() {
        let mut s = setup();
        assert!(s.check_protocol().is_ok());
        s.protocol += 1;
        let err = s.check_protocol().unwrap_err().to_string();
        assert!(err.contains("protocol version mismatch"), "{err}");
    }
}
