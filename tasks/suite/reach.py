"""The reach task: bring the tool centre point to a target drawn in the working volume and
hold it there, in a random current (see :mod:`bravo_sim.tasks.suite.tank_task` for what every
task shares)."""

from __future__ import annotations

import collections

import numpy as np

from bravo_sim.tasks.suite.domain import SUITE, environment
from bravo_sim.tasks.suite.physics import Physics
from bravo_sim.tasks.suite.shaping import closeness
from bravo_sim.tasks.suite.tank_task import TankTask

TARGET_VOLUME = ((0.30, -0.25, -0.30), (0.55, 0.35, 0.20))
"""[m] Box (min, max corner) the reach targets are drawn from: in front of the base, above
the floor, clear of the vehicle."""
REACH_TOLERANCE = 0.01
"""[m] Reach succeeds with the tcp this close to the target..."""
REACH_HOLD = 0.3
"""[s] ... for this long without a break."""
REACH_SHAPING = 0.9
"""Reward of a step just outside the tolerance (1 inside)."""
REACH_NEAR, REACH_FAR = 0.01, 0.1
"""[m] The shaping's two margins past the tolerance (:func:`~bravo_sim.tasks.suite.shaping.closeness`):
the short one pays the last centimetres, the long one the way there from across the working volume."""
REACH_CONTROL_TIMESTEP = 0.02
"""[s] One action every 20 ms (ten physics steps), as dm_control's reacher: PPO (SB3 defaults,
VecNormalize) ended its deterministic episodes a median 47 mm from the target after 51k env
steps at 20 ms against 110 and 171 mm (two seeds) at 10 ms, and 10 ms plateaued near 40 to 60 mm
by 154k (docs/baselines_modes.csv): with gamma 0.99 an agent looks ~100 steps ahead, 2 s here,
about the time a move across the working volume takes. The expert solves it at either rate."""
REACH_TIME_LIMIT = 15.0
"""[s] Reach episode: the expert's collision-free move from stowed (straight, or through the
pick's via point round the vehicle) arrives within 9 s."""


def reach_reward(distance: float) -> float:
    """Reward per step with the tcp ``distance`` [m] from the target: 1 within the tolerance,
    below :data:`REACH_SHAPING` outside, each halving of the distance worth a clear step (README's table)."""
    if distance <= REACH_TOLERANCE:
        return 1.0
    return REACH_SHAPING * closeness(distance - REACH_TOLERANCE, REACH_NEAR, REACH_FAR)


class Reach(TankTask):
    """Bring the tool centre point to a target drawn in the working volume and hold it."""

    hold_time = REACH_HOLD

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.target = np.mean(TARGET_VOLUME, axis=0)

    def initialize_scene(self, physics: Physics) -> None:
        lo, hi = (np.asarray(c) for c in TARGET_VOLUME)
        self.target = self.random.uniform(lo, hi)
        physics.named.model.site_pos["target"] = self.target

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        obs = self.common_observation(physics)
        obs["to_target"] = self.target - obs["tcp_position"]
        return self.finish_observation(physics, obs)

    def tool_error(self, physics: Physics) -> float:
        return float(np.linalg.norm(self.target - physics.tcp_position()))

    def meets_criterion(self, physics: Physics) -> bool:
        return self.tool_error(physics) <= REACH_TOLERANCE

    def get_reward(self, physics: Physics) -> float:
        return reach_reward(self.tool_error(physics))

    def phase(self, physics: Physics) -> str:
        return "success" if self.success else "reach"


@SUITE.add("benchmarking")
def reach(time_limit=REACH_TIME_LIMIT, random=None, water=True, environment_kwargs=None, **task_kwargs):
    """Reach a random target and hold it there (10 mm, 0.3 s) in a random current."""
    environment_kwargs = {"control_timestep": REACH_CONTROL_TIMESTEP, **(environment_kwargs or {})}
    return environment(Reach, time_limit, random, water, environment_kwargs, task_kwargs)
