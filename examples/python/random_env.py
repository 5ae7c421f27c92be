"""A random policy over hawk's PettingZoo environment: every UAV adds a random correction to
its nominal command, for one episode of paper-4.1.

    python examples/python/random_env.py
"""

import numpy as np

from hawkswarm.env import HawkEnv

env = HawkEnv("configs/paper-4.1.toml", action="correction")
rng = np.random.default_rng(0)
observations, infos = env.reset(seed=10)
returns = {a: 0.0 for a in env.possible_agents}
steps = 0
while env.agents:
    actions = {a: rng.normal(0.0, 10.0, 3) for a in env.agents}
    observations, rewards, terminations, truncations, infos = env.step(actions)
    for a, r in rewards.items():
        returns[a] += r
    steps += 1
last = next(iter(infos.values()))
print(f"{steps} steps ({steps * env.dt:.1f} s of flight); returns {returns}")
print(f"outcome: {last.get('outcome')}")
