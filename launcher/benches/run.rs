//! One whole paper-4.1 / paper-4.2 run in-process (release, plots and files off): wall time
//! per run and per agent-tick. `cargo bench -p hawk-launcher --bench run`.
//!
//! `<file>` is [`run_in_process`] (no clock read); `<file>/timed` is
//! [`run_in_process_timed`], what `hawk run --in-process` does: the same run plus the clock
//! reads and histogram records of the latency section.

use criterion::{criterion_group, criterion_main, Criterion};
use hawk_launcher::engine::{run_in_process, run_in_process_timed, NullRecorder, RunSpec};
use hawk_launcher::pilot::resolve_threats;
use hawk_model::scenario::Scenario;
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
        let world = run_in_process(&s, &mut NullRecorder).unwrap();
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
            b.iter(|| black_box(run_in_process(black_box(&s), &mut NullRecorder).unwrap()))
        });
        g.bench_function(format!("{file}/timed"), |b| {
            b.iter(|| {
                black_box(run_in_process_timed(black_box(&s), &mut NullRecorder, None).unwrap())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_run);
criterion_main!(benches);
