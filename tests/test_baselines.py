"""The ``rl`` extra: Stable-Baselines3 takes the Gymnasium environments, and the baselines'
benchmark (benchmarks/train_baselines.py) evaluates and records what it says.

Skipped without Stable-Baselines3, unless BRAVO_SIM_REQUIRE_RL=1 (CI sets it: the extra is
installed and tested there)."""

from __future__ import annotations

import csv
import os

import gymnasium
import numpy as np
import pytest

import bravo_sim.tasks.gym  # noqa: F401 (registers the ids)
from bravo_sim.tasks.gym import ENV_IDS


def _need_sb3():
    if os.environ.get("BRAVO_SIM_REQUIRE_RL") != "1":
        pytest.importorskip("stable_baselines3")


@pytest.mark.parametrize("task", sorted(ENV_IDS))
def test_stable_baselines3_s_own_checker_takes_every_task(task):
    _need_sb3()
    from stable_baselines3.common.env_checker import check_env

    env = gymnasium.make(ENV_IDS[task])
    try:
        check_env(env.unwrapped, warn=False)
    finally:
        env.close()


class _Constant:
    """A "model" whose deterministic action is always ``action`` (SB3's predict signature)."""

    def __init__(self, action):
        self.action = np.asarray(action, dtype=np.float32)

    def predict(self, obs, deterministic=True):
        return self.action, None


class _Identity:
    def normalize_obs(self, obs):
        return obs


def test_the_benchmark_s_evaluation_is_the_plain_return_of_the_seeded_episodes():
    from benchmarks.train_baselines import EVAL_SEED, evaluate

    env = gymnasium.make(ENV_IDS["reach"], max_episode_steps=60)
    action = np.full(env.action_space.shape, 0.3, dtype=np.float32)
    success, mean_return, distance = evaluate(_Constant(action), _Identity(), env, episodes=2)
    returns, last = [], []
    for k in range(2):  # the same episodes, stepped here
        env.reset(seed=EVAL_SEED + k)
        total, done = 0.0, False
        while not done:
            _, reward, terminated, truncated, info = env.step(action)
            total, done = total + reward, terminated or truncated
        returns.append(total)
        last.append(info["distance"])
    assert mean_return == pytest.approx(np.mean(returns), rel=1e-12) and 0 < mean_return <= 60
    assert distance == pytest.approx(np.median(last), rel=1e-12) and success == 0.0


@pytest.mark.slow
def test_one_ppo_rollout_trains_evaluates_and_appends_its_row(tmp_path):
    _need_sb3()
    from benchmarks.train_baselines import FIELDS, train

    out = tmp_path / "curve.csv"
    train("reach", None, seed=0, steps=2048, eval_every=2048, eval_episodes=1, out=out)
    with out.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 and tuple(rows[0]) == FIELDS
    row = rows[0]
    assert row["task"] == "reach" and int(row["env_steps"]) == 2048 and row["action_mode"] == "torque_residual"
    steps = round(bravo_sim.tasks.suite.TIME_LIMITS["reach"] / float(row["control_timestep_s"]))
    assert 0.0 <= float(row["mean_return"]) <= steps and float(row["success_rate"]) in (0.0, 1.0)
    assert float(row["cpu_s"]) > 0 and float(row["median_distance_m"]) > 0
