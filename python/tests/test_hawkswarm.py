"""hawkswarm: the same bytes as the CLI, Python layers flown in-process and multi-process,
and clear errors from a layer that goes wrong."""

import hashlib
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest

import hawkswarm
from conftest import REPO


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def golden() -> dict:
    out = {}
    for line in (REPO / "tests" / "golden" / "digests.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            name, file, digest = line.split()
            out[(name, file)] = digest
    return out


def test_a_run_writes_the_bytes_the_cli_writes(tmp_path):
    # The golden digests are those of `hawk run configs/paper-4.1.toml` (both modes agree).
    r = hawkswarm.run("configs/paper-4.1.toml", out=tmp_path / "run")
    want = golden()
    for file in ("agents.csv", "world.csv"):
        assert sha256(r.folder / file) == want[("paper-4.1", file)], file
    assert r.summary["method"] == "proposed"
    agents = r.agents
    assert set(agents["id"]) == set(range(6))
    assert len(r.world) > 0


def test_load_validates_and_names_the_key():
    s = hawkswarm.load("configs/paper-4.1.toml", {"params.D_com": 12000.0})
    assert s["params"]["D_com"] == 12000.0 and s["n_uavs"] == 6
    with pytest.raises(hawkswarm.BadInput, match="safety"):
        hawkswarm.load("configs/paper-4.1.toml", ['safety="no-such"'])


def csv_bytes(run):
    return (run.folder / "agents.csv").read_bytes(), (run.folder / "world.csv").read_bytes()


SHORT = {"duration": 20.0}


def test_a_layer_that_returns_u_nom_flies_as_none_in_process(tmp_path):
    hawkswarm.register("test-passthrough", lambda inp: inp.u_nom)
    ours = hawkswarm.run("configs/paper-4.1.toml", safety="test-passthrough", out=tmp_path / "a", **SHORT)
    none = hawkswarm.run("configs/paper-4.1.toml", safety="none", out=tmp_path / "b", **SHORT)
    assert csv_bytes(ours) == csv_bytes(none)
    assert ours.summary["method"] == "test-passthrough"


def test_a_layer_that_returns_u_nom_flies_as_none_multi_process(tmp_path):
    ours = hawkswarm.run("configs/paper-4.1.toml", safety="py:layers:passthrough",
                         in_process=False, out=tmp_path / "a", **SHORT)
    none = hawkswarm.run("configs/paper-4.1.toml", safety="none", out=tmp_path / "b", **SHORT)
    assert csv_bytes(ours) == csv_bytes(none)
    assert ours.summary["method"] == "py:layers:passthrough"
    assert ours.summary["processes"]["transport"] == "iceoryx2"
    # Every UAV decided in its own process, timed like any other layer.
    latency = ours.summary["latency"]
    assert latency, ours.summary.keys()


def test_the_numpy_vo_cbf_matches_proposed_on_every_row(tmp_path):
    ours = hawkswarm.run("configs/paper-4.1.toml", seed=10, safety="py:numpy_cbf:proposed",
                         out=tmp_path / "a")
    paper = hawkswarm.run("configs/paper-4.1.toml", seed=10, safety="proposed", out=tmp_path / "b")
    a, b = ours.agents, paper.agents
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    floats = [c for c in a.columns if a[c].dtype.kind == "f"]
    worst = max(float(np.nanmax(np.abs(a[c] - b[c]))) if len(a) else 0.0 for c in floats)
    assert worst <= 1e-9, worst
    assert (a.drop(columns=floats) == b.drop(columns=floats)).all().all()
    assert csv_bytes(ours)[1] == csv_bytes(paper)[1]


def test_compare_plays_a_python_method_beside_the_papers(tmp_path):
    hawkswarm.register("test-compare-passthrough", lambda inp: None)
    c = hawkswarm.compare("configs/smoke.toml", methods=["proposed", "test-compare-passthrough"],
                          seeds=3, out=tmp_path / "c")
    table = c.table
    assert list(table["method"]) == ["proposed", "test-compare-passthrough"]
    assert (table["runs"] == 3).all()
    assert len(c.runs) == 6


def test_sweep_gives_a_table_per_value(tmp_path):
    s = hawkswarm.sweep("configs/smoke.toml", "params.D_com", [2000.0, 8000.0],
                        methods=["proposed"], seeds=2, out=tmp_path / "s")
    assert len(s.table) == 2


@pytest.mark.parametrize("in_process", [True, False])
@pytest.mark.parametrize(
    "layer, says",
    [
        ("py:layers:raises", "ValueError: the layer gave up"),
        ("py:layers:nan", "non-finite command"),
        ("py:layers:two", "shape (2,), expected (3,)"),
    ],
)
def test_a_failing_layer_fails_the_run_in_one_line_and_leaves_no_folder(
    tmp_path, layer, says, in_process
):
    out = tmp_path / "run"
    faults_before = set(Path(tempfile.gettempdir()).glob("hawk-*.fault"))
    with pytest.raises(hawkswarm.RunFailed) as e:
        hawkswarm.run("configs/paper-4.1.toml", safety=layer, out=out, in_process=in_process)
    # Every agent that failed left its line; none of them is left behind.
    assert set(Path(tempfile.gettempdir()).glob("hawk-*.fault")) <= faults_before
    line = str(e.value)
    assert "\n" not in line
    assert f"safety method {layer}: UAV " in line and ", tick " in line and says in line, line
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_a_missing_module_or_unknown_name_is_bad_input(tmp_path):
    with pytest.raises(hawkswarm.BadInput, match="cannot import module `no_such_module`"):
        hawkswarm.run("configs/smoke.toml", safety="py:no_such_module:layer", out=tmp_path / "a")
    with pytest.raises(hawkswarm.BadInput, match="has no `missing`"):
        hawkswarm.run("configs/smoke.toml", safety="py:layers:missing", out=tmp_path / "b")
    with pytest.raises(hawkswarm.BadInput, match="unknown safety method `nope`.*proposed"):
        hawkswarm.run("configs/smoke.toml", safety="nope", out=tmp_path / "c")
    with pytest.raises(hawkswarm.BadInput, match="registered in this process only"):
        hawkswarm.register("test-local-only", lambda inp: None)
        hawkswarm.run("configs/smoke.toml", safety="test-local-only", in_process=False)
    assert list(tmp_path.iterdir()) == []


def test_a_failing_layer_fails_its_runs_and_the_campaign_plays_the_others(tmp_path):
    out = tmp_path / "c"
    with pytest.raises(hawkswarm.RunFailed) as e:
        hawkswarm.compare("configs/paper-4.1.toml", methods=["proposed", "py:layers:raises"],
                          seeds=2, jobs=1, out=out)
    line = str(e.value)
    assert "py:layers:raises seed " in line and "ValueError: the layer gave up" in line, line
    assert "1 more run(s) failed" in line, line
    rows = (out / "compare.csv").read_text().splitlines()
    # Every run of the method that did not fail is played and kept; none of the failing one's.
    assert sorted(r.split(",")[:2] for r in rows[1:]) == [["proposed", "10"], ["proposed", "11"]], rows
