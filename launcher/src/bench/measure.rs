//! The runtime and in-process legs of `hawk bench`, and what they report.

use super::probe::RssSampler;
use anyhow::{anyhow, Context};
use hawk_bus::codec;
use hawk_engine::{run_in_process, run_in_process_with, InProcessOptions, Recorder, RunSpec, Tap};
use hawk_model::msg::{AgentReport, PeerMessage, StateMsg, Telemetry, WorldRow};
use hawk_output::summary::{LatencySection, Summary};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

/// Percentile `q` (0..=1) of `xs` by nearest rank; None when empty.
pub fn percentile(xs: &[f64], q: f64) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    Some(v[rank - 1])
}

/// The median of `xs`: [`percentile`] 0.5, the lower middle sample of an even count; `None`
/// when empty.
pub fn median(xs: &[f64]) -> Option<f64> {
    percentile(xs, 0.5)
}

/// Watches one in-process run for what the other legs need: the first tick at which every
/// agent reported a conflict-free CBBA allocation, and the largest encoded report and peer
/// message (sampled every [`SIZE_EVERY`] ticks, so encoding stays off the timed run's path).
struct Capture {
    n: usize,
    converged_at: Option<u64>,
    tick: u64,
    all_converged: bool,
    report_bytes: usize,
    radio_bytes: usize,
    deliver_from: Vec<usize>,
    /// Per tick k and receiver i, at `k · n + i`: the senders that tick delivers from.
    reads: Vec<Vec<u32>>,
}

const SIZE_EVERY: u64 = 25;

impl Recorder for Capture {
    fn world_rows(&mut self, _rows: &[WorldRow]) {}
    fn agent_row(&mut self, row: &Telemetry) {
        if row.tick != self.tick {
            self.close_tick();
            self.tick = row.tick;
            self.all_converged = true;
        }
        self.all_converged &= row.cbba_converged;
        if row.tick.is_multiple_of(SIZE_EVERY) {
            let report = AgentReport {
                agent: row.id,
                tick: row.tick,
                telemetry: row.clone(),
                next: StateMsg {
                    pos: row.pos,
                    speed: row.speed,
                    chi: row.chi,
                    gamma: row.gamma,
                },
            };
            if let Ok(f) = codec::encode(&report, self.n) {
                self.report_bytes = self.report_bytes.max(f.len());
            }
        }
    }
    fn deliveries(&mut self, tick: u64, receiver: u32, from: &[u32]) {
        if let Some(d) = self.deliver_from.get_mut(receiver as usize) {
            *d = (*d).max(from.len());
        }
        self.reads_of(tick, receiver).extend_from_slice(from);
    }
    fn late_deliveries(&mut self, tick: u64, receiver: u32, late: &[(u32, u64)]) {
        let reads = self.reads_of(tick, receiver);
        reads.extend(late.iter().map(|&(sender, _)| sender));
        reads.sort_unstable();
        reads.dedup();
    }
}

/// The largest peer message an agent sent (encoded), sampled every `SIZE_EVERY` ticks.
struct RadioSize {
    n: usize,
    bytes: usize,
}

impl Tap for RadioSize {
    fn peer_message(&mut self, msg: &PeerMessage) {
        if msg.tick.is_multiple_of(SIZE_EVERY) {
            if let Ok(f) = codec::encode(msg, self.n) {
                self.bytes = self.bytes.max(f.len());
            }
        }
    }
}

impl Capture {
    fn reads_of(&mut self, tick: u64, receiver: u32) -> &mut Vec<u32> {
        let at = usize::try_from(tick)
            .unwrap_or(usize::MAX)
            .saturating_mul(self.n)
            .saturating_add(receiver as usize);
        if self.reads.len() <= at {
            self.reads.resize_with(at + 1, Vec::new);
        }
        &mut self.reads[at]
    }

    fn close_tick(&mut self) {
        if self.converged_at.is_none() && self.all_converged && self.tick > 0 {
            self.converged_at = Some(self.tick);
        }
    }
}

/// What the in-process leg found.
pub struct InProcess {
    /// Ticks the run played.
    pub ticks: u64,
    /// Wall time of each repeat (s), timed with no recorder.
    pub wall_s: Vec<f64>,
    /// First tick at which every agent's CBBA allocation was conflict-free (one CBBA round per
    /// tick); `None` if never.
    pub cbba_converged_tick: Option<u64>,
    /// The frames and per-tick radio reads for the floor to reproduce.
    pub frames: super::floor::Frames,
}

/// Plays `spec` once to capture sizes and convergence, then `repeat` times timed.
pub fn in_process(spec: &RunSpec, repeat: usize) -> anyhow::Result<InProcess> {
    let n = spec.scenario.n_uavs;
    let mut cap = Capture {
        n,
        converged_at: None,
        tick: 0,
        all_converged: false,
        report_bytes: 0,
        radio_bytes: 0,
        deliver_from: vec![0; n],
        reads: Vec::new(),
    };
    let mut radio = RadioSize { n, bytes: 0 };
    let opts = InProcessOptions {
        tap: Some(&mut radio),
        ..InProcessOptions::default()
    };
    let (world, _) = run_in_process_with(spec, &mut cap, opts)?;
    cap.radio_bytes = radio.bytes;
    cap.close_tick();
    let ticks = world.tick();
    let mut wall_s = Vec::with_capacity(repeat);
    for _ in 0..repeat {
        let t0 = Instant::now();
        run_in_process(spec, &mut ())?;
        wall_s.push(t0.elapsed().as_secs_f64());
    }
    // Tick frames: the world's first tick, each listing as many peers as it ever delivered.
    let init = spec.scenario.initial_state(spec.seed);
    let mut w = hawk_world::World::new(spec.world_config(), &init);
    let mut ticks_out = Vec::with_capacity(n);
    for mut t in w.begin_tick() {
        let i = t.observation.agent as usize;
        t.deliver_from = (0..n as u32)
            .filter(|&j| j as usize != i)
            .take(cap.deliver_from[i])
            .collect();
        ticks_out.push(codec::encode(&t, n).map_err(|e| anyhow!("encoding a tick: {e}"))?);
    }
    Ok(InProcess {
        ticks,
        wall_s,
        cbba_converged_tick: cap.converged_at,
        frames: super::floor::Frames {
            ticks: ticks_out,
            reads: cap.reads,
            report_bytes: cap.report_bytes,
            radio_bytes: cap.radio_bytes,
            limits: hawk_bus::ipc::TickLimits {
                targets: spec.scenario.n_targets,
                threats: spec.scenario.n_threats,
                max_delay: spec.scenario.faults.max_delay(),
            },
        },
    })
}

/// What one multi-process run reported.
pub struct Runtime {
    /// Ticks played (`ticks` of its summary.json).
    pub ticks: u64,
    /// Wall time of the world loop (s, `wall_time_s` of its summary.json).
    pub wall_s: f64,
    /// From the world's start until every agent was connected (s, `processes.startup_s`).
    pub startup_s: Option<f64>,
    /// The summary's `latency` section, when the run wrote one.
    pub latency: Option<LatencySection>,
    /// The world process's peak RSS (KiB, VmHWM) as sampled from /proc while it ran.
    pub sampled_world_rss_kib: Option<u64>,
    /// The largest agent process's peak RSS (KiB, VmHWM) as sampled from /proc while it ran.
    pub sampled_agent_rss_kib: Option<u64>,
}

/// How the runtime leg runs `hawk run`.
#[derive(Debug, Clone, Copy)]
pub struct RuntimeLeg<'a> {
    /// With `--no-latency`.
    pub no_latency: bool,
    /// Over this transport.
    pub transport: hawk_runtime::Transport,
    /// `--listen`.
    pub listen: Option<std::net::IpAddr>,
    /// `--agents-via`, each.
    pub agents_via: &'a [String],
}

/// `hawk run` of the scenario as a child (the real launcher, world and agents), into `out`.
pub fn runtime(
    config: &Path,
    sets: &[String],
    duration: f64,
    out: &Path,
    leg: &RuntimeLeg,
) -> anyhow::Result<Runtime> {
    let exe = std::env::current_exe().context("locating the hawk executable")?;
    let mut cmd = Command::new(exe);
    cmd.arg("run").arg(config);
    for s in sets {
        cmd.args(["--set", s]);
    }
    cmd.args([
        "--duration",
        &duration.to_string(),
        "--force",
        "--no-plots",
        "--quiet",
    ])
    .arg("--out")
    .arg(out)
    .stdin(Stdio::null());
    if leg.no_latency {
        cmd.arg("--no-latency");
    }
    cmd.args(["--transport", super::transport_name(leg.transport)]);
    if let Some(ip) = leg.listen {
        cmd.args(["--listen", &ip.to_string()]);
    }
    for via in leg.agents_via {
        cmd.args(["--agents-via", via]);
    }
    let mut child = cmd.spawn().context("starting hawk run")?;
    let sampler = RssSampler::start(child.id());
    let status = child.wait().context("waiting for hawk run")?;
    let peaks = sampler.finish();
    // Exit 1 only says the mission is not won within the few seconds benchmarked.
    if !matches!(status.code(), Some(0 | 1)) {
        return Err(anyhow!("hawk run failed ({status})"));
    }
    read_runtime(out, &peaks)
}

/// The runtime leg's figures from the run folder `out` (its summary.json) and the RSS `peaks`
/// sampled while it ran.
fn read_runtime(out: &Path, peaks: &BTreeMap<String, u64>) -> anyhow::Result<Runtime> {
    let summary = Summary::read(&out.join("summary.json"))?;
    Ok(Runtime {
        ticks: summary.ticks,
        wall_s: summary.wall_time_s,
        startup_s: summary.processes.map(|p| p.startup_s),
        latency: summary.latency,
        sampled_world_rss_kib: peaks.get("world").copied(),
        sampled_agent_rss_kib: peaks.get("agent").copied(),
    })
}

#[cfg(test)]
mod tests {
    use super::in_process;
    use crate::input::load_scenario;
    use hawk_engine::{run_in_process, Recorder, RunSpec};
    use hawk_model::msg::{Telemetry, WorldRow};
    use std::path::Path;

    /// The runtime leg reads the child's summary.json into the typed summary; a malformed one
    /// is refused naming the file and the key.
    #[test]
    fn the_runtime_leg_reads_summary_json_typed() {
        let dir = std::env::temp_dir().join(format!("hawk-bench-summary-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let text = include_str!("../../../output/tests/data/summary-multi-process.json");
        std::fs::write(dir.join("summary.json"), text).unwrap();
        let peaks = std::collections::BTreeMap::from([("agent".to_owned(), 7u64)]);
        let r = super::read_runtime(&dir, &peaks).unwrap();
        assert_eq!(r.ticks, 75);
        assert!(r.wall_s > 0.0 && r.startup_s.is_some());
        assert_eq!(r.latency.as_ref().map(|l| l.agents.len()), Some(1));
        assert_eq!(
            (r.sampled_agent_rss_kib, r.sampled_world_rss_kib),
            (Some(7), None)
        );
        std::fs::write(
            dir.join("summary.json"),
            text.replacen("\"wall_time_s\": ", "\"wall_time_s\": \"soon\", \"x\": ", 1),
        )
        .unwrap();
        let e = super::read_runtime(&dir, &peaks).err().unwrap().to_string();
        std::fs::remove_dir_all(&dir).ok();
        assert!(
            e.contains("summary.json: key `wall_time_s`: invalid type"),
            "{e}"
        );
    }

    /// Every delivery of the run, by (tick, receiver).
    #[derive(Default)]
    struct Log(Vec<(u64, u32, Vec<u32>)>);
    impl Recorder for Log {
        fn world_rows(&mut self, _rows: &[WorldRow]) {}
        fn agent_row(&mut self, _row: &Telemetry) {}
        fn deliveries(&mut self, tick: u64, receiver: u32, from: &[u32]) {
            self.0.push((tick, receiver, from.to_vec()));
        }
    }

    /// The floor drains, per tick and agent, the peers the runtime's agent drains: the ones
    /// that tick delivers from.
    #[test]
    fn the_floor_reads_what_the_radio_delivered() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/paper-4.1.toml");
        let scenario = load_scenario(&path, &super::super::scaled_sets(6)).unwrap();
        let spec = RunSpec {
            seed: scenario.seed,
            method: scenario.safety,
            duration: 0.2,
            scenario,
        };
        let got = in_process(&spec, 0).unwrap();
        let mut log = Log::default();
        run_in_process(&spec, &mut log).unwrap();
        let n = spec.scenario.n_uavs;
        assert!(log.0.iter().any(|(_, _, from)| !from.is_empty()));
        for (tick, receiver, from) in &log.0 {
            let at = *tick as usize * n + *receiver as usize;
            let reads = got.frames.reads.get(at).map_or(&[][..], Vec::as_slice);
            assert_eq!(reads, &from[..], "tick {tick}, agent {receiver}");
        }
    }
}
