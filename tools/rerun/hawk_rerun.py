"""Write a Rerun recording (.rrd) of one finished hawk run folder.

    python3 hawk_rerun.py RUN_DIR OUT.rrd
    python3 hawk_rerun.py --check       # exit 0 when rerun-sdk imports

`hawk view RUN_DIR` and `hawk run … --rerun` run this script (from a copy built into the
`hawk` binary, fed on standard input) after checking that RUN_DIR is a finished run folder.
It reads only the folder: agents.csv, world.csv, summary.json, scenario.toml and, when present,
deliveries.csv and anchors.csv (which `hawk run --rerun` writes). The recording has two
timelines, `sim_time` (s) and `tick`, and holds

- world/ (3D, z down, declared so "up" is up in the viewer): each UAV (`world/uav/<i>`), its
  trail (the flight so far) and, faint, its whole path, its anchor (`…/anchor`, as the agent
  derived it) and a line to the target it chose (`…/target`); each threat while it is alive,
  its trail and path; the targets; the task sphere (22) of the targets; the comm links
  delivered at each tick (`world/comm/links`, one line per pair that heard each other, either
  way, on time or late); kills, collisions and arrivals as markers (`world/events/*`);
- uav/<i>/…: the scalars of Figures 7–9 (V, χ, γ, |u|, |u_safe|, n_x, n_f, h, ψ, t_go and the
  distance to the chosen target);
- events: kills, collisions, arrivals, lost and re-admitted agents, as a text log;
- summary: the run's outcome as a text document.

Exit status: 0 written, 2 rerun-sdk missing or Python older than 3.11 (one line says what to
install), 3 anything else (one line says what), 64 bad usage.
"""

import json
import sys
from pathlib import Path

REQUIRED = "0.47.0"  # rerun-sdk, as pinned in requirements.txt beside this file

if sys.version_info < (3, 11):  # tomllib
    print(f"the recording needs Python 3.11 or newer; {sys.executable} is "
          f"{sys.version.split()[0]}: pip install -r tools/rerun/requirements.txt into a newer one",
          file=sys.stderr)
    sys.exit(2)
import tomllib  # noqa: E402

try:
    import rerun as rr
    import rerun.blueprint as rrb
    import numpy as np  # rerun-sdk's dependencies
    import pyarrow.csv as pacsv
except ImportError as e:
    print(
        f"rerun-sdk {REQUIRED} is not installed for {sys.executable} (no module {e.name}): "
        "pip install -r tools/rerun/requirements.txt",
        file=sys.stderr,
    )
    sys.exit(2)

UAV_COLOURS = [
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
]
THREAT = (220, 20, 20)
TARGET = (40, 40, 40)
LINK = (60, 170, 90, 140)


def read_csv(path):
    """The CSV as a dict of numpy columns (empty cells as NaN)."""
    table = pacsv.read_csv(path)
    return {name: table[name].to_numpy(zero_copy_only=False) for name in table.column_names}


def times(tick, dt):
    """The two timelines for these ticks."""
    return [rr.TimeColumn("tick", sequence=tick), rr.TimeColumn("sim_time", duration=tick * dt)]


def per_tick(entity, ticks, dt, column, lengths):
    """Sends `column` (an archetype's .columns(...)) with `lengths[k]` instances at ticks[k]."""
    rr.send_columns(entity, indexes=times(ticks, dt), columns=column.partition(lengths))


TRAIL_STEP = 25  # ticks between a trail's points, and between its updates


def paths(base, tick, pos, colour, dt, width):
    """`base/path`: the whole flight, faint and static; `base/trail`: the flight so far,
    one point every TRAIL_STEP ticks, redrawn every TRAIL_STEP ticks."""
    faint = (*colour[:3], 70)
    rr.log(f"{base}/path", rr.LineStrips3D([pos], colors=[faint], radii=[-0.75]), static=True)
    at = np.arange(0, len(tick), TRAIL_STEP)
    if len(at) < 2:
        return
    strips = [pos[: k + 1 : TRAIL_STEP] for k in at[1:]]
    rr.log(f"{base}/trail", rr.LineStrips3D.from_fields(colors=[colour], radii=[-width]),
           static=True)
    rr.send_columns(f"{base}/trail", indexes=times(tick[at[1:]], dt),
                    columns=rr.LineStrips3D.columns(strips=strips))


def norm(a, prefix):
    """‖(prefix_x, prefix_y, prefix_z)‖ per row."""
    return np.sqrt(a[f"{prefix}_x"] ** 2 + a[f"{prefix}_y"] ** 2 + a[f"{prefix}_z"] ** 2)


def summary_markdown(s):
    """The outcome of summary.json as Markdown."""
    lines = [
        f"# {s['scenario']}, seed {s['seed']}, {s['method']} ({s['mode']})",
        "",
        f"**{'success' if s['success'] else 'failed'}**"
        + (f": {s['failure']}" if s.get("failure") else ""),
        "",
        f"- ended at t = {s['end_time_s']:.2f} s after {s['ticks']} ticks",
    ]
    if s.get("arrival_spread_s") is not None:
        lines.append(f"- arrival spread {s['arrival_spread_s']:.3f} s")
    m = s.get("messages", {})
    if m:
        lines.append("- messages: " + ", ".join(f"{k} {v}" for k, v in m.items()))
    lines += ["", "| UAV | status | anchor | target | arrival (s) | closest threat (m) |",
              "|---|---|---|---|---|---|"]
    for u in s["uavs"]:
        arr = "" if u.get("arrival_time_s") is None else f"{u['arrival_time_s']:.3f}"
        thr = "" if u.get("min_threat_distance_m") is None else f"{u['min_threat_distance_m']:.1f}"
        cells = [u["id"], u["status"], u["anchor"], u["target"], arr, thr]
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(lines) + "\n"


def log_uavs(a, anchors, dt, ticks_all):
    """Every UAV: position, path, anchor, chosen target and the scalars of Figures 7–9."""
    ids = np.unique(a["id"]).astype(int)
    for i in ids:
        sel = a["id"] == i
        r = {k: v[sel] for k, v in a.items()}
        tick = r["tick"].astype(np.int64)
        pos = np.stack([r["x"], r["y"], r["z"]], axis=1)
        colour = UAV_COLOURS[i % len(UAV_COLOURS)]
        base = f"world/uav/{i}"
        rr.log(base, rr.Points3D.from_fields(colors=[colour], radii=[-6.0], labels=[f"UAV {i}"],
                                            show_labels=True), static=True)
        rr.send_columns(base, indexes=times(tick, dt), columns=rr.Points3D.columns(positions=pos))
        paths(base, tick, pos, colour, dt, 1.5)
        # The UAV is gone after its last row (killed, collided, arrived or lost for good).
        after = tick[-1] + 1
        if after <= ticks_all[-1]:
            rr.send_columns(base, indexes=times(np.array([after]), dt),
                            columns=rr.Points3D.columns(positions=np.zeros((0, 3))).partition([0]))
        has_target = r["target"] >= 0
        goal = np.stack([r["tx"], r["ty"], r["tz"]], axis=1)  # the chosen target, as observed
        strips = np.stack([pos, goal], axis=1)[has_target]
        rr.log(f"{base}/target", rr.LineStrips3D.from_fields(colors=[colour], radii=[-0.75]),
               static=True)
        per_tick(f"{base}/target", tick, dt, rr.LineStrips3D.columns(strips=strips),
                 has_target.astype(int))
        if anchors is not None:
            asel = anchors["id"] == i
            held = anchors["anchor"][asel] >= 0
            apos = np.stack([anchors[c][asel] for c in ("ax", "ay", "az")], axis=1)[held]
            rr.log(f"{base}/anchor", rr.Points3D.from_fields(colors=[colour], radii=[-3.0]),
                   static=True)
            per_tick(f"{base}/anchor", anchors["tick"][asel].astype(np.int64), dt,
                     rr.Points3D.columns(positions=apos), held.astype(int))
        dist = np.where(has_target, np.linalg.norm(goal - pos, axis=1), np.nan)
        scalars = {
            "V": r["V"],
            "chi_deg": np.degrees(r["chi"]),
            "gamma_deg": np.degrees(r["gamma"]),
            "u": norm(r, "u"),
            "u_safe": norm(r, "u_safe"),
            "n_x": r["n_x"],
            "n_f": r["n_f"],
            "h": r["h"],
            "psi": r["psi"],
            "t_go": r["t_go"],
            "distance_to_target": dist,
        }
        for name, values in scalars.items():
            ok = np.isfinite(values)
            rr.send_columns(f"uav/{i}/{name}", indexes=times(tick[ok], dt),
                            columns=rr.Scalars.columns(scalars=values[ok]))
    return ids


def log_world(w, dt, d_bound):
    """Threats while alive, their paths, the targets and their task sphere (22)."""
    threat = w["kind"] == "threat"
    for j in np.unique(w["id"][threat]).astype(int):
        sel = threat & (w["id"] == j)
        tick = w["tick"][sel].astype(np.int64)
        alive = w["alive"][sel] == 1
        pos = np.stack([w["x"][sel], w["y"][sel], w["z"][sel]], axis=1)
        base = f"world/threat/{j}"
        rr.log(base, rr.Points3D.from_fields(colors=[THREAT], radii=[-5.0], labels=[f"threat {j}"],
                                            show_labels=True), static=True)
        per_tick(base, tick, dt, rr.Points3D.columns(positions=pos[alive]), alive.astype(int))
        paths(base, tick[alive], pos[alive], (*THREAT, 170), dt, 0.75)
    target = w["kind"] == "target"
    tick_t = w["tick"][target].astype(np.int64)
    ticks, counts = np.unique(tick_t, return_counts=True)
    pos = np.stack([w["x"][target], w["y"][target], w["z"][target]], axis=1)
    rr.log("world/targets", rr.Points3D.from_fields(colors=[TARGET], radii=[-3.0]), static=True)
    per_tick("world/targets", ticks, dt, rr.Points3D.columns(positions=pos), counts)
    # (22): centre = mean target position, D_task = largest distance from it + D_bound.
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    centre = np.add.reduceat(pos, starts, axis=0) / counts[:, None]
    spread = np.linalg.norm(pos - np.repeat(centre, counts, axis=0), axis=1)
    d_task = np.maximum.reduceat(spread, starts) + d_bound
    sphere = rr.Ellipsoids3D.from_fields(colors=[(120, 120, 200, 60)], fill_mode="MajorWireframe")
    rr.log("world/task_sphere", sphere, static=True)
    rr.send_columns("world/task_sphere", indexes=times(ticks, dt),
                    columns=rr.Ellipsoids3D.columns(centers=centre,
                                                    half_sizes=np.repeat(d_task, 3).reshape(-1, 3)))
    return ticks


def log_links(a, deliveries, dt, ticks_all):
    """One line per pair of UAVs that heard each other (either way) at each tick."""
    n = int(a["id"].max()) + 1
    pos = np.full((len(ticks_all), n, 3), np.nan)  # [tick index, UAV] → position
    rows = np.searchsorted(ticks_all, a["tick"])
    pos[rows, a["id"].astype(int)] = np.stack([a["x"], a["y"], a["z"]], axis=1)
    tick = deliveries["tick"].astype(np.int64)
    lo = np.minimum(deliveries["sender"], deliveries["receiver"]).astype(np.int64)
    hi = np.maximum(deliveries["sender"], deliveries["receiver"]).astype(np.int64)
    keys = np.unique((tick * n + lo) * n + hi)
    tick, pair = keys // (n * n), keys % (n * n)
    lo, hi = pair // n, pair % n
    k = np.searchsorted(ticks_all, tick)  # every delivery is at a played tick
    strips = np.stack([pos[k, lo], pos[k, hi]], axis=1)
    drawable = np.isfinite(strips).all(axis=(1, 2))
    k, strips = k[drawable], strips[drawable]
    counts = np.bincount(k, minlength=len(ticks_all))
    rr.log("world/comm/links", rr.LineStrips3D.from_fields(colors=[LINK], radii=[-0.5]),
           static=True)
    per_tick("world/comm/links", ticks_all, dt, rr.LineStrips3D.columns(strips=strips), counts)


def log_events(s, a, w, dt):
    """Kills, collisions, arrivals (markers and text) and lost / re-admitted agents (text)."""
    text = []  # (tick, message, level)
    markers = {"kills": [], "collisions": [], "arrivals": []}
    threat_dead = {}
    thr = (w["kind"] == "threat") & (w["alive"] == 0)
    for j, t in zip(w["id"][thr].astype(int), w["tick"][thr].astype(np.int64)):
        threat_dead.setdefault(j, t)
    for u in s["uavs"]:
        i = u["id"]
        sel = a["id"] == i
        if not sel.any():
            continue
        ticks = a["tick"][sel].astype(np.int64)
        pos = np.stack([a["x"][sel], a["y"][sel], a["z"][sel]], axis=1)
        last = int(ticks[-1])
        if u["status"] == "killed":
            j = u.get("killed_by_threat")
            at = int(threat_dead.get(j, last + 1)) if j is not None else last + 1
            markers["kills"].append((at, pos[-1], f"UAV {i} killed"))
            text.append((at, f"UAV {i} killed by threat {j}", "ERROR"))
        elif u["status"] == "collided":
            markers["collisions"].append((last + 1, pos[-1], f"UAV {i} collided"))
            text.append((last + 1, f"UAV {i} collided with UAV {u.get('collided_with')}", "WARN"))
        if u.get("arrival_time_s") is not None:
            at = int(np.floor(u["arrival_time_s"] / dt + 1e-9))
            k = min(np.searchsorted(ticks, at, side="right") - 1, len(ticks) - 1)
            markers["arrivals"].append((at, pos[max(k, 0)], f"UAV {i} arrived"))
            text.append((at, f"UAV {i} arrived at target {u['target']} "
                             f"(t = {u['arrival_time_s']:.3f} s)", "INFO"))
    for e in s.get("events", []):
        text.append((int(e["tick"]), f"agent {e['agent']} {e['kind']}", "WARN"))
    colour = {"kills": (200, 0, 0), "collisions": (230, 140, 0), "arrivals": (0, 160, 60)}
    for name, found in markers.items():
        for n, (at, p, label) in enumerate(sorted(found, key=lambda m: m[0])):
            entity = f"world/events/{name}/{n}"
            rr.log(entity, rr.Points3D.from_fields(colors=[colour[name]], radii=[-9.0],
                                                  labels=[label], show_labels=True), static=True)
            rr.send_columns(entity, indexes=times(np.array([at]), dt),
                            columns=rr.Points3D.columns(positions=[p]))
    if text:
        text.sort(key=lambda m: m[0])
        rr.send_columns("events", indexes=times(np.array([m[0] for m in text]), dt),
                        columns=rr.TextLog.columns(text=[m[1] for m in text],
                                                   level=[m[2] for m in text]))


def eye(a, w):
    """A camera behind and above the swarm's start, looking at the targets' first centre."""
    first = w["tick"] == w["tick"].min()
    targets = first & (w["kind"] == "target")
    centre = np.array([w[c][targets].mean() for c in ("x", "y", "z")])
    uavs = a["tick"] == a["tick"].min()
    start = np.array([a[c][uavs].mean() for c in ("x", "y", "z")])
    back = start - centre
    back[2] = 0.0
    up = np.array([0.0, 0.0, -1.0])  # z down
    position = centre + 0.45 * back + up * 0.4 * np.linalg.norm(back)
    return rrb.EyeControls3D(position=position, look_target=centre, eye_up=up)


def blueprint(ids, camera):
    """The 3D scene beside the per-UAV plots of Figures 7–9, the events and the summary."""
    def plot(name, title):
        return rrb.TimeSeriesView(name=title, contents=[f"uav/{i}/{name}" for i in ids])
    figures = [
        rrb.Vertical(plot("V", "V (m/s)"), plot("chi_deg", "χ (°)"), plot("gamma_deg", "γ (°)"),
                     name="Fig. 7"),
        rrb.Vertical(plot("u", "|u| (m/s²)"), plot("u_safe", "|u_safe| (m/s²)"),
                     plot("n_f", "n_f (g)"), plot("h", "h"), name="Fig. 8"),
        rrb.Vertical(plot("distance_to_target", "distance to target (m)"),
                     plot("t_go", "t_go (s)"), name="Fig. 9"),
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(name="world (z down)", origin="world",
                                           eye_controls=camera),
                         rrb.TextLogView(name="events", origin="events"), row_shares=[4, 1]),
            rrb.Vertical(rrb.Tabs(*figures), rrb.TextDocumentView(name="summary",
                                                                  origin="summary"),
                         row_shares=[3, 2]),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="sim_time", state="collapsed"),
        collapse_panels=True,
    )


def write(run_dir: Path, out: Path):
    """Writes the recording of `run_dir` to `out`."""
    s = json.loads((run_dir / "summary.json").read_text())
    scenario = tomllib.loads((run_dir / "scenario.toml").read_text())
    dt = float(scenario["dt"])
    d_bound = float(scenario.get("params", {}).get("D_bound", 500.0))
    a = read_csv(run_dir / "agents.csv")
    w = read_csv(run_dir / "world.csv")
    anchors = read_csv(run_dir / "anchors.csv") if (run_dir / "anchors.csv").exists() else None
    deliveries = (read_csv(run_dir / "deliveries.csv")
                  if (run_dir / "deliveries.csv").exists() else None)
    rr.init("hawk", recording_id=f"{s['scenario']}-seed{s['seed']}-{s['method']}")
    ids = np.unique(a["id"]).astype(int)
    rr.save(out, default_blueprint=blueprint(ids, eye(a, w)))
    if rr.__version__ != REQUIRED:
        print(f"note: rerun-sdk {rr.__version__}, tested with {REQUIRED}", file=sys.stderr)
    rr.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
    rr.log("summary", rr.TextDocument(summary_markdown(s), media_type=rr.MediaType.MARKDOWN),
           static=True)
    ticks_all = log_world(w, dt, d_bound)
    log_uavs(a, anchors, dt, ticks_all)
    if deliveries is not None and len(deliveries["tick"]) > 0:
        log_links(a, deliveries, dt, ticks_all)
    missing = [what for what, table in (("comm links (deliveries.csv)", deliveries),
                                        ("anchors (anchors.csv)", anchors)) if table is None]
    if missing:
        print(f"note: the recording has no {' and no '.join(missing)}: hawk run --rerun "
              "writes them", file=sys.stderr)
    log_events(s, a, w, dt)
    rr.disconnect()


def main(argv):
    if argv[1:] == ["--check"]:  # hawk run --rerun asks before the run: the imports worked
        return 0
    if len(argv) != 3:
        print("usage: hawk_rerun.py RUN_DIR OUT.rrd | --check", file=sys.stderr)
        return 64
    try:
        write(Path(argv[1]), Path(argv[2]))
    except Exception as e:  # one line for hawk to show; the traceback is for a developer
        print(f"{type(e).__name__}: {e}", file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
