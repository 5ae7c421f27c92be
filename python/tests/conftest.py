"""Every test runs from the repository root (the configs are named from there), with the
example layers and these tests' layers importable by `py:module:callable` in this process and
in the agent processes of a multi-process run (they inherit PYTHONPATH)."""

import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
_PATHS = [str(REPO / "examples" / "python"), str(Path(__file__).parent)]
sys.path[:0] = _PATHS
os.environ["PYTHONPATH"] = os.pathsep.join(_PATHS + [os.environ.get("PYTHONPATH", "")])


@pytest.fixture(autouse=True)
def at_repo(monkeypatch):
    monkeypatch.chdir(REPO)
