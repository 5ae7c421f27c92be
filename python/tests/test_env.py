"""The PettingZoo environment: the API test, exact replay of a seeded reset, and an episode
without actions that is hawk's own run."""

import numpy as np
from pettingzoo.test import parallel_api_test

from hawkswarm.env import HawkEnv
import hawkswarm


def test_the_parallel_api_test_passes():
    env = HawkEnv("configs/paper-4.1.toml")
    parallel_api_test(env, num_cycles=300)


def episode(env, seed, steps, rng_seed):
    rng = np.random.default_rng(rng_seed)
    obs, _ = env.reset(seed=seed)
    traj = [np.stack([obs[a] for a in sorted(obs)])]
    for _ in range(steps):
        if not env.agents:
            break
        actions = {a: rng.uniform(-50, 50, 3) for a in env.agents}
        obs, rewards, term, trunc, infos = env.step(actions)
        traj.append(np.stack([obs[a] for a in sorted(obs)]) if obs else np.zeros(0))
    return traj


def test_two_seeded_resets_give_the_same_trajectories():
    env = HawkEnv("configs/paper-4.1.toml", set={"faults.drop_probability": 0.2})
    a = episode(env, 7, 400, 1)
    b = episode(env, 7, 400, 1)
    assert len(a) == len(b)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    c = episode(env, 8, 400, 1)
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))


def test_an_episode_without_actions_is_hawks_run(tmp_path):
    env = HawkEnv("configs/smoke.toml")
    obs, infos = env.reset(seed=3)
    last = None
    while env.agents:
        obs, rewards, term, trunc, infos = env.step({a: None for a in env.agents})
        last = infos
    run = hawkswarm.run("configs/smoke.toml", seed=3, out=tmp_path / "r")
    statuses = {u["id"]: u["status"] for u in run.summary["uavs"]}
    outcome = next(iter(last.values()))["outcome"]
    for s in ("arrived", "killed", "collided"):
        assert outcome[s] == sum(1 for v in statuses.values() if v == s), (outcome, statuses)


def test_a_non_finite_action_is_refused():
    env = HawkEnv("configs/smoke.toml", action="command")
    env.reset(seed=3)
    try:
        env.step({a: np.array([np.nan, 0, 0]) for a in env.agents})
    except ValueError as e:
        assert "not finite" in str(e)
    else:
        raise AssertionError("a NaN action was flown")
