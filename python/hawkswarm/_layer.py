"""A Python callable as a safety method's threat layer: what it is given, what it may return.

The callable gets one :class:`LayerInput` per UAV and tick and returns one of

- ``None``: nothing changes (the method then flies as ``none``: u_ref = u_nom);
- a command, 3 floats (array-like): the reference command u_ref, which hawk's one pipeline
  then deconflicts from the peers and bounds, as for every method;
- a dict with any of ``u`` (the command, as above) and ``a``, ``c``, ``h``, ``weight``: the
  constraint a·u + c ≥ 0 against the nearest threat (3 floats and a float), solved with the
  peer constraint in hawk's exact QP; ``h`` and ``weight`` are what ``agents.csv`` reports of
  it (the barrier's value, the weight of a worst-case threat term), 0 unless given.

Units are hawk's: metres, seconds, m/s, m/s², the inertial frame with z down.
"""

from __future__ import annotations

import numpy as np

_KEYS = {"u", "a", "c", "h", "weight"}


class LayerInput:
    """What a layer reads of one tick of one UAV: the same as a Rust ``ThreatLayer``."""

    __slots__ = (
        "pos",
        "vel",
        "u_nom",
        "threats",
        "threat_ids",
        "nearest",
        "peers",
        "peer_ids",
        "params",
    )

    def __init__(self, pos, vel, u_nom, threats, nearest, peers, params):
        #: Own position p_i, shape (3,).
        self.pos = np.array(pos, dtype=float)
        #: Own velocity v_i, shape (3,).
        self.vel = np.array(vel, dtype=float)
        #: The guidance layer's nominal command u_nom, shape (3,).
        self.u_nom = np.array(u_nom, dtype=float)
        t = np.array(threats, dtype=float).reshape(-1, 7)
        #: The observed threats (within D_det,uav), one row (px, py, pz, vx, vy, vz) each.
        self.threats = t[:, 1:]
        #: Their ids.
        self.threat_ids = t[:, 0].astype(int)
        #: The row of the nearest observed threat with finite data, or None.
        self.nearest = None
        if nearest is not None:
            rows = np.flatnonzero(self.threat_ids == nearest)
            self.nearest = int(rows[0]) if rows.size else None
        q = np.array(peers, dtype=float).reshape(-1, 7)
        #: The peers heard, brought to now: one row (px, py, pz, vx, vy, vz) each.
        self.peers = q[:, 1:]
        #: Their agent ids.
        self.peer_ids = q[:, 0].astype(int)
        #: The model's parameters (Table 1 and hawk's own), by the paper's symbols.
        self.params = params


def _vec(x, what):
    arr = np.asarray(x, dtype=float)
    if arr.shape != (3,):
        raise ValueError(f"{what} has shape {arr.shape}, expected (3,)")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _answer(out):
    if out is None:
        return (None, None)
    if isinstance(out, dict):
        unknown = set(out) - _KEYS
        if unknown:
            raise ValueError(
                f"returned the keys {sorted(unknown)}; a layer's dict has u, a, c, h, weight"
            )
        u = _vec(out["u"], "u") if out.get("u") is not None else None
        barrier = None
        if "a" in out or "c" in out:
            if "a" not in out or "c" not in out:
                raise ValueError("a constraint needs both a and c")
            a = _vec(out["a"], "a")
            barrier = (*a, float(out["c"]), float(out.get("h", 0.0)), float(out.get("weight", 0.0)))
        return (u, barrier)
    return (_vec(out, "the command"), None)


def adapt(fn, name):
    """``fn`` as hawk calls it: plain tuples in, ``(u, barrier)`` out (see the module doc)."""
    if not callable(fn):
        raise TypeError(f"safety method {name}: {fn!r} is not callable")

    def call(pos, vel, u_nom, threats, nearest, peers, params):
        return _answer(fn(LayerInput(pos, vel, u_nom, threats, nearest, peers, params)))

    return call
