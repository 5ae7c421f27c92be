#!/usr/bin/env python3
"""Where a multi-process run's CPU goes, per tick: the world process and the average agent
process, split into what the tick does (wake-ups, iceoryx2, codec, decide, world step, ...).

Plays paper-4.1 scaled as `hawk bench` scales it (N UAVs, N + 4 targets — 16 at N = 6 —,
N threats on the centre line) over iceoryx2 under `perf record -e cpu-clock -g` (the
sampler that works in a VM without hardware counters), then sorts every sample of the
run's processes by the first rule its stack matches (RULES, in order). Only the samples
between the first and the last one of the world process in its tick code (`TICK_CODE` as
the sampled function) are the ticks' (what comes before and after is start-up, the
folder written at the end, teardown); the per-tick
figures are each category's share of those samples times the CPU per tick the run itself
accounts (summary.json's `latency.cpu`, read from the scheduler without perf's own cost),
or samples x period / ticks for a run without that account.

    python3 tools/profile/runtime_split.py [--n 6] [--duration 30] [--no-latency] [--hawk ...]

With SPLIT_SHOW=<category> in the environment it also prints, on stderr, the sampled
functions of that category's samples, most frequent first.

Needs `perf`. User-space stacks are frame-pointer stacks of a build without frame pointers:
a sample is sorted mostly by its leaf function (inlined code counts as its caller) and, in
the kernel, by its whole kernel stack.
"""

import argparse
import collections
import json
import os
import re
import subprocess
import sys
import tempfile

from scenario import CONFIG, HAWK, run_hawk

FREQ = 2000

# (category, pattern over the sample's stack text); the first match wins.
RULES = [
    ("start-up/teardown", r"execve|_dl_|exit_mmap|do_exit|toml|__x64_sys_munmap|do_unlinkat"),
    ("iceoryx2 registry (files)", r"ext4_|do_sys_openat|getdents|iterate_dir|__x64_sys_mmap|"
                                  r"__x64_sys_fcntl|statx|newfstat"),
    ("instrumentation", r"hdrhistogram|task_sched_runtime|posix_cpu_clock|clock_gettime|Instant"),
    ("waking others", r"sock_def_readable|unix_dgram_sendmsg|__sys_sendto|Notifier|notify"),
    ("waiting, switching", r"finish_task_switch|__schedule|__skb_wait_for_more_packets|"
                           r"recvfrom|recvmsg|timed_wait|Listener|Waiter|hrtimer"),
    ("decide", r"hawk_agent::"),
    ("radio medium", r"hawk_world::medium|comm::in_range"),
    ("world step", r"hawk_world::|hawk_launcher::engine"),
    ("codec", r"bincode|serde|hawk_bus::codec|validate|Wire"),
    ("inbox, pending", r"HeardFrames|inbox|pending"),
    ("iceoryx2 send", r"Publisher|publisher::|loan|send_sample|Sender|SampleMut|reclaim|"
                      r"retrieve_returned|send_frame"),
    ("iceoryx2 receive", r"Subscriber|subscriber::|Receiver|receive|update_connections|"
                         r"base_address|release_chunk"),
    ("dynamics, model", r"hawk_model::"),
    ("recording", r"ryu|csv::|fmt::|Display|BufWriter|Recorder"),
    ("memcpy, malloc", r"memmove|memcpy|memset|malloc|free|_int_"),
    ("other kernel", r"\[kernel"),
    ("other", r""),
]
COMPILED = [(c, re.compile(p)) for c, p in RULES]
# What the world process runs only while it plays ticks: stepping the world, encoding ticks
# and decoding reports (start-up parses TOML, not bincode).
TICK_CODE = re.compile(r"hawk_world::|bincode|hawk_bus::codec")


def samples(perf_data):
    """(pid, tid, time in s, stack text) of every sample."""
    text = subprocess.run(
        ["perf", "script", "-i", perf_data, "-F", "pid,tid,time,ip,sym,dso"],
        check=True,
        capture_output=True,
        text=True,
        errors="replace",
    ).stdout
    for block in text.split("\n\n"):
        lines = block.strip().splitlines()
        head = lines[0].replace("/", " ").split() if lines else []
        if len(head) < 3 or not head[0].isdigit():
            continue
        yield int(head[0]), int(head[1]), float(head[2].rstrip(":")), "\n".join(lines[1:])


def categorise(stack):
    # The last rule matches anything.
    return next(cat for cat, pat in COMPILED if pat.search(stack))


def leaf(stack):
    """The sampled function of a stack (its first frame, without the address)."""
    return (stack.splitlines() or [" ?"])[0].split(None, 1)[-1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hawk", default=HAWK)
    ap.add_argument("--config", default=CONFIG)
    ap.add_argument("--n", type=int, default=6)
    ap.add_argument("--duration", type=float, default=30.0, help="sim seconds")
    ap.add_argument("--no-latency", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="hawk-runtime-split-") as tmp:
        out = os.path.join(tmp, "run")
        data = os.path.join(tmp, "perf.data")
        perf = ["perf", "record", "-e", "cpu-clock", "-F", str(FREQ), "-g", "-o", data, "--"]
        run_hawk(perf, args.hawk, args.config, args.n, args.duration, out,
                 ["--no-latency"] if args.no_latency else [])
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        procs = summary["processes"]
        role = {procs["world_pid"]: "world"}
        role.update({p: "agent" for p in procs["agent_pids"]})
        # Main threads only, as the run's CPU account (the world's folder writer and
        # iceoryx2's or zenoh's own threads are counted apart).
        every = [(pid, tid, t, st) for pid, tid, t, st in samples(data) if pid in role]
    side = collections.Counter(role[pid] for pid, tid, _, _ in every if tid != pid)
    main_threads = [(role[pid], t, st) for pid, tid, t, st in every if tid == pid]
    ticking = [t for r, t, st in main_threads if r == "world" and TICK_CODE.search(leaf(st))]
    # The window is only as good as its ends: a run of a few hundred short ticks may leave a
    # handful of world-step samples, all near one end.
    if len(ticking) < 20:
        sys.exit(f"{len(ticking)} samples of the world's tick code: too short a run to find "
                 f"its ticks, give a longer --duration")
    first, last = min(ticking), max(ticking)
    show = os.environ.get("SPLIT_SHOW")
    counts = {"world": collections.Counter(), "agent": collections.Counter()}
    outside = collections.Counter()
    shown = collections.Counter()
    for r, t, st in main_threads:
        if not first <= t <= last:
            outside[r] += 1
            continue
        c = categorise(st)
        counts[r][c] += 1
        if c == show:
            shown[(r, leaf(st)[:90])] += 1
    for (r, name), k in shown.most_common(25):
        print(k, r, name, file=sys.stderr)
    ticks = summary["ticks"]
    n_agents = len(procs["agent_pids"])
    us = 1e6 / FREQ
    cpu = summary["latency"].get("cpu") if summary.get("latency") else None
    print(f"N = {args.n}, {ticks} ticks, {'no latency' if args.no_latency else 'timed'}; "
          f"µs per tick (world) and per agent per tick (agent), and % of each role's "
          f"steady CPU")
    if cpu:
        print(f"the run's own account: world {cpu['world_per_tick_us']:.1f} µs/tick, agent "
              f"{cpu['agents_per_tick_us'] / n_agents:.1f} µs/tick")
    cats = [c for c, _ in RULES]
    steady = {r: sum(counts[r].values()) for r in counts}
    # µs per tick of one sample: from the run's own CPU account where there is one.
    per_sample = {r: us / ticks for r in counts}
    per_sample["agent"] /= n_agents
    if cpu:
        per_sample["world"] = cpu["world_per_tick_us"] / max(steady["world"], 1)
        per_sample["agent"] = cpu["agents_per_tick_us"] / n_agents / max(steady["agent"], 1)
    print("| category | world µs/tick | world % | agent µs/tick | agent % |")
    print("|---|---|---|---|---|")
    for c in cats:
        w, a = counts["world"][c], counts["agent"][c]
        if w == 0 and a == 0:
            continue
        print(f"| {c} | {w * per_sample['world']:.1f} | {100 * w / max(steady['world'], 1):.1f} | "
              f"{a * per_sample['agent']:.1f} | {100 * a / max(steady['agent'], 1):.1f} |")
    print(f"| **total** | {steady['world'] * per_sample['world']:.1f} | 100 | "
          f"{steady['agent'] * per_sample['agent']:.1f} | 100 |")
    print(f"perf's samples: world {steady['world'] * us / ticks:.1f} µs/tick, agent "
          f"{steady['agent'] * us / ticks / n_agents:.1f} µs/tick (perf's own cost included)")
    print(f"other threads of the processes, left out: world {side['world'] * us / 1e3:.0f} ms, "
          f"agents {side['agent'] * us / 1e3:.0f} ms")
    print(f"before and after the world's ticks, left out: world "
          f"{outside['world'] * us / 1e3:.0f} ms, agents {outside['agent'] * us / 1e3 / n_agents:.0f} "
          f"ms each; ticking window {last - first:.2f} s")


if __name__ == "__main__":
    main()
