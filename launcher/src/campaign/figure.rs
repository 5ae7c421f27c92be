//! `hawk compare --figure SEED`: the paper's Figure 5 — one seed flown with every method of
//! `--methods`, the top views side by side — written as `fig5_<SEED>.png` into the campaign
//! folder. No campaign is run and no other file of the folder is touched, so the figure of a
//! seed found in `compare.csv` can be drawn next to that campaign's results.
//!
//! The runs are played in-process like a campaign's (same scenario after `--set`, same
//! seed, so the same outcomes as the seed's rows in `compare.csv`), on up to `--jobs`
//! threads, each recording only every k-th tick ([`ThinRecorder`]): a figure cannot show
//! more than a few thousand samples per path, and a full recording of five methods of a
//! 150 s run would hold ~300 MB.

use super::plan::Plan;
use anyhow::{anyhow, Context};
use hawk_engine::{run_in_process, Recorder, RunSpec};
use hawk_model::msg::{Telemetry, WorldRow};
use hawk_model::SafetyMethod;
use hawk_output::atomic::create_atomic;
use hawk_output::plots::{render_fig5, Fig5Panel, Mark, MarkKind, PlotOptions};
use hawk_runtime::error::{Classify, Failure};
use hawk_world::referee::UavStatus;
use hawk_world::World;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// The file name of the figure of `seed`.
pub fn file_name(seed: u64) -> String {
    format!("fig5_{seed}.png")
}

/// Keeps the rows of every `stride`-th tick, and the last rows of every UAV and of the world
/// (so a path ends where its UAV's run ended).
#[derive(Debug, Default)]
pub struct ThinRecorder {
    stride: u64,
    /// The telemetry rows kept.
    pub agents: Vec<Telemetry>,
    /// The ground-truth rows (targets and threats) kept.
    pub world: Vec<WorldRow>,
    last_agent: Vec<Option<Telemetry>>,
    last_world: Vec<WorldRow>,
}

impl ThinRecorder {
    /// A recorder that keeps about `samples` ticks of a run of `ticks` ticks.
    pub fn new(ticks: u64, samples: u64) -> ThinRecorder {
        ThinRecorder {
            stride: ticks.div_ceil(samples.max(1)).max(1),
            ..ThinRecorder::default()
        }
    }

    fn kept(&self, tick: u64) -> bool {
        tick.is_multiple_of(self.stride)
    }

    /// The rows kept, the last ones added.
    pub fn finish(mut self) -> (Vec<Telemetry>, Vec<WorldRow>) {
        for r in std::mem::take(&mut self.last_agent).into_iter().flatten() {
            if !self.kept(r.tick) {
                self.agents.push(r);
            }
        }
        if self.last_world.first().is_some_and(|r| !self.kept(r.tick)) {
            self.world.append(&mut self.last_world);
        }
        (self.agents, self.world)
    }
}

impl Recorder for ThinRecorder {
    fn world_rows(&mut self, rows: &[WorldRow]) {
        if rows.first().is_some_and(|r| self.kept(r.tick)) {
            self.world.extend_from_slice(rows);
        }
        self.last_world.clear();
        self.last_world.extend_from_slice(rows);
    }

    fn agent_row(&mut self, row: &Telemetry) {
        if self.kept(row.tick) {
            self.agents.push(row.clone());
        }
        let i = row.id as usize;
        if i >= self.last_agent.len() {
            self.last_agent.resize(i + 1, None);
        }
        self.last_agent[i] = Some(row.clone());
    }
}

/// One method's run of the figure: its final world and the rows kept.
struct Sampled {
    method: SafetyMethod,
    world: World,
    agents: Vec<Telemetry>,
    rows: Vec<WorldRow>,
}

/// What `--figure` did.
pub struct FigureOutcome {
    /// The figure written: `fig5_SEED.png` in the campaign folder.
    pub path: PathBuf,
    /// Each method's final world, in `--methods` order.
    pub runs: Vec<(SafetyMethod, World)>,
}

/// The outcome written in a panel's title: `success` or `failed: 2 killed, 1 missed`.
pub fn outcome(world: &World) -> String {
    let f = world.failures();
    if f.is_empty() {
        return format!("success, {} arrived", world.uavs().len());
    }
    let causes: Vec<String> = f
        .causes()
        .map(|c| format!("{} {}", f.count(c), c.name()))
        .collect();
    format!("failed: {}", causes.join(", "))
}

/// Each UAV's arrival, kill or collision at its final position (the world stops moving a
/// UAV the tick its run ends, so that is where it happened, within one tick); a UAV that
/// never arrived is marked where it was at the end.
pub fn marks(world: &World) -> Vec<Mark> {
    let shared: Vec<u32> = world
        .shared_targets()
        .into_iter()
        .flat_map(|(_, ids)| ids)
        .collect();
    world
        .uavs()
        .iter()
        .map(|u| {
            let kind = match u.status {
                UavStatus::Arrived if shared.contains(&u.id) => MarkKind::DuplicateArrival,
                UavStatus::Arrived => MarkKind::Arrived,
                UavStatus::Killed => MarkKind::Killed,
                UavStatus::Collided => MarkKind::Collided,
                UavStatus::Flying | UavStatus::Lost => MarkKind::Missed,
            };
            Mark {
                kind,
                pos: [u.state.pos.x, u.state.pos.y, u.state.pos.z],
            }
        })
        .collect()
}

fn fly_sampled(spec: &RunSpec, samples: u64) -> anyhow::Result<Sampled> {
    let ticks = (spec.duration / spec.scenario.dt).ceil() as u64;
    let mut rec = ThinRecorder::new(ticks, samples);
    let world = run_in_process(spec, &mut rec)
        .map_err(|e| anyhow!("{} seed {}: {e:#}", spec.method.name(), spec.seed))?;
    let (agents, rows) = rec.finish();
    Ok(Sampled {
        method: spec.method,
        world,
        agents,
        rows,
    })
}

/// Plays `seed` with every method of `plan` (its first point) on up to `jobs` threads and
/// writes Figure 5 into `dir` (created if missing; an earlier figure of the seed is
/// replaced).
pub fn figure(plan: &Plan, seed: u64, dir: &Path, jobs: usize) -> Result<FigureOutcome, Failure> {
    let point = plan
        .points
        .first()
        .ok_or_else(|| anyhow!("--figure: the plan has no scenario"))
        .bad_input()?;
    if dir.exists() && !dir.is_dir() {
        return Err(Failure::BadInput(anyhow!(
            "--out {}: exists and is not a folder",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create {}", dir.display()))
        .bad_input()?;

    let opts = PlotOptions::default();
    // One pilot flight places the seed's nominal-path threats for every method, as in a
    // campaign.
    let scenario = hawk_engine::pilot::resolve_threats(&point.scenario, seed)
        .with_context(|| format!("--figure {seed}"))
        .bad_input()?;
    let specs: Vec<RunSpec> = plan
        .methods
        .iter()
        .map(|&method| RunSpec {
            scenario: scenario.clone(),
            seed,
            method,
            duration: scenario.duration,
        })
        .collect();
    let next = AtomicUsize::new(0);
    let done: Mutex<Vec<Option<anyhow::Result<Sampled>>>> =
        Mutex::new(specs.iter().map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, specs.len().max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(spec) = specs.get(i) else { break };
                let played = fly_sampled(spec, opts.max_points as u64);
                if let Ok(mut d) = done.lock() {
                    d[i] = Some(played);
                }
            });
        }
    });
    let runs = done
        .into_inner()
        .map_err(|_| anyhow!("a figure run panicked"))
        .runtime()?
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err(anyhow!("a figure run did not finish"))))
        .collect::<anyhow::Result<Vec<Sampled>>>()
        .runtime()?;

    let mut worlds = Vec::with_capacity(runs.len());
    let panels: Vec<Fig5Panel> = runs
        .into_iter()
        .zip('a'..)
        .map(|(r, letter)| {
            let panel = Fig5Panel {
                title: format!("({letter}) {}: {}", r.method.name(), outcome(&r.world)),
                agents: r.agents,
                world: r.rows,
                marks: marks(&r.world),
            };
            worlds.push((r.method, r.world));
            panel
        })
        .collect();
    let title = format!(
        "Figure 5 - {}, seed {seed}: top views by safety method",
        point.scenario.name
    );
    let path = dir.join(file_name(seed));
    // plotters picks the format by the extension, so the temporary name keeps `.png`.
    let tmp = dir.join(format!(".{}.partial.png", file_name(seed)));
    create_atomic(&path, &tmp, |tmp| {
        Ok(render_fig5(tmp, &title, &panels, &opts)?)
    })
    .runtime()?;
    Ok(FigureOutcome { path, runs: worlds })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(tick: u64, id: u32) -> Telemetry {
        Telemetry {
            tick,
            id,
            ..Telemetry::default()
        }
    }

    #[test]
    fn thinning_keeps_every_kth_tick_and_the_last_rows() {
        let mut r = ThinRecorder::new(100, 10);
        // UAV 0 flies 25 ticks, UAV 1 all 100 (ticks 0..=99).
        for t in 0..100 {
            for id in 0..2 {
                if id == 1 || t < 25 {
                    r.agent_row(&row(t, id));
                }
            }
        }
        let (agents, _) = r.finish();
        let ticks = |id: u32| -> Vec<u64> {
            agents
                .iter()
                .filter(|a| a.id == id)
                .map(|a| a.tick)
                .collect()
        };
        assert_eq!(ticks(0), [0, 10, 20, 24]);
        assert_eq!(ticks(1), [0, 10, 20, 30, 40, 50, 60, 70, 80, 90, 99]);
    }
}
