"""hawk from Python.

Runs and campaigns of the hawk-inspired encirclement guidance of a fixed-wing UAV swarm, with
the same bytes as the ``hawk`` command line (they run its Rust code in this process), and your
own safety layer flown in them: in-process, or multi-process with each UAV in its own process
over iceoryx2 shared memory.

>>> import hawkswarm
>>> r = hawkswarm.run("configs/paper-4.1.toml", seed=11)      # doctest: +SKIP
>>> r.summary["outcome"], r.agents.shape                         # doctest: +SKIP

A layer is a callable of one :class:`~hawkswarm._layer.LayerInput` (see ``hawkswarm._layer``
for what it may return); register it by name, or name it ``py:module:callable``, which every
process imports on its own (what a multi-process run needs).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path

from . import _hawkswarm

__all__ = [
    "BadInput",
    "Campaign",
    "LayerInput",
    "Run",
    "RunFailed",
    "compare",
    "load",
    "methods",
    "register",
    "run",
    "sweep",
]

# A multi-process run started from here starts its world and agents as `python -m hawkswarm`.
_hawkswarm.set_child_command([sys.executable, "-m", "hawkswarm"])

#: Names registered in this process by `register`: its agent processes do not know them.
_REGISTERED: set[str] = set()


def __getattr__(name):
    # NumPy is imported only where a layer is flown: every process of a multi-process run
    # imports this package, and most of them never call Python.
    if name == "LayerInput":
        from ._layer import LayerInput

        return LayerInput
    raise AttributeError(f"module 'hawkswarm' has no attribute {name!r}")


class BadInput(ValueError):
    """The config, a flag, a name or the output folder is wrong (the CLI's exit 2)."""


class RunFailed(RuntimeError):
    """The run failed (the CLI's exit 3): a process, a layer of yours, or writing the results."""


def _hawk(args) -> int:
    code, message = _hawkswarm.cli([str(a) for a in args])
    if code == 2:
        raise BadInput(message)
    if code == 3:
        raise RunFailed(message)
    if code == 130:
        raise KeyboardInterrupt("the campaign was interrupted; resume=True continues it")
    return code


def _fresh_out(stem: str) -> Path:
    return Path(tempfile.mkdtemp(prefix=f"hawkswarm-{stem}-")) / stem


def _sets(set) -> list[str]:
    if set is None:
        return []
    if isinstance(set, dict):
        return [f"{k}={_toml(v)}" for k, v in set.items()]
    return [str(s) for s in set]


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return repr(v)


def load(config, set=None) -> dict:
    """The scenario ``config`` with ``set`` overrides (``{"params.D_com": 4000.0}`` or
    ``["params.D_com=4000"]``), validated as ``hawk run`` reads it."""
    try:
        return json.loads(_hawkswarm.load(str(config), _sets(set)))
    except ValueError as e:
        raise BadInput(str(e)) from None


def register(name: str, layer, doc: str = "") -> str:
    """Registers the callable ``layer`` as the safety method ``name`` for this process's runs
    (in-process, and the environment). A multi-process run's agents import a layer by its
    ``py:module:callable`` name instead."""
    try:
        _hawkswarm.register(name, layer, doc)
    except ValueError as e:
        raise BadInput(str(e)) from None
    _REGISTERED.add(name)
    return name


def methods() -> dict[str, str]:
    """Every method this process knows, name to one line."""
    return dict(_hawkswarm.methods_list())


class Run:
    """A finished run's folder: its summary, and its telemetry as DataFrames."""

    def __init__(self, folder: Path, mission_ok: bool):
        #: The run folder (what ``hawk run --out`` writes).
        self.folder = Path(folder)
        #: Whether the mission succeeded (the CLI's exit 0 rather than 1).
        self.success = mission_ok
        self._summary = None

    @property
    def summary(self) -> dict:
        """``summary.json``."""
        if self._summary is None:
            self._summary = json.loads((self.folder / "summary.json").read_text())
        return self._summary

    @property
    def agents(self):
        """``agents.csv``: one row per UAV and tick, every intermediate of the three layers."""
        import pandas

        return pandas.read_csv(self.folder / "agents.csv")

    @property
    def world(self):
        """``world.csv``: one row per tick of ground truth."""
        import pandas

        return pandas.read_csv(self.folder / "world.csv")

    def __repr__(self) -> str:
        return f"Run({str(self.folder)!r}, success={self.success})"


def run(
    config,
    *,
    out=None,
    safety: str | None = None,
    seed: int | None = None,
    duration: float | None = None,
    set=None,
    drop: float | None = None,
    delay: str | int | None = None,
    kill=(),
    stall=(),
    in_process: bool = True,
    plots: bool = False,
    force: bool = False,
) -> Run:
    """``hawk run CONFIG``: plays one scenario and returns its folder. ``out`` defaults to a
    fresh temporary folder; ``kill`` / ``stall`` take the CLI's ``ID@SECONDS`` /
    ``ID@FROM+DURATION``. ``in_process=False`` runs every UAV in its own process."""
    if not in_process and safety in _REGISTERED:
        raise BadInput(
            f"safety method `{safety}` is registered in this process only; the agent processes "
            "of a multi-process run import a layer by its name `py:module:callable`"
        )
    out = Path(out) if out is not None else _fresh_out("run")
    args = ["run", config, "--out", out, "--quiet"]
    if in_process:
        args.append("--in-process")
    if not plots:
        args.append("--no-plots")
    if force:
        args.append("--force")
    for flag, value in (("--safety", safety), ("--seed", seed), ("--duration", duration),
                        ("--drop", drop), ("--delay", delay)):
        if value is not None:
            args += [flag, value]
    for s in _sets(set):
        args += ["--set", s]
    for k in kill:
        args += ["--kill", k]
    for s in stall:
        args += ["--stall", s]
    return Run(out, _hawk(args) == 0)


class Campaign:
    """A finished campaign's folder: its table and its runs as DataFrames."""

    def __init__(self, folder: Path, stem: str):
        #: The campaign folder.
        self.folder = Path(folder)
        self._stem = stem

    @property
    def table(self):
        """The table (``compare_table.csv`` / ``sweep_table.csv``): one row per method (and
        value), rates with 95 % intervals, the causes, and the paired test against proposed."""
        import pandas

        return pandas.read_csv(self.folder / f"{self._stem}_table.csv")

    @property
    def runs(self):
        """One row per run (``compare.csv`` / ``sweep.csv``)."""
        import pandas

        return pandas.read_csv(self.folder / f"{self._stem}.csv")

    @property
    def results(self) -> dict:
        """``compare.json`` / ``sweep.json``."""
        return json.loads((self.folder / f"{self._stem}.json").read_text())

    def __repr__(self) -> str:
        return f"Campaign({str(self.folder)!r})"


def _campaign(kind, config, set, methods, seeds, first_seed, out, jobs, resume, force, plots):
    out = Path(out) if out is not None else _fresh_out(kind)
    args = [kind, config, "--out", out, "--quiet", "--seeds", seeds]
    if methods is not None:
        args += ["--methods", ",".join(methods) if not isinstance(methods, str) else methods]
    if first_seed is not None:
        args += ["--first-seed", first_seed]
    if jobs is not None:
        args += ["--jobs", jobs]
    if resume:
        args.append("--resume")
    if force:
        args.append("--force")
    if not plots:
        args.append("--no-plots")
    for s in set:
        args += ["--set", s]
    _hawk(args)
    return Campaign(out, kind)


def compare(config, *, methods=None, seeds: int = 100, first_seed=None, set=None, out=None,
            jobs=None, resume=False, force=False, plots=False) -> Campaign:
    """``hawk compare CONFIG``: every method of ``methods`` (default: the CLI's) over the
    same seeds, in this process."""
    return _campaign("compare", config, _sets(set), methods, seeds, first_seed, out, jobs,
                     resume, force, plots)


def sweep(config, key: str, values, *, methods=None, seeds: int = 100, first_seed=None,
          set=None, out=None, jobs=None, resume=False, force=False, plots=False) -> Campaign:
    """``hawk sweep CONFIG --set KEY=V1,V2,…``: the comparison for each value of ``key``."""
    swept = f"{key}=" + ",".join(_toml(v) for v in values)
    return _campaign("sweep", config, [swept, *_sets(set)], methods, seeds, first_seed, out,
                     jobs, resume, force, plots)
