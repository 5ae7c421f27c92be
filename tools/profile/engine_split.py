#!/usr/bin/env python3
"""Where the in-process engine's instructions go, per agent-tick, for several swarm sizes.

Runs `hawk run --in-process --no-plots --no-latency` of paper-4.1 scaled as `hawk bench`
scales it (N UAVs, N + 4 targets — 16 at N = 6 —, N threats on the centre line, 2 s of sim
time) under valgrind's callgrind, and prints each layer's inclusive instruction count divided
by the run's agent-ticks. Instruction counts do not move with the load of a shared machine,
so two builds or two swarm sizes compare exactly; they are not times (a square root is one
instruction).

    python3 tools/profile/engine_split.py [--hawk target/release/hawk] [--n 6,16,32,64]

Needs valgrind (callgrind_annotate) and a release build with debug info (the workspace's
release profile has it). About 20 s of valgrind per 10 000 agent-ticks.
"""

import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile

from scenario import CONFIG, HAWK, run_hawk

# (label, function as callgrind names it, indent): inclusive counts, so a child is part of
# the row above it.
ROWS = [
    ("engine tick (world + agents + bus)", "hawk_launcher::engine::lockstep::play", 0),
    ("decide, all layers", "hawk_agent::decide::decide_timed", 1),
    ("allocation (21)-(23)", "hawk_agent::decide::allocate", 2),
    ("CBBA consensus", "hawk_agent::allocation::cbba::Cbba::consensus", 3),
    ("task sphere", "hawk_agent::allocation::sphere::task_sphere_with", 3),
    ("CBBA bundle", "hawk_agent::allocation::cbba::Cbba::build_bundle", 3),
    ("selection (24)-(31)", "hawk_agent::decide::select", 2),
    ("guidance (32)-(46)", "hawk_agent::decide::guide", 2),
    ("safety (47)-(58)", "hawk_agent::decide::protect", 2),
    ("world: observations + radio", "hawk_world::world::World::begin_tick_into", 1),
    ("world: step + referee", "hawk_world::world::World::end_tick", 1),
    ("referee (judge)", "hawk_world::referee::judge", 2),
]


def inclusive_counts(out_file):
    text = subprocess.run(
        ["callgrind_annotate", "--inclusive=yes", "--threshold=100", out_file],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    counts = {}
    line = re.compile(r"^\s*([\d,]+)\s+\([\s\d.]+%\)\s+\S*?:([^\s\[]+)")
    for row in text.splitlines():
        m = line.match(row)
        if not m:
            continue
        value, func = int(m.group(1).replace(",", "")), m.group(2)
        # One function can be listed once per source file it inlines from: keep the
        # largest (the function's own entry is its whole inclusive cost).
        counts[func] = max(counts.get(func, 0), value)
    return counts


def agent_ticks(summary, dt):
    ticks = summary["ticks"]
    total = 0
    for u in summary["uavs"]:
        end = u.get("end_time_s")
        total += ticks if end is None else math.ceil(end / dt)
    return total


def measure(hawk, config, n, duration):
    with tempfile.TemporaryDirectory(prefix="hawk-engine-split-") as tmp:
        out = os.path.join(tmp, "run")
        cg = os.path.join(tmp, "callgrind.out")
        valgrind = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={cg}"]
        run_hawk(valgrind, hawk, config, n, duration, out, ["--in-process", "--no-latency"])
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        with open(os.path.join(out, "scenario.toml")) as f:
            dt = float(re.search(r"^dt\s*=\s*([0-9.eE+-]+)", f.read(), re.M).group(1))
        return inclusive_counts(cg), agent_ticks(summary, dt)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hawk", default=HAWK)
    ap.add_argument("--config", default=CONFIG)
    ap.add_argument("--n", default="6,16,32,64")
    ap.add_argument("--duration", type=float, default=2.0)
    args = ap.parse_args()
    sizes = [int(x) for x in args.n.split(",")]
    results = []
    for n in sizes:
        print(f"callgrind: N = {n} ...", file=sys.stderr)
        results.append(measure(args.hawk, args.config, n, args.duration))
    head = "| kI per agent-tick | " + " | ".join(f"N = {n}" for n in sizes) + " |"
    print(head)
    print("|---|" + "---|" * len(sizes))
    for label, func, indent in ROWS:
        cells = []
        for counts, ticks in results:
            v = counts.get(func)
            k = None if v is None else v / ticks / 1000
            cells.append("n/a" if k is None else f"{k:.1f}" if k >= 1 else f"{k:.2f}")
        print(f"| {'  ' * indent}{label} | " + " | ".join(cells) + " |")
    print("| agent-ticks | " + " | ".join(str(t) for _, t in results) + " |")


if __name__ == "__main__":
    main()
