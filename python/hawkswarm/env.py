"""A PettingZoo ``ParallelEnv`` over hawk's in-process engine: one agent per UAV.

Each step is one tick of the scenario. Every UAV's guidance runs hawk's three layers on what
that UAV observes and hears — the threats within D_det,uav, the peer messages the radio
delivered within D_com, with the scenario's drops, delays, kills and stalls applied — and the
policy's action stands in for hawk's lower layer:

- ``action="correction"`` (default): the action is added to the guidance layer's nominal
  command, u = u_nom + action (zero flies the guidance alone, as method ``none`` without its
  UAV-UAV layer);
- ``action="command"``: the action is the acceleration command u itself.

Either way u is bounded by a_uav,max (m/s², inertial frame, z down). An agent whose action is
``None`` (or missing) flies hawk's own command of the env's ``safety`` method.

Observation (float64, one vector per UAV; positions in m, velocities in m/s, relative ones
from the UAV): own position (3), own velocity (3), u_nom (3); then for each of the scenario's
N_thr threats one row (relative position 3, relative velocity 3, 1 if observed) — the observed
ones nearest first, the rest zeros; then one such row for each of the other N_uav − 1 UAVs
heard this tick (their state as sent), nearest first.

Reward, per UAV and step: +1 on the step it arrives at a target, −1 on the step it is killed by
a threat or collides, 0 otherwise. An agent terminates when it arrives, is killed or collides;
all truncate when the scenario's duration is reached. ``infos[agent]`` holds its ``status``
(flying, arrived, killed, collided, lost), the ``tick`` and ``u_hawk`` (hawk's own command for
the tick); on an agent's last step also the episode's ``outcome``: the count of UAVs per
final status.

``reset(seed=s)`` replays exactly: the seed draws the initial state, the threats and every
fault decision.
"""

from __future__ import annotations

import functools

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from . import _hawkswarm

_FINAL = {"arrived", "killed", "collided"}
_REWARD = {"arrived": 1.0, "killed": -1.0, "collided": -1.0}


class HawkEnv(ParallelEnv):
    """The scenario ``config`` as a multi-agent environment (see the module doc)."""

    metadata = {"name": "hawkswarm_v0", "render_modes": []}

    def __init__(self, config="configs/paper-4.1.toml", *, set=None, safety=None,
                 action="correction", render_mode=None):
        from . import _sets

        self._episode = _hawkswarm.Episode(str(config), _sets(set), safety, action)
        n, n_thr, a_max, dt, duration = self._episode.shape()
        self._n, self._n_thr, self._a_max = n, n_thr, a_max
        self.dt, self.duration = dt, duration
        self.possible_agents = [f"uav_{i}" for i in range(n)]
        self.agents = []
        self.render_mode = render_mode
        size = 9 + 7 * n_thr + 7 * (n - 1)
        self._obs_space = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)
        self._act_space = spaces.Box(-a_max, a_max, shape=(3,), dtype=np.float64)
        self._last_obs = {}

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        return self._obs_space

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return self._act_space

    def _rows(self, rows, pos, vel, count):
        out = np.zeros((count, 7))
        if rows:
            rel = [(np.subtract(p, pos), np.subtract(v, vel)) for _, p, v in rows]
            rel.sort(key=lambda pv: float(np.dot(pv[0], pv[0])))
            for i, (p, v) in enumerate(rel[:count]):
                out[i, :3], out[i, 3:6], out[i, 6] = p, v, 1.0
        return out.ravel()

    def _observe(self):
        views = {}
        for (uid, tick, pos, vel, u_nom, u_hawk, threats, heard, _targets) in self._episode.observe():
            obs = np.concatenate([
                pos, vel, u_nom,
                self._rows(threats, pos, vel, self._n_thr),
                self._rows(heard, pos, vel, self._n - 1),
            ])
            views[f"uav_{uid}"] = (obs, tick, u_hawk)
        return views

    def _outcome(self, statuses):
        out = {s: 0 for s in ("flying", "arrived", "killed", "collided", "lost")}
        for s in statuses:
            out[s] += 1
        return out

    def reset(self, seed=None, options=None):
        self._episode.reset(seed)
        self.agents = list(self.possible_agents)
        views = self._observe()
        self._last_obs = {a: v[0] for a, v in views.items()}
        observations = {a: self._last_obs.get(a, np.zeros(self._obs_space.shape)) for a in self.agents}
        infos = {a: {"status": "flying", "tick": 0,
                     "u_hawk": views[a][2] if a in views else None} for a in self.agents}
        return observations, infos

    def step(self, actions):
        if not self.agents:
            raise RuntimeError("the episode is over: reset it")
        commands = [None] * self._n
        for agent, a in actions.items():
            if a is not None:
                commands[int(agent.split("_")[1])] = [float(x) for x in np.asarray(a, dtype=float).reshape(3)]
        before = self._episode.statuses()
        done = self._episode.act(commands)
        after = self._episode.statuses()
        views = {} if done else self._observe()
        tick, _ = self._episode.clock()
        rewards, terminations, truncations, infos, observations = {}, {}, {}, {}, {}
        outcome = self._outcome(after)
        for agent in self.agents:
            i = int(agent.split("_")[1])
            now = after[i]
            rewards[agent] = _REWARD.get(now, 0.0) if now != before[i] else 0.0
            terminations[agent] = now in _FINAL
            truncations[agent] = done and not terminations[agent]
            if agent in views:
                self._last_obs[agent] = views[agent][0]
            observations[agent] = self._last_obs.get(agent, np.zeros(self._obs_space.shape))
            info = {"status": now, "tick": tick,
                    "u_hawk": views[agent][2] if agent in views else None}
            if terminations[agent] or truncations[agent]:
                info["outcome"] = outcome
            infos[agent] = info
        self.agents = [a for a in self.agents if not (terminations[a] or truncations[a])]
        return observations, rewards, terminations, truncations, infos

    def render(self):
        return None

    def close(self):
        pass
