//! Criterion benchmarks of one UAV's decision: the whole `decide` and each layer, for
//! paper-4.1 (N = 6 UAVs, 16 targets, 6 threats) and a scaled swarm (N = 64).
//!
//! The world and all agents are stepped for a while first, so the measured calls see a
//! realistic inbox (N − 1 peers' CBBA tables) and observation mid-run. Per-layer figures come
//! from `decide_timed` with a stopwatch that reads the clock between the layers.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use hawk_agent::decide::{decide, decide_timed, tick, AgentConfig, Layer, Memory, Stopwatch};
use hawk_model::msg::{AgentTick, PeerMessage};
use hawk_model::scenario::Scenario;
use hawk_world::referee::Outcome;
use hawk_world::{World, WorldConfig};
use std::hint::black_box;
use std::time::{Duration, Instant};

struct Snapshot {
    tick: AgentTick,
    inbox: Vec<PeerMessage>,
    mem: Memory,
}

fn snapshot(overrides: &[(&str, &str)], warm_ticks: u64) -> Snapshot {
    let text = include_str!("../../configs/paper-4.1.toml");
    let ov: Vec<(String, String)> = overrides
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let scn = Scenario::with_overrides(text, "configs/paper-4.1.toml", &ov).unwrap();
    let init = scn.initial_state(scn.seed);
    let n = init.uavs.len();
    let mut world = World::new(
        WorldConfig {
            params: scn.params.clone(),
            outcome: Outcome {
                kill_radius: scn.outcome.kill_radius,
                capture_radius: scn.outcome.capture_radius,
                collision_radius: scn.outcome.collision_radius,
            },
            dt: scn.dt,
            duration: scn.duration,
            faults: scn.faults.clone(),
            seed: scn.seed,
            lost_after_missed: hawk_world::LOST_AFTER_MISSED_DEFAULT,
        },
        &init,
    );
    let mut mems: Vec<Memory> = (0..n)
        .map(|i| {
            let cfg = AgentConfig {
                id: i as u32,
                n_agents: n,
                dt: scn.dt,
                params: scn.params.clone(),
                method: scn.safety,
            };
            Memory::new(cfg, init.uavs[i])
        })
        .collect();
    let mut last: Vec<PeerMessage> = Vec::new();
    let inbox_of = |t: &AgentTick, last: &[PeerMessage]| -> Vec<PeerMessage> {
        last.iter()
            .filter(|m| t.deliver_from.contains(&m.sender))
            .cloned()
            .collect()
    };
    for _ in 0..warm_ticks {
        let ticks = world.begin_tick();
        let mut reports = Vec::new();
        let mut sent = Vec::new();
        for t in &ticks {
            let i = t.observation.agent as usize;
            let (r, m) = tick(&t.observation, &inbox_of(t, &last), &mut mems[i]);
            reports.push(r);
            sent.push(m);
        }
        last = sent;
        world.end_tick(&reports);
    }
    let t = world.begin_tick().into_iter().next().unwrap();
    let i = t.observation.agent as usize;
    Snapshot {
        inbox: inbox_of(&t, &last),
        mem: mems[i].clone(),
        tick: t,
    }
}

/// Sums the time of one layer over the iterations.
struct LayerTimer {
    layer: Layer,
    last: Instant,
    total: Duration,
}

impl Stopwatch for LayerTimer {
    fn lap(&mut self, finished: Layer) {
        let now = Instant::now();
        if finished == self.layer {
            self.total += now - self.last;
        }
        self.last = now;
    }
}

fn bench(c: &mut Criterion) {
    let swarms: [(&str, Vec<(&str, &str)>); 2] = [
        ("N=6", vec![]),
        (
            "N=64",
            vec![("n_uavs", "64"), ("n_targets", "64"), ("n_threats", "64")],
        ),
    ];
    for (label, ov) in swarms {
        let snap = snapshot(&ov, 1000);
        let obs = &snap.tick.observation;
        let mut g = c.benchmark_group(format!("decide/{label}"));
        g.bench_function("whole", |b| {
            b.iter_batched_ref(
                || snap.mem.clone(),
                |m| black_box(decide(black_box(obs), black_box(&snap.inbox), m)),
                criterion::BatchSize::SmallInput,
            )
        });
        for layer in [
            Layer::Allocation,
            Layer::Selection,
            Layer::Guidance,
            Layer::Safety,
        ] {
            g.bench_with_input(
                BenchmarkId::new("layer", format!("{layer:?}")),
                &layer,
                |b, &layer| {
                    b.iter_custom(|iters| {
                        let mut total = Duration::ZERO;
                        for _ in 0..iters {
                            let mut m = snap.mem.clone();
                            let mut sw = LayerTimer {
                                layer,
                                last: Instant::now(),
                                total: Duration::ZERO,
                            };
                            black_box(decide_timed(obs, &snap.inbox, &mut m, &mut sw));
                            total += sw.total;
                        }
                        total
                    })
                },
            );
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
