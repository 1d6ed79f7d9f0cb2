"""The fish pickup task: pick the dead fish off the floor and lift it, in a random current
(see :mod:`bravo_sim.tasks.suite.tank_task` for what every task shares)."""

from __future__ import annotations

import collections

import numpy as np
from dm_control.utils import rewards

from bravo_sim.names import DEFAULT_ARM
import bravo_sim.tasks.suite.geometry as suite_geometry
from bravo_sim.tasks.suite.domain import SUITE, environment
from bravo_sim.tasks.suite.physics import Physics
from bravo_sim.tasks.suite.shaping import closeness
from bravo_sim.tasks.suite.tank_task import TankTask

ARM_REACH = 0.925
"""[m] Farthest the tcp gets from link 1's origin (forward kinematics over random
configurations of the DH model): a fish farther than this is out of reach."""
FISH_HELD_DISTANCE = 0.03
"""[m] The fish counts as held with its centre this close to the tcp (the case study's criterion)."""
FISH_LIFT = 0.05
"""[m] ... and lifted this far (the case study's criterion)."""
FISH_HOLD = 0.5
"""[s] Held and lifted for this long: success."""
FISH_SHAPING = 0.25
"""Largest reward of a step that misses the criterion: a hover over the fish or a grasp that
does not lift earns far less than a pickup held to the time limit."""
FISH_PICKUP_TIME_LIMIT = 22.0
"""[s] Fish pickup episode: the planned pickups of 140 random reachable fish lift the fish
by 18.1 s at the latest (the fixed fish's by 16 s)."""


class FishPickup(TankTask):
    """Pick the dead fish off the floor: held (< 30 mm from the tcp) and lifted > 50 mm for 0.5 s.

    Args:
        fish: A fixed pose (:class:`bravo_sim.tasks.scenarios.geometry.FishPose` or (x [m], y [m],
            yaw [rad])); None (default) draws a reachable pose each episode from the task's random.
        random_geometry: False keeps the model's pose (None: draw unless ``fish`` is given).
    """

    hold_time = FISH_HOLD

    def __init__(self, *args, fish=None, random_geometry: bool | None = None, **kwargs):
        self._draw, self.fish = suite_geometry.fish_option(fish, random_geometry, kwargs.get("arm", DEFAULT_ARM))
        self._fish_start = self.fish.centre
        super().__init__(*args, **kwargs)

    def draw_scene(self) -> None:
        if self._draw:
            self.fish = suite_geometry.draw_fish(self.random, self.arm)

    def initialize_scene(self, physics: Physics) -> None:
        suite_geometry.place(physics, self.fish)  # lying on its side, long axis turned to its yaw
        self._fish_start = self.fish.centre
        physics.named.model.site_pos["target"] = self._fish_start

    def after_step(self, physics: Physics) -> None:
        physics.named.model.site_pos["target"] = physics.fish_position()
        super().after_step(physics)

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        obs = self.common_observation(physics)
        obs["to_fish"] = physics.fish_position() - obs["tcp_position"]
        obs["fish_orientation"] = physics.fish_orientation()
        obs["fish_velocity"] = physics.fish_velocity()
        obs["fish_contacts"] = physics.fish_contacts()
        return self.finish_observation(physics, obs)

    def tool_error(self, physics: Physics) -> float:
        return float(np.linalg.norm(physics.fish_position() - physics.tcp_position()))

    def _lift(self, physics: Physics) -> float:
        return float(physics.fish_position()[2] - self._fish_start[2])

    def meets_criterion(self, physics: Physics) -> bool:
        return self.tool_error(physics) < FISH_HELD_DISTANCE and self._lift(physics) > FISH_LIFT

    def failed(self, physics: Physics) -> bool:
        return float(np.linalg.norm(physics.fish_position() - physics.shoulder_position())) > ARM_REACH

    def get_reward(self, physics: Physics) -> float:
        if self.meets_criterion(physics):
            return 1.0
        distance = self.tool_error(physics)
        held = float(distance < FISH_HELD_DISTANCE and np.all(physics.fish_contacts()))
        lifted = float(rewards.tolerance(self._lift(physics), bounds=(FISH_LIFT, np.inf), margin=FISH_LIFT, sigmoid="linear"))
        return FISH_SHAPING * (0.4 * closeness(distance, FISH_HELD_DISTANCE, 0.2) + 0.3 * held * (1.0 + lifted))

    def phase(self, physics: Physics) -> str:
        if self.success:
            return "success"
        return "lift" if np.all(physics.fish_contacts()) else "reach"


@SUITE.add("benchmarking")
def fish_pickup(time_limit=FISH_PICKUP_TIME_LIMIT, random=None, water=True, environment_kwargs=None, **task_kwargs):
    """Pick up the dead fish (held within 30 mm of the tcp, lifted 50 mm, 0.5 s) in a random current."""
    return environment(FishPickup, time_limit, random, water, environment_kwargs, task_kwargs)
