//! The iceoryx2 transport's lockstep tick allocates nothing of its own once the first ticks
//! have sized its buffers: the world's publish and collect, the agents' receive (tick, radio,
//! decoded inbox) and send. Each heap allocation is a malloc on the critical path of every
//! tick of a multi-process run, on every one of N + 1 processes; before the codec encoded in
//! place and decoded into reused values a 6-UAV run made ~150 of them per tick.
//!
//! What is left is iceoryx2's: 0.10 allocates one `Rc` per loaned sample
//! (`ChunkMutSharedState::new`, in `Publisher::loan_slice_uninit`), and every send loans one —
//! N ticks, N peer messages and N reports a tick. The test counts exactly that many, so a new
//! allocation of ours (or an iceoryx2 that stops allocating) shows up here.
//!
//! One thread plays the world and all agents in turn (publishing and sending never block,
//! and every wait finds its frame already there), so a thread-local switch can count exactly
//! the allocations of those calls.

// The builders are shared with the `it` binary, which uses them all; this one needs two.
#[allow(dead_code)]
mod common;

use common::{peer_message, report};

use hawk_bus::ipc;
use hawk_bus::run::RunId;
use hawk_bus::transport::{AgentPort, AgentTick, WorldPort};
use hawk_model::msg::{AgentReport, PeerMessage, Track};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::time::Duration;

struct Counting;

thread_local! {
    static ON: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

fn note() {
    // `try_with`: the allocator also runs while thread-locals are torn down.
    if ON.try_with(Cell::get).unwrap_or(false) {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
    }
}

// SAFETY: every call is forwarded to the system allocator unchanged; the counting touches
// only const-initialised thread-locals, which never allocate.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations(f: impl FnOnce()) -> u64 {
    COUNT.with(|c| c.set(0));
    ON.with(|on| on.set(true));
    f();
    ON.with(|on| on.set(false));
    COUNT.with(Cell::get)
}

const N: usize = 4;
const WAIT: Duration = Duration::from_secs(10);

/// Tick `k` for agent `i`: the targets and the links change from tick to tick, with at most
/// as many of each as the warm-up already had.
fn fill_tick(tick: &mut AgentTick, k: u64, i: u32) {
    tick.observation.tick = k;
    tick.observation.t = k as f64 * 0.01;
    tick.observation.agent = i;
    tick.observation.targets.clear();
    tick.observation
        .targets
        .extend((0..(k % 3 + 1) as u32).map(|j| Track {
            id: j,
            pos: [k as f64, f64::from(j), -100.0],
            vel: [1.0, 0.0, 0.0],
        }));
    tick.deliver_from.clear();
    if k > 0 {
        tick.deliver_from
            .extend((0..N as u32).filter(|&s| s != i && !(k + u64::from(s + i)).is_multiple_of(3)));
    }
    tick.stop = false;
}

#[test]
fn a_lockstep_tick_allocates_nothing_once_warm() {
    let run = RunId::unique("alloc");
    let mut agents: Vec<_> = (0..N as u32)
        .map(|id| ipc::agent_port(&run, id, N).expect("agent port"))
        .collect();
    let mut world = ipc::world_port(&run, N).expect("world port");
    world.wait_for_agents(WAIT).expect("agents connect");

    let all: Vec<u32> = (0..N as u32).collect();
    let mut ticks: Vec<AgentTick> = (0..N).map(|_| AgentTick::default()).collect();
    let mut got = vec![AgentTick::default(); N];
    let mut inboxes: Vec<Vec<PeerMessage>> = vec![Vec::new(); N];
    let mut reports: Vec<AgentReport> = Vec::with_capacity(N);
    let mut replies_k: Vec<(AgentReport, PeerMessage)> = (0..N as u32)
        .map(|i| (report(0, i), peer_message(0, i)))
        .collect();

    let mut play = |k: u64, world: &mut ipc::IpcWorld, count: bool| -> u64 {
        for (i, t) in ticks.iter_mut().enumerate() {
            fill_tick(t, k, i as u32);
        }
        for (r, p) in replies_k.iter_mut() {
            // A valid report and peer message of tick k, built without allocating.
            r.tick = k;
            r.telemetry.tick = k;
            p.tick = k;
        }
        let mut step = || {
            world.publish(&ticks).expect("publish");
            for (i, a) in agents.iter_mut().enumerate() {
                a.next_into(WAIT, &mut got[i], &mut inboxes[i])
                    .expect("tick");
                a.send(&replies_k[i].0, &replies_k[i].1).expect("send");
            }
            reports.clear();
            world
                .collect_into(k, &all, WAIT, &mut reports)
                .expect("collect");
        };
        let n = if count {
            allocations(step)
        } else {
            step();
            0
        };
        // What went through is what was sent.
        for i in 0..N {
            assert_eq!(got[i], ticks[i], "tick {k} agent {i}");
            let senders: Vec<u32> = inboxes[i].iter().map(|m| m.sender).collect();
            assert_eq!(senders, ticks[i].deliver_from, "tick {k} agent {i}");
        }
        assert_eq!(reports.len(), N, "tick {k}");
        n
    };
    for k in 0..30 {
        play(k, &mut world, false);
    }
    let per_tick: Vec<u64> = (30..80).map(|k| play(k, &mut world, true)).collect();
    // iceoryx2's one per sample sent: N ticks, N peer messages, N reports.
    let samples = 3 * N as u64;
    assert!(
        per_tick.iter().all(|&n| n == samples),
        "allocations per tick after warm-up (iceoryx2 makes {samples}): {per_tick:?}"
    );
    assert!(world.stats().rejected.is_empty());
    for a in &agents {
        assert!(a.stats().rejected.is_empty(), "{:?}", a.stats().rejected);
        assert_eq!(a.stats().missing_peers, 0);
    }
    drop(agents);
    drop(world);
    let left = ipc::remove_run(&run).expect("remove run");
    assert_eq!(left.alive, 0);
}
