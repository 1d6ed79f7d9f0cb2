"""The tank cleaning task: approach the wall patch's circle, then follow a target once round it
with the jaws normal to the wall, in a random current (see :mod:`bravo_sim.tasks.suite.tank_task`
for what every task shares)."""

from __future__ import annotations

import collections
import math

import numpy as np
from dm_control.utils import rewards

from bravo_sim.names import DEFAULT_ARM
from bravo_sim.tasks.scenarios.geometry import WallPatch, circle_basis
import bravo_sim.tasks.suite.geometry as suite_geometry
from bravo_sim.tasks.suite.domain import SUITE, environment
from bravo_sim.tasks.suite.physics import Physics
from bravo_sim.tasks.suite.shaping import closeness
from bravo_sim.tasks.suite.tank_task import TankTask

CLEANING_TOLERANCE = 0.005
"""[m] The tcp must stay this close to the moving target all the way round (the case study's 5 mm)."""
CLEANING_AXIS_TOLERANCE = 0.1
"""[rad] ... with the jaws this close to normal to the wall (an assumption: a brush's tilt
that still scrubs)."""
APPROACH_TIME = 14.0
"""[s] The target waits at the circle's lowest point this long: the case study's
collision-free approach from the stowed pose to the model's patch arrives at 13.3 s, those
to 52 random reachable patches by 11.6 s."""
CIRCLE_TIME = 20.0
"""[s] Then it goes once round the circle, rest to rest (quintic in angle: peak tool speed
0.118 m/s on the largest, 0.20 m circle; the time-optimal circles of random patches take
up to 13.8 s)."""
CLEANING_SHAPING = 0.25
"""Largest reward of a step off the circle's tolerance: a controller that misses the 5 mm
earns far less than one on the circle all the way round."""
TANK_CLEANING_TIME_LIMIT = APPROACH_TIME + CIRCLE_TIME
"""[s] Tank cleaning episode: the approach, then one turn."""


class TankCleaning(TankTask):
    """Approach the cleaning circle, then follow a target once round it, jaws normal to the wall.

    Args:
        patch: A fixed wall patch (:class:`bravo_sim.tasks.scenarios.geometry.WallPatch` or (angle
            [rad], height [m][, radius [m]]), the radius by default the largest that fits); None
            (default) draws a patch each episode from the task's random, its circle the largest that fits.
        random_geometry: False keeps the model's patch and its 0.20 m circle (None: draw
            unless ``patch`` is given).
    """

    def __init__(self, *args, patch=None, random_geometry: bool | None = None, **kwargs):
        self._draw, self.patch = suite_geometry.patch_option(patch, random_geometry, kwargs.get("arm", DEFAULT_ARM))
        self._on_track = True
        super().__init__(*args, **kwargs)

    @property
    def patch(self) -> WallPatch:
        """The episode's wall patch (its circle's centre, normal and basis cached: the target is
        evaluated several times a step)."""
        return self._patch

    @patch.setter
    def patch(self, patch: WallPatch) -> None:
        self._patch, self._centre, self._normal = patch, patch.centre, patch.normal
        self._e1, self._e2 = circle_basis(patch)

    @property
    def centre(self) -> np.ndarray:
        """[m] The circle's centre."""
        return self._centre.copy()

    def draw_scene(self) -> None:
        if self._draw:
            self.patch = suite_geometry.draw_patch(self.random, self.arm)

    def initialize_scene(self, physics: Physics) -> None:
        physics.named.model.site_pos["target"] = self.target(0.0)
        suite_geometry.draw_circle(physics, self.patch)
        self._on_track = True

    def angle(self, time: float) -> tuple[float, float, float]:
        """The target's angle round the circle [rad] and its first two derivatives at ``time`` [s]."""
        tau = np.clip((time - APPROACH_TIME) / CIRCLE_TIME, 0.0, 1.0)
        inside = 0.0 < (time - APPROACH_TIME) < CIRCLE_TIME
        s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        sd = 30 * tau**2 * (1 - tau) ** 2 / CIRCLE_TIME if inside else 0.0
        sdd = 60 * tau * (1 - tau) * (1 - 2 * tau) / CIRCLE_TIME**2 if inside else 0.0
        return 2 * np.pi * s, 2 * np.pi * sd, 2 * np.pi * sdd

    def target(self, time: float) -> np.ndarray:
        """Where the tcp should be at ``time`` [s] (the circle's lowest point until the approach ends)."""
        angle = self.angle(time)[0]
        return self._centre + self._patch.radius * (math.cos(angle) * self._e1 + math.sin(angle) * self._e2)

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        obs = self.common_observation(physics)
        obs["to_target"] = self.target(physics.data.time) - obs["tcp_position"]
        obs["to_circle_start"] = self.target(0.0) - obs["tcp_position"]
        obs["to_circle_centre"] = self.centre - obs["tcp_position"]  # radius: |to_circle_start - to_circle_centre|
        obs["axis_to_normal"] = self._normal - obs["tool_axis"]  # the wall normal the jaws must point along
        return self.finish_observation(physics, obs)

    def tool_error(self, physics: Physics) -> float:
        return float(np.linalg.norm(self.target(physics.data.time) - physics.tcp_position()))

    def _axis_error(self, physics: Physics) -> float:
        return float(np.arccos(np.clip(physics.tool_axis() @ self._normal, -1.0, 1.0)))

    def _circling(self, physics: Physics) -> bool:
        return physics.data.time > APPROACH_TIME + 1e-9

    def _on_circle(self, physics: Physics) -> bool:
        return self.tool_error(physics) <= CLEANING_TOLERANCE and self._axis_error(physics) <= CLEANING_AXIS_TOLERANCE

    def meets_criterion(self, physics: Physics) -> bool:
        return self._on_track and physics.data.time >= APPROACH_TIME + CIRCLE_TIME - 1e-9

    def after_step(self, physics: Physics) -> None:
        physics.named.model.site_pos["target"] = self.target(physics.data.time)
        if self._circling(physics) and not self._on_circle(physics):
            self._on_track = False
        super().after_step(physics)

    def get_reward(self, physics: Physics) -> float:
        error = max(0.0, self.tool_error(physics) - CLEANING_TOLERANCE)
        axis = float(rewards.tolerance(self._axis_error(physics), bounds=(0.0, CLEANING_AXIS_TOLERANCE), margin=0.5))
        if not self._circling(physics):
            return 0.2 * CLEANING_SHAPING * closeness(error, 0.03, 0.3) * axis  # the approach: a little shaping only
        if self._on_circle(physics):
            return 1.0
        return CLEANING_SHAPING * closeness(error, CLEANING_TOLERANCE, 0.03) * axis

    def phase(self, physics: Physics) -> str:
        if self.success:
            return "success"
        return "circle" if self._circling(physics) else "approach"


@SUITE.add("benchmarking")
def tank_cleaning(time_limit=TANK_CLEANING_TIME_LIMIT, random=None, water=True, environment_kwargs=None, **task_kwargs):
    """Approach the cleaning circle, then follow the target once round within 5 mm, in a random current."""
    return environment(TankCleaning, time_limit, random, water, environment_kwargs, task_kwargs)
