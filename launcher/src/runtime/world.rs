//! `hawk world`: the world process. It owns the ground truth and plays exactly the
//! in-process engine's tick (begin_tick → publish → collect → end_tick), only with the
//! agents in other processes behind [`hawk_bus::ipc`]; then it writes the run folder the
//! same way the in-process run does.

use super::args::{seconds, WorldArgs};
use super::child::start_child;
use crate::engine::{Recorder, RunSpec};
use crate::run::{finish_run, FolderOptions, FolderRecorder, RunError};
use crate::summary::{Processes, Summary};
use anyhow::{anyhow, Context};
use hawk_bus::ipc::{self, IpcWorld, RunId};
use hawk_bus::transport::WorldPort;
use hawk_world::World;
use std::time::{Duration, Instant};

/// Runs the world process; Ok(true) when the mission succeeded.
pub fn world_main(args: &WorldArgs) -> Result<bool, RunError> {
    start_child(&args.child)?;
    let spec = args.child.spec().map_err(RunError::BadInput)?;
    let run = RunId::new(&args.child.run_id).map_err(|e| RunError::BadInput(e.into()))?;
    let n = spec.scenario.n_uavs;
    if args.agent_pids.len() != n {
        return Err(RunError::BadInput(anyhow!(
            "{} agent pids for {n} UAVs",
            args.agent_pids.len()
        )));
    }
    let runtime = |e: anyhow::Error| RunError::Runtime(e);
    let started = Instant::now();
    let mut port = ipc::world_port(&run, n)
        .context("opening the world's ports")
        .map_err(runtime)?;
    port.wait_for_agents(seconds(args.ready_timeout))
        .context("waiting for every agent to connect")
        .map_err(runtime)?;
    let startup = started.elapsed().as_secs_f64();
    let mut rec = FolderRecorder::new(args.log_deliveries);
    let looped = Instant::now();
    let world = world_loop(&spec, &mut port, &mut rec, seconds(args.deadline)).map_err(runtime)?;
    let wall = looped.elapsed().as_secs_f64();
    // Leaving now tells the agents still waiting (landed or lost UAVs) that the run is over,
    // before the slow part (plots).
    drop(port);
    let mut summary = Summary::from_world(
        &spec.scenario.name,
        spec.seed,
        "multi-process",
        spec.method.name(),
        &world,
        wall,
    );
    summary.processes = Some(Processes {
        run_id: run.to_string(),
        launcher_pid: args.child.parent,
        world_pid: std::process::id(),
        agent_pids: args.agent_pids.clone(),
        startup_s: startup,
    });
    let folder = FolderOptions {
        out: args.out.clone(),
        plots: !args.no_plots,
        force: args.force,
        quiet: args.quiet,
    };
    finish_run(&folder, &summary, &rec).map_err(runtime)?;
    Ok(summary.success)
}

/// The in-process engine's loop with the agents on the other side of `port`: the same
/// world calls in the same order, the same rows recorded in the same order (deliveries per
/// receiver ascending, then the reports sorted by agent), so the recordings are identical.
///
/// Every flying agent must report every tick: a missing report means its process died or
/// hung, and the run fails rather than go on with a different history.
pub fn world_loop(
    spec: &RunSpec,
    port: &mut IpcWorld,
    rec: &mut dyn Recorder,
    deadline: Duration,
) -> anyhow::Result<World> {
    let init = spec.scenario.initial_state(spec.seed);
    let mut world = World::new(spec.world_config(), &init);
    while !world.is_done() {
        rec.world_rows(&world.world_rows());
        let ticks = world.begin_tick();
        port.publish(&ticks)?;
        let k = world.tick();
        let flying = world.flying();
        for t in &ticks {
            rec.deliveries(k, t.observation.agent, &t.deliver_from);
        }
        let reports = port.collect(k, &flying, deadline)?;
        if reports.len() != flying.len() {
            let missing: Vec<u32> = flying
                .iter()
                .copied()
                .filter(|id| !reports.iter().any(|r| r.agent == *id))
                .collect();
            let rejected = &port.stats().rejected;
            if rejected.contains_key("version") {
                return Err(anyhow!(
                    "tick {k}: protocol version mismatch: agent reports were rejected ({rejected:?})"
                ));
            }
            return Err(anyhow!(
                "tick {k}: no report from agent(s) {missing:?} within {deadline:?} (rejected frames: {rejected:?})"
            ));
        }
        for r in &reports {
            rec.agent_row(&r.telemetry);
        }
        world.end_tick(&reports);
    }
    Ok(world)
}
