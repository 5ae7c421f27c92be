//! The pilot flight of `init.threat_region.placement = "nominal-path"`: the seed flown once
//! with no threats, no faults and no safety layer, whose recorded paths the pure rule
//! ([`Scenario::with_nominal_threats`]) places the threats on.
//!
//! The launcher resolves a scenario once, before playing it: `hawk run` writes the result as
//! explicit `[[init.threat]]` states into the effective scenario (the run folder's
//! `scenario.toml`, and the file every process of a multi-process run loads), so nothing is
//! flown twice and every process starts from the same states; a campaign flies one pilot per
//! (scenario point, seed) and shares it between the methods of that seed. The engines refuse an
//! unresolved scenario ([`crate::placement::ensure_resolved`]) rather than play it with other threats.
//!
//! Those explicit states hold for one seed only. A resolved scenario therefore carries that
//! seed as its `seed`, and [`resolve_threats`] refuses to play it for another one.
//!
//! A UAV can miss its target with no threat in its way: on seed 50029 of paper-4.1 a UAV–UAV
//! dodge takes UAV 1 past its target at 32 m, and it never captures it. Its threat is then
//! placed against its closest pass of the target it held, as if it had arrived there, so the
//! seed is played like every other: skipping it would drop exactly the seeds on which the
//! shared guidance fails, and every method meets that UAV's miss alike.

use crate::{run_in_process, Recorder, RunSpec};
use anyhow::{bail, Context};
use hawk_model::frame::v3;
use hawk_model::msg::{Telemetry, WorldRow};
use hawk_model::scenario::{NominalFlight, PathSample, Placement, Scenario};

/// Keeps what the placement reads: each UAV's time, position and velocity, every tick.
struct PathRecorder {
    flights: Vec<NominalFlight>,
    /// Tick of each UAV's last row.
    last_tick: Vec<u64>,
    /// Each UAV's closest pass of the target it held then: (distance, time).
    closest: Vec<Option<(f64, f64)>>,
}

impl Recorder for PathRecorder {
    fn world_rows(&mut self, _rows: &[WorldRow]) {}
    fn agent_row(&mut self, row: &Telemetry) {
        let i = row.id as usize;
        if let Some(f) = self.flights.get_mut(i) {
            f.samples.push(PathSample {
                t: row.t,
                pos: v3(row.pos),
                vel: v3(row.vel),
            });
            self.last_tick[i] = row.tick;
            if row.target >= 0 {
                let d = (v3(row.target_pos) - v3(row.pos)).norm();
                if d.is_finite() && self.closest[i].is_none_or(|(best, _)| d < best) {
                    self.closest[i] = Some((d, row.t));
                }
            }
        }
    }
}

/// Flies the pilot of `scenario` ([`Scenario::nominal_pilot`]) for `seed` over the scenario's
/// own `duration` — not a run's `--duration`, so a shortened run meets the threats a full one
/// would — and returns every UAV's recorded flight (UAV i's at index i). A UAV that never
/// arrived but passed its target gets its closest pass as its arrival (module docs); one that
/// never held a target, or was still closing on it when the flight ended, has none.
pub fn fly_nominal(scenario: &Scenario, seed: u64) -> anyhow::Result<Vec<NominalFlight>> {
    let pilot = scenario.nominal_pilot();
    let n = pilot.n_uavs;
    let dt = pilot.dt;
    let spec = RunSpec {
        seed,
        method: pilot.safety,
        duration: pilot.duration,
        scenario: pilot,
    };
    let mut rec = PathRecorder {
        flights: vec![NominalFlight::default(); n],
        last_tick: vec![0; n],
        closest: vec![None; n],
    };
    let world = run_in_process(&spec, &mut rec)?;
    let uavs = world.uavs().iter().zip(&rec.last_tick).zip(&rec.closest);
    for (f, ((u, &last), closest)) in rec.flights.iter_mut().zip(uavs) {
        // A pass, not a UAV still closing when the flight ends (a duration too short to
        // arrive): the closest point must lie before the last sample.
        let end = f.samples.last().map(|s| s.t);
        let passed = closest.map(|(_, t)| t).filter(|&t| Some(t) != end);
        f.arrival = u.arrival_time.or(passed);
        // The arrival lies within the UAV's last tick; the world keeps the state it ended
        // that tick in, the sample the path's cut at the arrival interpolates toward.
        if u.arrival_time.is_some() && !f.samples.is_empty() {
            f.samples.push(PathSample {
                t: (last + 1) as f64 * dt,
                pos: u.state.pos,
                vel: u.state.velocity(),
            });
        }
    }
    Ok(rec.flights)
}

/// `scenario` ready to play for `seed`: with `placement = "nominal-path"` and generated threats,
/// a copy whose `[[init.threat]]` holds the threats placed on the pilot flight of `seed`;
/// otherwise `scenario` itself. Errors name the file and the key: a guarded UAV that never
/// arrives, a path shorter than the drawn distance, or explicit threats placed for another
/// seed.
pub fn resolve_threats(scenario: &Scenario, seed: u64) -> anyhow::Result<Scenario> {
    let region = &scenario.init.threat_region;
    if scenario.init.threat.is_some()
        && region.placement == Placement::NominalPath
        && scenario.seed != seed
    {
        bail!(
            "{}: key `init.threat`: these threats were placed on the no-threat paths of seed {} (init.threat_region.placement = \"nominal-path\"), so they are wrong for seed {seed}: play the original scenario file with that seed instead",
            scenario.origin,
            scenario.seed
        );
    }
    if !scenario.needs_pilot() {
        return Ok(scenario.clone());
    }
    let flights = fly_nominal(scenario, seed).with_context(|| {
        format!(
            "{}: the no-threat pilot flight of seed {seed} (init.threat_region.placement = \"nominal-path\")",
            scenario.origin
        )
    })?;
    Ok(scenario.with_nominal_threats(seed, &flights)?)
}
