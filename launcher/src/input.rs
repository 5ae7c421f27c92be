//! What the user typed, checked: a scenario file with its `--set` overrides and fault flags
//! becomes a validated [`Scenario`], and the run flags (`--seed`, `--safety`, `--duration`,
//! `--speed`) a [`RunSpec`] and a tick rate. Only parsing and validation: nothing here plays a
//! run or writes a file, so every command and every process of a run reads its input the same
//! way.

use anyhow::{anyhow, bail, Context};
use hawk_agent::safety::methods;
use hawk_engine::RunSpec;
use hawk_model::scenario::{Kill, Scenario, Stall};
use std::fs;
use std::path::Path;

/// Reads, overrides and validates a scenario file.
pub fn load_scenario(path: &Path, sets: &[String]) -> anyhow::Result<Scenario> {
    let text = fs::read_to_string(path)
        .with_context(|| format!("cannot read scenario file {}", path.display()))?;
    let overrides = sets
        .iter()
        .map(|s| {
            s.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .ok_or_else(|| anyhow!("--set {s}: expected KEY=VALUE"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let origin = path.display().to_string();
    let scn = Scenario::with_overrides(&text, &origin, &overrides)?;
    scn.validate()?;
    methods::known(scn.safety).map_err(|e| anyhow!("{origin}: key `safety`: {e}"))?;
    Ok(scn)
}

/// The fault flags of `hawk run`, as typed.
#[derive(Debug, Clone, Copy, Default)]
pub struct FaultFlags<'a> {
    /// `--drop P`.
    pub drop: Option<f64>,
    /// `--delay D|MIN..MAX`.
    pub delay: Option<&'a str>,
    /// Every `--kill ID@SECONDS`.
    pub kill: &'a [String],
    /// Every `--stall ID@FROM+DURATION`.
    pub stall: &'a [String],
}

/// The fault flags as `--set` overrides (`--drop`, `--delay`), in the order they apply: after
/// the explicit `--set`s, so a flag wins over a `--set` of the same key.
pub fn fault_overrides(faults: &FaultFlags) -> anyhow::Result<Vec<String>> {
    let mut sets = Vec::new();
    if let Some(p) = faults.drop {
        sets.push(format!("faults.drop_probability={p}"));
    }
    if let Some(d) = faults.delay {
        let value = match d.split_once("..") {
            Some((a, b)) => format!("[{}, {}]", ticks("--delay", a)?, ticks("--delay", b)?),
            None => ticks("--delay", d)?.to_string(),
        };
        sets.push(format!("faults.delay_ticks={value}"));
    }
    Ok(sets)
}

fn ticks(flag: &str, s: &str) -> anyhow::Result<u64> {
    s.trim()
        .parse()
        .map_err(|_| anyhow!("{flag} {s}: expected a whole number of ticks"))
}

fn seconds(flag: &str, arg: &str, s: &str) -> anyhow::Result<f64> {
    s.trim()
        .parse()
        .map_err(|_| anyhow!("{flag} {arg}: `{s}` is not a number of seconds"))
}

/// `--kill ID@SECONDS`.
pub fn parse_kill(arg: &str) -> anyhow::Result<Kill> {
    let (id, at) = arg
        .split_once('@')
        .ok_or_else(|| anyhow!("--kill {arg}: expected ID@SECONDS, e.g. 2@10"))?;
    Ok(Kill {
        agent: id
            .trim()
            .parse()
            .map_err(|_| anyhow!("--kill {arg}: `{id}` is not an agent id"))?,
        at_s: seconds("--kill", arg, at)?,
    })
}

/// `--stall ID@FROM+DURATION`.
pub fn parse_stall(arg: &str) -> anyhow::Result<Stall> {
    let bad = || anyhow!("--stall {arg}: expected ID@FROM+DURATION, e.g. 2@20+2");
    let (id, span) = arg.split_once('@').ok_or_else(bad)?;
    let (from, dur) = span.split_once('+').ok_or_else(bad)?;
    Ok(Stall {
        agent: id
            .trim()
            .parse()
            .map_err(|_| anyhow!("--stall {arg}: `{id}` is not an agent id"))?,
        from_s: seconds("--stall", arg, from)?,
        duration_s: seconds("--stall", arg, dur)?,
    })
}

/// Reads the scenario of `hawk run` with its `--set`s and fault flags, validated: `--drop`
/// and `--delay` are overrides; each `--kill` / `--stall` is added to the file's lists.
pub fn load_run_scenario(
    config: &Path,
    set: &[String],
    faults: &FaultFlags,
) -> anyhow::Result<Scenario> {
    let mut sets = set.to_vec();
    sets.extend(fault_overrides(faults)?);
    let kills = faults
        .kill
        .iter()
        .map(|k| parse_kill(k))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let stalls = faults
        .stall
        .iter()
        .map(|s| parse_stall(s))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut scn = load_scenario(config, &sets)?;
    if !kills.is_empty() || !stalls.is_empty() {
        scn.faults.kill.extend(kills);
        scn.faults.stall.extend(stalls);
        scn.validate()
            .map_err(|e| anyhow!("{e} (set by --kill / --stall)"))?;
    }
    Ok(scn)
}

/// The run flags that choose what is played of a scenario, as typed; `None` keeps the
/// scenario's own value.
#[derive(Debug, Clone, Copy, Default)]
pub struct SpecFlags<'a> {
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--safety METHOD`.
    pub safety: Option<&'a str>,
    /// `--duration S`.
    pub duration: Option<f64>,
}

/// Builds the run spec from a scenario and the flags.
pub fn spec_from_args(scn: Scenario, flags: &SpecFlags) -> anyhow::Result<RunSpec> {
    let method = match flags.safety {
        Some(m) => methods::resolve(m).map_err(|e| anyhow!("--safety: {e}"))?,
        None => scn.safety,
    };
    let duration = match flags.duration {
        Some(d) if !(d.is_finite() && d > 0.0) => {
            bail!("--duration: must be a positive number of seconds, got {d}")
        }
        Some(d) => {
            scn.check_memory_budget(d, " (set by --duration)")?;
            d
        }
        None => scn.duration,
    };
    Ok(RunSpec {
        seed: flags.seed.unwrap_or(scn.seed),
        method,
        duration,
        scenario: scn,
    })
}

/// `--speed` of a `--realtime` run (1 unless given); `None` for a lockstep run.
pub fn realtime_speed(realtime: bool, speed: Option<f64>) -> anyhow::Result<Option<f64>> {
    if !realtime {
        return Ok(None);
    }
    let speed = speed.unwrap_or(1.0);
    if !(speed.is_finite() && speed > 0.0) {
        bail!("--speed: must be a positive number, got {speed}");
    }
    Ok(Some(speed))
}
