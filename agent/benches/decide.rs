//! Criterion benchmark of `decide` for one UAV of paper-4.1 (6 UAVs, 16 targets, 6 threats).
//!
//! The world and all agents are stepped for a while first, so the measured call sees a
//! realistic inbox (five peers' CBBA tables) and observation mid-run.

use criterion::{criterion_group, criterion_main, Criterion};
use hawk_agent::decide::{decide, tick, AgentConfig, Memory};
use hawk_model::msg::{AgentTick, PeerMessage};
use hawk_model::scenario::Scenario;
use hawk_world::referee::Outcome;
use hawk_world::{World, WorldConfig};
use std::hint::black_box;

fn snapshot(warm_ticks: u64) -> (AgentTick, Vec<PeerMessage>, Memory) {
    let text = include_str!("../../configs/paper-4.1.toml");
    let scn = Scenario::from_toml_str(text, "configs/paper-4.1.toml").unwrap();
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
    for _ in 0..warm_ticks {
        let ticks = world.begin_tick();
        let mut reports = Vec::new();
        let mut sent = Vec::new();
        for t in &ticks {
            let i = t.observation.agent as usize;
            let inbox: Vec<PeerMessage> = last
                .iter()
                .filter(|m| t.deliver_from.contains(&m.sender))
                .cloned()
                .collect();
            let (r, m) = tick(&t.observation, &inbox, &mut mems[i]);
            reports.push(r);
            sent.push(m);
        }
        last = sent;
        world.end_tick(&reports);
    }
    let ticks = world.begin_tick();
    let t = ticks.into_iter().next().unwrap();
    let i = t.observation.agent as usize;
    let inbox = last
        .iter()
        .filter(|m| t.deliver_from.contains(&m.sender))
        .cloned()
        .collect();
    (t, inbox, mems[i].clone())
}

fn bench_decide(c: &mut Criterion) {
    let (t, inbox, mem) = snapshot(1000);
    c.bench_function("decide/paper-4.1/one-uav", |b| {
        b.iter_batched_ref(
            || mem.clone(),
            |m| black_box(decide(black_box(&t.observation), black_box(&inbox), m)),
            criterion::BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, bench_decide);
criterion_main!(benches);
