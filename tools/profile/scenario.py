"""What both profilers run: `hawk bench`'s scenario, paper-4.1 scaled to N UAVs
(`hawk_launcher::bench::scaled_sets`), through `hawk run`."""

import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HAWK = os.path.join(ROOT, "target", "release", "hawk")
CONFIG = os.path.join(ROOT, "configs", "paper-4.1.toml")


def scaled_sets(n):
    """N UAVs, N + 4 targets (16 at N = 6), N threats on the centre line."""
    targets = 16 if n == 6 else n + 4
    return [
        f"n_uavs={n}",
        f"n_targets={targets}",
        f"n_threats={n}",
        "init.threat_region.placement=centre-line",
    ]


def run_hawk(prefix, hawk, config, n, duration, out, extra=()):
    """`prefix hawk run config` of the scaled scenario into `out`; exits on a failure other
    than a mission that failed (exit 1: a short run ends with UAVs still flying)."""
    cmd = list(prefix) + [hawk, "run", config, "--no-plots", "--quiet",
                          "--duration", str(duration), "--out", out] + list(extra)
    for s in scaled_sets(n):
        cmd += ["--set", s]
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode not in (0, 1):
        sys.exit(f"{' '.join(cmd)}: exit {run.returncode}\n{run.stderr}")
