//! The lockstep floor of the iceoryx2 transport: the world publishes a tick with an empty
//! observation to N agent threads, each answers at once (no guidance), the world collects.
//! Prints ticks/s and µs per tick.
//!
//! `cargo run --release -p hawk-bus --example floor -- [N] [TICKS]` (defaults 6, 2000).
//! Threads of one process, so this is a lower bound on what N processes achieve (a thread
//! wake costs less than a process wake on another core).

use hawk_bus::ipc;
use hawk_bus::run::RunId;
use hawk_bus::transport::{AgentPort, AgentTick, WorldPort};
use hawk_model::msg::{AgentReport, Observation, PeerMessage, StateMsg, Telemetry};
use std::time::{Duration, Instant};

const WAIT: Duration = Duration::from_secs(10);

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map(|a| a.parse()).transpose()?.unwrap_or(6);
    let ticks: u64 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(2000);
    let run = RunId::unique("floor");
    // Every port is dropped when `lockstep` returns (threads joined), so the run's files can
    // go even when it failed.
    let result = lockstep(&run, n, ticks);
    let cleanup = ipc::remove_run(&run);
    result?;
    cleanup?;
    Ok(())
}

fn lockstep(run: &RunId, n: usize, ticks: u64) -> Result<(), Box<dyn std::error::Error>> {
    let mut world = ipc::world_port(run, n)?;
    let agents: Vec<_> = (0..n as u32)
        .map(|id| {
            let run = run.clone();
            std::thread::spawn(move || -> Result<(), String> {
                let mut port = ipc::agent_port(&run, id, n).map_err(|e| e.to_string())?;
                loop {
                    let (tick, _inbox) = port.next(WAIT).map_err(|e| e.to_string())?;
                    let k = tick.observation.tick;
                    let report = AgentReport {
                        agent: id,
                        tick: k,
                        telemetry: Telemetry {
                            tick: k,
                            id,
                            anchor: -1,
                            target: -1,
                            threat: -1,
                            ..Default::default()
                        },
                        next: StateMsg {
                            pos: [0.0; 3],
                            speed: 20.0,
                            chi: 0.0,
                            gamma: 0.0,
                        },
                    };
                    let peer = PeerMessage {
                        sender: id,
                        tick: k,
                        pos: [0.0; 3],
                        vel: [0.0; 3],
                        t_go: 0.0,
                        target: -1,
                        target_claim: 0.0,
                        cbba: Default::default(),
                    };
                    port.send(&report, &peer).map_err(|e| e.to_string())?;
                    if tick.stop {
                        return Ok(());
                    }
                }
            })
        })
        .collect();
    let all: Vec<u32> = (0..n as u32).collect();
    let mut start = Instant::now();
    // The first ticks include connection set-up; time from tick 10 on.
    let warmup = 10.min(ticks / 2);
    for k in 0..ticks {
        if k == warmup {
            start = Instant::now();
        }
        let batch: Vec<AgentTick> = all
            .iter()
            .map(|&i| AgentTick {
                observation: Observation {
                    tick: k,
                    t: k as f64 * 0.05,
                    agent: i,
                    targets: vec![],
                    threats: vec![],
                },
                deliver_from: all.iter().copied().filter(|&s| s != i && k > 0).collect(),
                late: vec![],
                stop: k + 1 == ticks,
            })
            .collect();
        world.publish(&batch)?;
        let got = world.collect(k, &all, WAIT)?;
        if got.len() != n {
            return Err(format!("tick {k}: {} of {n} reports", got.len()).into());
        }
    }
    let elapsed = start.elapsed();
    drop(world);
    for a in agents {
        a.join().map_err(|_| "agent thread panicked")??;
    }
    let timed = (ticks - warmup) as f64;
    println!(
        "N = {n}: {:.0} ticks/s, {:.1} µs/tick ({} ticks, all-to-all radio)",
        timed / elapsed.as_secs_f64(),
        elapsed.as_secs_f64() * 1e6 / timed,
        ticks - warmup
    );
    Ok(())
}
