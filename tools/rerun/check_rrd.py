"""Check a Rerun recording that hawk wrote against the run folder it was written from.

    python3 check_rrd.py RUN.rrd RUN_DIR

Decodes the .rrd with rerun-sdk's own reader (`rerun.chunk.RrdReader`) and checks:
- the timelines (`sim_time` and `tick`, no other) and the declared view coordinates of world/;
- the entity paths: every UAV's point, path, trail, anchor and target line and its scalars of
  Figures 7–9, every threat with its path and trail, the targets, the task sphere, the comm
  links, the events and the summary;
- the number of time points: on the `tick` timeline, a UAV has one per row of agents.csv (and
  one more, empty, after its last row when the run went on without it), the targets and the
  comm links one per tick of world.csv, and `sim_time` = tick · dt;
- values at one tick: a UAV's position against agents.csv (as float32, which is what Rerun
  stores), its anchor against anchors.csv, and the links against the pairs of deliveries.csv;
- the kill and arrival markers against summary.json.

Prints one line per failed check and exits 1 if any failed, else prints what it checked.
"""

import json
import sys
import tomllib
from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow.csv as pacsv
from rerun.chunk import RrdReader

FIG_SCALARS = ["V", "chi_deg", "gamma_deg", "u", "u_safe", "n_x", "n_f", "h", "psi", "t_go",
               "distance_to_target"]


def read_csv(path):
    t = pacsv.read_csv(path)
    return {n: t[n].to_numpy(zero_copy_only=False) for n in t.column_names}


def decode(rrd):
    """entity path → list of (tick, component → list of instances), plus sim_time per tick."""
    rows = defaultdict(list)
    static = defaultdict(dict)
    sim_time = {}
    timelines = set()
    for chunk in RrdReader(rrd).stream():
        timelines |= set(chunk.timeline_names)
        batch = chunk.to_record_batch()
        cols = {n: batch.column(n) for n in batch.schema.names}
        entity = chunk.entity_path
        components = [n for n in cols if ":" in n]
        if chunk.is_static:
            for c in components:
                static[entity][c] = cols[c].to_pylist()[0]
            continue
        ticks = cols["tick"].to_pylist()
        if "sim_time" in cols:
            for k, d in zip(ticks, cols["sim_time"].cast("int64").to_pylist()):
                sim_time[k] = d  # nanoseconds
        values = {c: cols[c].to_pylist() for c in components}
        for n, k in enumerate(ticks):
            rows[entity].append((k, {c: values[c][n] for c in components}))
    for r in rows.values():
        r.sort(key=lambda x: x[0])
    return rows, static, sim_time, timelines


def main(rrd, run_dir):
    run_dir = Path(run_dir)
    errors = []

    def check(ok, message):
        if not ok:
            errors.append(message)
        return ok

    s = json.loads((run_dir / "summary.json").read_text())
    dt = float(tomllib.loads((run_dir / "scenario.toml").read_text())["dt"])
    a = read_csv(run_dir / "agents.csv")
    w = read_csv(run_dir / "world.csv")
    anchors = read_csv(run_dir / "anchors.csv")
    deliveries = read_csv(run_dir / "deliveries.csv")
    rows, static, sim_time, timelines = decode(rrd)
    entities = set(rows) | set(static)
    check(timelines == {"sim_time", "tick"}, f"timelines {sorted(timelines)}")
    axes = static["/world"].get("ViewCoordinates:xyz")
    # ViewDir: 1 up, 2 down, 3 right, 4 left, 5 forward, 6 back. z is down (hawk's frame).
    check(bool(axes) and axes[0][2] == 2, f"/world's view coordinates {axes}: z is not down")

    ids = sorted(set(a["id"].astype(int)))
    threats = sorted(set(w["id"][w["kind"] == "threat"].astype(int)))
    want = {"/world", "/summary", "/events", "/world/targets", "/world/task_sphere",
            "/world/comm/links"}
    for i in ids:
        want |= {f"/world/uav/{i}{e}" for e in ("", "/path", "/trail", "/anchor", "/target")}
        want |= {f"/uav/{i}/{name}" for name in FIG_SCALARS}
    want |= {f"/world/threat/{j}{e}" for j in threats for e in ("", "/path", "/trail")}
    for e in sorted(want - entities):
        check(False, f"entity {e} is missing")

    world_ticks = np.unique(w["tick"].astype(int))
    last_tick = int(world_ticks[-1])
    for i in ids:
        mine = a["id"] == i
        ticks = a["tick"][mine].astype(int)
        extra = 1 if ticks[-1] < last_tick else 0
        got = rows[f"/world/uav/{i}"]
        check(len(got) == len(ticks) + extra,
              f"UAV {i}: {len(got)} time points, agents.csv has {len(ticks)} rows (+{extra})")
    for e in ("/world/targets", "/world/comm/links", "/world/task_sphere"):
        check(len(rows[e]) == len(world_ticks),
              f"{e}: {len(rows[e])} time points, world.csv has {len(world_ticks)} ticks")
    bad = [k for k, ns in sim_time.items() if abs(ns - round(k * dt * 1e9)) > 1]
    check(not bad, f"sim_time is not tick · dt at ticks {bad[:5]}")

    # One UAV at one tick: the middle row of UAV 0.
    i = ids[0]
    mine = np.flatnonzero(a["id"] == i)
    r = mine[len(mine) // 2]
    k = int(a["tick"][r])
    at = dict(rows[f"/world/uav/{i}"])
    got = at.get(k, {}).get("Points3D:positions")
    want_pos = np.array([a["x"][r], a["y"][r], a["z"][r]], dtype=np.float32).tolist()
    check(got == [want_pos], f"UAV {i} at tick {k}: recorded {got}, agents.csv {want_pos}")

    ar = np.flatnonzero((anchors["tick"] == k) & (anchors["id"] == i))
    if check(len(ar) == 1, f"anchors.csv has no row for UAV {i} at tick {k}"):
        ar = ar[0]
        got = dict(rows[f"/world/uav/{i}/anchor"]).get(k, {}).get("Points3D:positions")
        if anchors["anchor"][ar] >= 0:
            want_a = np.array([anchors[c][ar] for c in ("ax", "ay", "az")], np.float32).tolist()
            check(got == [want_a], f"anchor of UAV {i} at tick {k}: {got}, anchors.csv {want_a}")
        else:
            check(not got, f"UAV {i} holds no anchor at tick {k} but one is drawn")

    # Links at the tick with the most delivered pairs.
    d_ticks = deliveries["tick"].astype(int)
    busiest = int(np.bincount(d_ticks).argmax())
    sel = d_ticks == busiest
    pairs = {tuple(sorted(p)) for p in zip(deliveries["sender"][sel].astype(int),
                                            deliveries["receiver"][sel].astype(int))}
    strips = dict(rows["/world/comm/links"]).get(busiest, {}).get("LineStrips3D:strips") or []
    check(len(strips) == len(pairs),
          f"tick {busiest}: {len(strips)} links drawn, deliveries.csv has {len(pairs)} pairs")

    killed = [u for u in s["uavs"] if u["status"] == "killed"]
    arrived = [u for u in s["uavs"] if u.get("arrival_time_s") is not None]
    kills = [e for e in entities if e.startswith("/world/events/kills/")]
    arrivals = [e for e in entities if e.startswith("/world/events/arrivals/")]
    check(len(kills) == len(killed), f"{len(kills)} kill markers, summary.json has {len(killed)}")
    check(len(arrivals) == len(arrived),
          f"{len(arrivals)} arrival markers, summary.json has {len(arrived)}")
    log = [v.get("TextLog:text") for _, v in rows["/events"]]
    check(len(log) >= len(killed) + len(arrived), f"the event log has {len(log)} entries")
    summary = static["/summary"].get("TextDocument:text")
    check(summary and s["scenario"] in summary[0], "the summary document is missing")

    for e in errors:
        print(e)
    if errors:
        return 1
    print(f"{rrd}: {len(entities)} entities, {len(world_ticks)} ticks, UAV {i} at tick {k}, "
          f"{len(pairs)} links at tick {busiest}, {len(kills)} kills, {len(arrivals)} arrivals: ok")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(64)
    sys.exit(main(sys.argv[1], sys.argv[2]))
