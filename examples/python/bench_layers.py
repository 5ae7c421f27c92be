"""Decide latency of a Python layer (the NumPy VO-CBF of numpy_cbf.py) against hawk's Rust
`proposed`, in-process and multi-process, at N = 6 and N = 64; and the environment's steps per
second at N = 6. Prints a Markdown table (BENCHMARKS.md, "Python layers").

    PYTHONPATH=examples/python python examples/python/bench_layers.py
"""

import statistics
import time

import hawkswarm
from hawkswarm.env import HawkEnv


def scaled(n):
    # The swarm sizes of `hawk bench` (launcher/src/bench/mod.rs, scaled_sets).
    targets = 16 if n == 6 else n + 4
    return [f"n_uavs={n}", f"n_targets={targets}", f"n_threats={n}",
            "init.threat_region.placement=centre-line"]


def latency(run, key):
    agents = run.summary["latency"]["agents"]
    p50 = statistics.median(a[key]["p50"] for a in agents)
    p99 = statistics.median(a[key]["p99"] for a in agents)
    return p50, p99


rows = []
for n, duration in ((6, 20.0), (64, 3.0)):
    for in_process in (True, False):
        for method in ("proposed", "py:numpy_cbf:proposed"):
            r = hawkswarm.run("configs/paper-4.1.toml", safety=method, set=scaled(n),
                              duration=duration, in_process=in_process)
            d50, d99 = latency(r, "decide")
            c50, c99 = latency(r, "decide_cpu")
            s50, s99 = latency(r, "safety")
            rows.append((n, "in-process" if in_process else "multi-process", method,
                         d50, d99, c50, c99, s50, s99))

print("| N | mode | method | decide p50 (µs) | decide p99 | decide CPU p50 | CPU p99 | safety layer p50 | p99 |")
print("|---|---|---|---|---|---|---|---|---|")
for n, mode, m, *v in rows:
    print(f"| {n} | {mode} | `{m}` | " + " | ".join(f"{x:.1f}" for x in v) + " |")

env = HawkEnv("configs/paper-4.1.toml")
env.reset(seed=10)
steps, t0 = 0, time.perf_counter()
while env.agents and steps < 3000:
    env.step({a: (0.0, 0.0, 0.0) for a in env.agents})
    steps += 1
wall = time.perf_counter() - t0
print(f"\nenv steps per second, paper-4.1 (N = 6), zero corrections: {steps / wall:.0f} ({steps} steps in {wall:.2f} s)")
