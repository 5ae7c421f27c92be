//! The floor of `hawk bench`: the cost of the transport alone, below which the multi-process
//! runtime cannot go (over zenoh too, in a build with it: `run_floor_zenoh`). It is a bare iceoryx2 lockstep barrier with the runtime's process count,
//! services, wake-ups and frame sizes, but no codec and no guidance, so the runtime's time
//! over the floor's is what hawk itself adds (BENCHMARKS.md reports it as that ratio). The
//! `hawk bench` process plays the world; each agent is a `hawk floor-agent` process.
//!
//! A runtime agent drains the radio subscribers of the peers its tick delivers from, so the
//! floor agent drains the same ones: the world writes them, recorded from the in-process
//! run, at the head of each opaque tick frame ([`write_reads`]) — u16 count, then u16 ids,
//! little endian — and the floor agent reads them back ([`read_reads`]).

use super::probe::RssSampler;
use anyhow::{anyhow, Context};
use clap::Args;
use hawk_bus::ipc;
use hawk_bus::run::{OwnService, RunId};
use hawk_bus::transport::TransportError;
use hawk_bus::zenoh;
use hawk_engine::meter::CpuMeter;
use hawk_output::summary::CpuSection;
use hawk_runtime::error::{Classify, Failure};
use hawk_runtime::launch::Placement;
use hawk_runtime::process::{Children, Placed};
use nix::sys::prctl::set_pdeathsig;
use nix::sys::signal::Signal;
use std::ffi::OsString;
use std::time::{Duration, Instant};

const WAIT: Duration = Duration::from_secs(30);

/// How long the floor's processes wait for each other to connect (and for tick 0): [`WAIT`]
/// and half a second more per agent (startup grows with N: 21 s for the runtime at N = 128).
fn startup_wait(n: usize) -> Duration {
    WAIT + Duration::from_millis(500).saturating_mul(u32::try_from(n).unwrap_or(u32::MAX))
}

/// `hawk floor-agent`: one agent of the floor barrier.
#[derive(Debug, Clone, Args)]
pub struct FloorAgentArgs {
    /// The floor's iceoryx2 namespace.
    #[arg(long)]
    pub run_id: String,
    /// This agent's index in the barrier, 0 to n − 1.
    #[arg(long)]
    pub id: u32,
    /// Agents in the barrier.
    #[arg(long)]
    pub n: usize,
    /// Bytes of each report frame (the runtime's encoded AgentReport).
    #[arg(long)]
    pub report_bytes: usize,
    /// Bytes of each radio frame (the runtime's encoded PeerMessage).
    #[arg(long)]
    pub radio_bytes: usize,
    /// The floor world's zenoh endpoint: this agent joins it over zenoh instead of iceoryx2.
    #[arg(long, value_name = "tcp/ADDR:PORT")]
    pub connect: Option<String>,
}

/// Answers every tick with a report and a radio frame until the world leaves.
pub fn floor_agent_main(args: &FloorAgentArgs) -> Result<(), Failure> {
    set_pdeathsig(Signal::SIGKILL)
        .map_err(|e| anyhow!("pdeathsig: {e}"))
        .runtime()?;
    hawk_runtime::process::raise_open_files();
    if let Some(endpoint) = &args.connect {
        #[cfg(feature = "zenoh")]
        return zenoh_floor_agent(args, endpoint);
        #[cfg(not(feature = "zenoh"))]
        return Err(hawk_runtime::error::without_zenoh(&format!(
            "hawk floor-agent --connect {endpoint}"
        )));
    }
    let run = RunId::new(&args.run_id).bad_input()?;
    let mut port = ipc::agent_port(&run, args.id, args.n)
        .map_err(|e| anyhow!("floor agent {}: {e}", args.id))
        .runtime()?;
    let report = vec![0u8; args.report_bytes];
    let radio = vec![0u8; args.radio_bytes];
    let mut reads = Vec::with_capacity(args.n);
    loop {
        // The newest tick's list counts (an older one waiting means this agent fell behind).
        match port.next_raw(startup_wait(args.n), |frame| read_reads(frame, &mut reads)) {
            // The runtime's order: the peer message, then the report (which wakes the world).
            Ok(()) => port
                .drain_peers_raw(&reads)
                .and_then(|()| port.send_raw(OwnService::Radio, &radio))
                .and_then(|()| port.send_raw(OwnService::Report, &report))
                .runtime()?,
            Err(TransportError::Closed) => return Ok(()),
            Err(e) => return Err(Failure::Runtime(anyhow!("floor agent {}: {e}", args.id))),
        }
    }
}

/// The floor agent over zenoh: joins the floor world, then answers every tick frame with a
/// radio frame and a report frame (the runtime's order) until the world ends the ticks.
/// Peer frames arrive whether read or not (zenoh delivers them all to the agent's channel),
/// so there is nothing to drain.
#[cfg(feature = "zenoh")]
fn zenoh_floor_agent(args: &FloorAgentArgs, endpoint: &str) -> Result<(), Failure> {
    let endpoint = zenoh::Endpoint::parse(endpoint)
        .map_err(|e| anyhow!("--connect {e}"))
        .bad_input()?;
    // A floor across hosts is keyed as the runtime's run is: the key comes in the environment.
    let key = zenoh::RunKey::given(None)
        .map_err(|e| anyhow!("floor agent {}: {e}", args.id))
        .bad_input()?;
    let request = zenoh::JoinRequest::new(args.id, Some(args.run_id.clone()), String::new());
    let joined = zenoh::join(
        &endpoint,
        &request,
        startup_wait(args.n),
        &zenoh::Link::new(key.clone()),
    )
    .map_err(|e| anyhow!("floor agent {}: {e}", args.id))
    .runtime()?;
    let mut port = zenoh::ZenohAgent::open(joined, args.id, key.as_ref())
        .map_err(|e| anyhow!("floor agent {}: {e}", args.id))
        .runtime()?;
    let report = vec![0u8; args.report_bytes];
    let radio = vec![0u8; args.radio_bytes];
    loop {
        match port.next_raw(startup_wait(args.n), |_| {}) {
            Ok(()) => port
                .send_raw(OwnService::Radio, &radio)
                .and_then(|()| port.send_raw(OwnService::Report, &report))
                .runtime()?,
            Err(TransportError::Closed) => return Ok(()),
            Err(e) => return Err(Failure::Runtime(anyhow!("floor agent {}: {e}", args.id))),
        }
    }
}

/// Plays `ticks` lockstep ticks with `n` floor-agent processes over zenoh, the world (this
/// process) where `placed` listens and the agents where it puts them, keyed as the runtime's
/// run would be: the same barrier as [`run_floor`], through a zenoh router instead of shared
/// memory.
#[cfg(feature = "zenoh")]
pub fn run_floor_zenoh(
    n: usize,
    ticks: u64,
    frames: &Frames,
    placed: &Placement,
) -> anyhow::Result<FloorRun> {
    let sampler = RssSampler::start(std::process::id());
    let run = RunId::unique("floor");
    let endpoint = placed.free_endpoint()?;
    let fresh = placed.fresh_key()?;
    let key_env: Vec<_> = fresh.iter().map(zenoh::RunKey::env_var).collect();
    let key = match fresh {
        fresh @ Some(_) => fresh,
        None => zenoh::RunKey::given(None)?,
    };
    let setup = zenoh::Setup {
        run: run.to_string(),
        protocol: hawk_model::msg::PROTOCOL_VERSION,
        n_agents: n,
        max_delay: 0,
        payload: String::new(),
        proof: None,
    };
    let mut world = zenoh::ZenohWorld::listen(&endpoint, setup, zenoh::Link::new(key))
        .context("opening the floor world")?;
    let kids = spawn_agents(&run, n, frames, Some(&endpoint), placed, &key_env)?;
    world
        .wait_for_agents(startup_wait(n))
        .context("floor agents joining")?;
    // zenoh works on threads of its own, in the world and in every agent.
    let cpu = CpuMeter::start_all_threads(&kids.pids());
    barrier(world, kids, cpu, sampler, ticks, frames)
}

/// The floor world's side of a transport: the raw barrier's three moves.
trait FloorWorld {
    fn publish_raw(&mut self, frames: &[Vec<u8>]) -> Result<(), TransportError>;
    fn collect_raw(&mut self, deadline: Duration) -> Result<bool, TransportError>;
    fn end_ticks(&mut self);
}

impl FloorWorld for ipc::IpcWorld {
    fn publish_raw(&mut self, frames: &[Vec<u8>]) -> Result<(), TransportError> {
        ipc::IpcWorld::publish_raw(self, frames)
    }
    fn collect_raw(&mut self, deadline: Duration) -> Result<bool, TransportError> {
        ipc::IpcWorld::collect_raw(self, deadline)
    }
    fn end_ticks(&mut self) {
        ipc::IpcWorld::end_ticks(self)
    }
}

#[cfg(feature = "zenoh")]
impl FloorWorld for zenoh::ZenohWorld {
    fn publish_raw(&mut self, frames: &[Vec<u8>]) -> Result<(), TransportError> {
        zenoh::ZenohWorld::publish_raw(self, frames)
    }
    fn collect_raw(&mut self, deadline: Duration) -> Result<bool, TransportError> {
        zenoh::ZenohWorld::collect_raw(self, deadline)
    }
    fn end_ticks(&mut self) {
        zenoh::ZenohWorld::end_ticks(self)
    }
}

/// Starts the `n` floor-agent processes of `run` (over zenoh when `connect` names the
/// world's endpoint).
fn spawn_agents(
    run: &RunId,
    n: usize,
    frames: &Frames,
    connect: Option<&zenoh::Endpoint>,
    placed: &Placement,
    env: &[(OsString, OsString)],
) -> anyhow::Result<Children> {
    let mut kids = Children::with_capacity(n);
    for id in 0..n {
        let mut args: Vec<String> = vec![
            "floor-agent".to_owned(),
            "--run-id".to_owned(),
            run.as_str().to_owned(),
            "--id".to_owned(),
            id.to_string(),
            "--n".to_owned(),
            n.to_string(),
            "--report-bytes".to_owned(),
            frames.report_bytes.to_string(),
            "--radio-bytes".to_owned(),
            frames.radio_bytes.to_string(),
        ];
        if let Some(endpoint) = connect {
            args.extend(["--connect".to_owned(), endpoint.to_string()]);
        }
        let args: Vec<OsString> = args.into_iter().map(OsString::from).collect();
        let how = Placed {
            via: placed.agent_via(id).to_vec(),
            env: env.to_vec(),
        };
        kids.spawn_in(&format!("floor agent {id}"), &how, &args)?;
    }
    Ok(kids)
}

/// The barrier itself, once every agent is connected: `ticks` ticks of the runtime's frames,
/// timed and metered by `cpu` (started by the caller), then the runtime's teardown — the
/// agents see the end of the ticks and leave while the world still holds every service it
/// shares with them, so that it is the last owner of each and alone removes their storage.
/// (Dropping the world's ports first left the N agents to race for the last ownership of the
/// two wake-up events, and iceoryx2 warned, in about two of three `hawk bench` invocations,
/// that a static storage "was already removed".)
fn barrier<W: FloorWorld>(
    mut world: W,
    mut kids: Children,
    cpu: CpuMeter,
    sampler: RssSampler,
    ticks: u64,
    frames: &Frames,
) -> anyhow::Result<FloorRun> {
    let n = kids.pids().len();
    let mut tick_us = Vec::with_capacity(ticks as usize);
    let looped = Instant::now();
    let mut sent = frames.ticks.clone();
    for k in 0..ticks {
        for (i, frame) in sent.iter_mut().enumerate() {
            let at = usize::try_from(k).unwrap_or(usize::MAX).saturating_mul(n) + i;
            write_reads(frame, frames.reads.get(at).map_or(&[], Vec::as_slice));
        }
        let t0 = Instant::now();
        world.publish_raw(&sent)?;
        if !world.collect_raw(WAIT)? {
            return Err(anyhow!(
                "floor tick {k}: not every agent replied within {WAIT:?}"
            ));
        }
        tick_us.push(t0.elapsed().as_secs_f64() * 1e6);
    }
    let wall_s = looped.elapsed().as_secs_f64();
    let cpu = cpu
        .finish()
        .filter(|c| c.others_read == n)
        .and_then(|c| CpuSection::new(&c, ticks));
    world.end_ticks();
    for c in kids.iter_mut() {
        let s = c.wait().context("waiting for a floor agent")?;
        if !s.success() {
            return Err(anyhow!("a floor agent failed ({s})"));
        }
    }
    drop(world);
    let peaks = sampler.finish();
    Ok(FloorRun {
        ticks,
        wall_s,
        tick_us,
        cpu_per_tick_us: cpu.as_ref().map(|c| c.per_tick_us),
        cpu_agents_per_tick_us: cpu.as_ref().map(|c| c.agents_per_tick_us),
        agent_peak_rss_kib: peaks.get("floor-agent").copied(),
    })
}

/// Writes `ids` at the head of `frame` (u16 count, u16 ids, little endian), as many as fit.
pub fn write_reads(frame: &mut [u8], ids: &[u32]) {
    let Some((head, rest)) = frame.split_first_chunk_mut::<2>() else {
        return;
    };
    let ids = &ids[..ids.len().min(rest.len() / 2).min(usize::from(u16::MAX))];
    *head = (ids.len() as u16).to_le_bytes();
    for (slot, &id) in rest.chunks_exact_mut(2).zip(ids) {
        slot.copy_from_slice(&(id.min(u32::from(u16::MAX)) as u16).to_le_bytes());
    }
}

/// The ids [`write_reads`] put at the head of `frame`, into `out` (what does not fit the
/// frame is left out).
pub fn read_reads(frame: &[u8], out: &mut Vec<u32>) {
    out.clear();
    let Some(head) = frame.get(..2) else {
        return;
    };
    let count = usize::from(u16::from_le_bytes([head[0], head[1]]));
    out.extend(
        frame[2..]
            .chunks_exact(2)
            .take(count)
            .map(|c| u32::from(u16::from_le_bytes([c[0], c[1]]))),
    );
}

/// Frame sizes the floor reproduces.
#[derive(Debug, Clone)]
pub struct Frames {
    /// Agent i's tick frame.
    pub ticks: Vec<Vec<u8>>,
    /// The peers whose radio the runtime's agent i drains at tick k, at `k · n + i`
    /// (those tick k delivers from, on time or late), from the in-process run.
    pub reads: Vec<Vec<u32>>,
    /// Bytes of each report frame (the runtime's largest encoded AgentReport).
    pub report_bytes: usize,
    /// Bytes of each radio frame (the runtime's largest encoded PeerMessage).
    pub radio_bytes: usize,
    /// The runtime's scenario, so the floor's tick samples are the runtime's size.
    pub limits: ipc::TickLimits,
}

/// What one floor run measured.
#[derive(Debug, Clone)]
pub struct FloorRun {
    /// Ticks played.
    pub ticks: u64,
    /// Wall time of the ticks (s).
    pub wall_s: f64,
    /// Critical path of each tick (publish → every reply in), µs.
    pub tick_us: Vec<f64>,
    /// CPU time of the world thread and the agents per tick (µs), measured as the runtime's
    /// world measures its run (`latency.cpu`).
    pub cpu_per_tick_us: Option<f64>,
    /// Of which all agents'.
    pub cpu_agents_per_tick_us: Option<f64>,
    /// The largest floor-agent process's peak RSS (KiB), when it could be read.
    pub agent_peak_rss_kib: Option<u64>,
}

/// Plays `ticks` lockstep ticks with `n` floor-agent processes.
pub fn run_floor(
    n: usize,
    ticks: u64,
    frames: &Frames,
    placed: &Placement,
) -> anyhow::Result<FloorRun> {
    let run = RunId::unique("floor");
    let result = floor_run(&run, n, ticks, frames, placed);
    let cleaned = ipc::remove_run(&run);
    let r = result?;
    cleaned.map_err(|e| anyhow!("cleaning the floor's shared memory: {e}"))?;
    Ok(r)
}

fn floor_run(
    run: &RunId,
    n: usize,
    ticks: u64,
    frames: &Frames,
    placed: &Placement,
) -> anyhow::Result<FloorRun> {
    let sampler = RssSampler::start(std::process::id());
    let samples = usize::try_from(frames.limits.max_delay).unwrap_or(usize::MAX - 3) + 3;
    let tick_bytes = frames.ticks.iter().map(Vec::len).max().unwrap_or(0);
    hawk_runtime::process::check_capacity(n, frames.radio_bytes, samples, tick_bytes)?;
    let mut world =
        ipc::world_port_with(run, n, &frames.limits).context("opening the floor world's ports")?;
    let kids = spawn_agents(run, n, frames, None, placed, &[])?;
    world
        .wait_for_agents(startup_wait(n))
        .context("floor agents connecting")?;
    let cpu = CpuMeter::start(&kids.pids());
    barrier(world, kids, cpu, sampler, ticks, frames)
}

#[cfg(test)]
mod tests {
    use super::{read_reads, write_reads};

    #[test]
    fn the_read_list_survives_the_tick_frame() {
        let mut frame = vec![0xAB; 40];
        write_reads(&mut frame, &[0, 3, 63, 1023]);
        let mut out = vec![7];
        read_reads(&frame, &mut out);
        assert_eq!(out, [0, 3, 63, 1023]);
        // The rest of the frame keeps its size and bytes.
        assert_eq!(frame.len(), 40);
        assert!(frame[10..].iter().all(|&b| b == 0xAB));
        write_reads(&mut frame, &[]);
        read_reads(&frame, &mut out);
        assert!(out.is_empty());
    }

    #[test]
    fn a_list_longer_than_the_frame_is_cut_not_overrun() {
        let mut frame = vec![0; 7];
        write_reads(&mut frame, &[1, 2, 3, 4, 5]);
        let mut out = Vec::new();
        read_reads(&frame, &mut out);
        assert_eq!(out, [1, 2]);
        // A frame too short for a count, or a count beyond the frame, reads as far as it goes.
        read_reads(&[5], &mut out);
        assert!(out.is_empty());
        read_reads(&[9, 0, 4, 0], &mut out);
        assert_eq!(out, [4]);
    }
}
