//! One whole paper-4.1 / paper-4.2 run in-process (release, plots and files off): wall time
//! per run and per agent-tick. `cargo bench -p hawk-launcher --bench run`.
//!
//! `<file>` is [`run_in_process`] (no clock read); `<file>/timed` is
//! [`run_in_process_with`] timed, what `hawk run --in-process` does: the same run plus the clock
//! reads and histogram records of the latency section.
//!
//! `run-in-process-scaled/n<N>` is the in-process leg of `hawk bench` (paper-4.1 scaled to N
//! UAVs, N + 4 targets, N threats, 2 s of sim time: the auction's busiest stretch), with the
//! agent-ticks as criterion's elements, so its throughput is the inverse of `hawk bench`'s
//! "µs per agent-tick".

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use hawk_engine::pilot::resolve_threats;
use hawk_engine::{run_in_process, run_in_process_with, InProcessOptions, RunSpec};
use hawk_launcher::bench::scaled_sets;
use hawk_launcher::input::load_scenario;
use hawk_model::scenario::Scenario;
use hawk_model::SafetyMethod;
use std::hint::black_box;

fn spec(file: &str) -> RunSpec {
    let path = format!("{}/../configs/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let scenario = Scenario::from_toml_str(&text, &path).unwrap();
    // Placed once here, outside the timed runs, as `hawk run` places them before playing.
    let scenario = resolve_threats(&scenario, scenario.seed).unwrap();
    RunSpec {
        seed: scenario.seed,
        method: scenario.safety,
        duration: scenario.duration,
        scenario,
    }
}

fn bench_run(c: &mut Criterion) {
    let mut g = c.benchmark_group("run-in-process");
    g.sample_size(10);
    for file in ["paper-4.1.toml", "paper-4.2.toml"] {
        let s = spec(file);
        // Agent-ticks of this run, to turn the time per run into a time per agent-tick.
        let world = run_in_process(&s, &mut ()).unwrap();
        let agent_ticks: u64 = world
            .uavs()
            .iter()
            .map(|u| {
                let end = u.end_time.unwrap_or(world.time());
                (end / s.scenario.dt).ceil() as u64
            })
            .sum();
        eprintln!(
            "{file}: {} ticks, ~{agent_ticks} agent-ticks per run",
            world.tick()
        );
        g.bench_function(file, |b| {
            b.iter(|| black_box(run_in_process(black_box(&s), &mut ()).unwrap()))
        });
        g.bench_function(format!("{file}/timed"), |b| {
            b.iter(|| {
                black_box(
                    run_in_process_with(
                        black_box(&s),
                        &mut (),
                        InProcessOptions {
                            timed: true,
                            ..InProcessOptions::default()
                        },
                    )
                    .unwrap(),
                )
            })
        });
    }
    g.finish();
}

fn bench_scaled(c: &mut Criterion) {
    let mut g = c.benchmark_group("run-in-process-scaled");
    g.sample_size(10);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/paper-4.1.toml");
    for n in [6usize, 64] {
        let scenario = load_scenario(&path, &scaled_sets(n)).unwrap();
        let s = RunSpec {
            seed: scenario.seed,
            method: SafetyMethod::PROPOSED,
            duration: 2.0,
            scenario,
        };
        let ticks = run_in_process(&s, &mut ()).unwrap().tick();
        g.throughput(Throughput::Elements(ticks * n as u64));
        g.bench_function(format!("n{n}"), |b| {
            b.iter(|| black_box(run_in_process(black_box(&s), &mut ()).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_run, bench_scaled);
criterion_main!(benches);
