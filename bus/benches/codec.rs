//! Criterion: decoding one peer message frame as an agent does for every message a tick
//! delivers (`codec::decode_into`, which reads the payload directly), against bincode's serde
//! decode in place of the same bytes (what `decode_into` did before), at N = 6, 64 and 256
//! (CBBA tables N wide); and the same for the agent's own tick (N + 4 targets and N threats,
//! as `hawk bench` scales the scenario, and N − 1 senders delivered). With the `zenoh` feature, the run key's seal of the same frames
//! beside them (`zenoh::auth::Seal`: tagging a frame as it is published, checking one as it
//! is heard). `cargo bench -p hawk-bus --bench codec [--features zenoh]`.

use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, BenchmarkId, Criterion};
use hawk_bus::codec::{self, Wire, HEADER_LEN};
use hawk_bus::transport::AgentTick;
use hawk_model::msg::{CbbaTables, Observation, PeerMessage, Track};
use serde::Deserialize;
use std::hint::black_box;

fn message(n: usize) -> PeerMessage {
    PeerMessage {
        sender: 1,
        tick: 1234,
        pos: [1000.5, -2000.25, -1500.0],
        vel: [300.0, 12.5, -0.25],
        t_go: 61.7,
        target: 7,
        target_claim: 0.83,
        cbba: CbbaTables {
            generation: 3,
            winners: (0..n as i32)
                .map(|j| if j % 5 == 0 { -1 } else { j })
                .collect(),
            bids: (0..n).map(|j| 0.1 + j as f64 / 7.0).collect(),
            stamps: (0..n).map(|j| 12.34 + j as f64 * 0.01).collect(),
        },
    }
}

struct InPlace<'a, T>(&'a mut T);

impl<'de, T: Deserialize<'de>> serde::de::DeserializeSeed<'de> for InPlace<'_, T> {
    type Value = ();
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        T::deserialize_in_place(d, self.0)
    }
}

/// bincode's serde decode of `payload` in place into `place`, as `serde`/`n` of `g`.
fn serde_in_place<T: for<'de> Deserialize<'de>>(
    g: &mut BenchmarkGroup<'_, WallTime>,
    n: usize,
    payload: &[u8],
    place: &mut T,
) {
    let config = bincode::config::standard().with_limit::<{ codec::MAX_PAYLOAD }>();
    g.bench_with_input(BenchmarkId::new("serde", n), &payload, |b, p| {
        b.iter(|| {
            bincode::serde::seed_decode_from_slice(InPlace(&mut *place), black_box(p), config)
                .unwrap()
        })
    });
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("decode-peer");
    for n in [6usize, 64, 256] {
        let frame = codec::encode(&message(n), n).unwrap();
        let mut place = message(n);
        g.bench_with_input(BenchmarkId::new("direct", n), &frame, |b, f| {
            b.iter(|| codec::decode_into(black_box(f), n, &mut place).unwrap())
        });
        let payload = &frame[HEADER_LEN..];
        serde_in_place(&mut g, n, payload, &mut place);
    }
    g.finish();
}

fn tick(n: usize) -> AgentTick {
    let track = |i: usize| Track {
        id: i as u32,
        pos: [1000.5 * i as f64, -2000.25, -1500.0 + i as f64],
        vel: [-20.0, 12.5 + i as f64 / 3.0, 0.25],
    };
    AgentTick {
        observation: Observation {
            tick: 1234,
            t: 12.34,
            agent: 0,
            targets: (0..n + 4).map(track).collect(),
            threats: (0..n).map(track).collect(),
        },
        deliver_from: (1..n as u32).collect(),
        late: Vec::new(),
        stop: false,
    }
}

/// The payload's decode alone, the direct reader's against serde's (the frame's checks and
/// the tick's validation, the same for both, are left out).
fn bench_tick(c: &mut Criterion) {
    let mut g = c.benchmark_group("decode-tick");
    for n in [6usize, 64, 256] {
        let frame = codec::encode(&tick(n), n).unwrap();
        let mut place = tick(n);
        let payload = &frame[HEADER_LEN..];
        g.bench_with_input(BenchmarkId::new("direct", n), &payload, |b, p| {
            b.iter(|| AgentTick::decode_payload_into(black_box(p), &mut place).unwrap())
        });
        serde_in_place(&mut g, n, payload, &mut place);
    }
    g.finish();
}

/// What the run's key costs a frame: its tag appended when published, checked when heard.
#[cfg(feature = "zenoh")]
fn seal(c: &mut Criterion) {
    use hawk_bus::zenoh::auth::Seal;
    use hawk_bus::zenoh::RunKey;
    let key = RunKey::from_bytes(b"a benchmark's run key, 32 bytes.", "bench").unwrap();
    let seal = Seal::for_run(&key, "hawk-bench-run");
    let mut g = c.benchmark_group("seal-peer");
    for n in [6usize, 64, 256] {
        let frame = codec::encode(&message(n), n).unwrap();
        let topic = "hawk/hawk-bench-run/radio/1";
        let mut sealed = frame.clone();
        seal.sign(topic, &mut sealed);
        g.bench_with_input(BenchmarkId::new("sign", n), &frame, |b, f| {
            let mut out = Vec::with_capacity(f.len() + 16);
            b.iter(|| {
                out.clear();
                out.extend_from_slice(black_box(f));
                seal.sign(topic, &mut out);
            })
        });
        g.bench_with_input(BenchmarkId::new("open", n), &sealed, |b, f| {
            b.iter(|| seal.open(topic, black_box(f)).unwrap().len())
        });
    }
    g.finish();
}

#[cfg(not(feature = "zenoh"))]
fn seal(_: &mut Criterion) {}

criterion_group!(benches, bench, bench_tick, seal);
criterion_main!(benches);
