"""The suite's common ground: :class:`TankTask`, the base of every task (a start near stowed,
a random current, the action modes, success and termination).

Episodes run to the time limit, as dm_control's: a success does not end one (the task goes on
paying 1 per step while its criterion holds), so the plain sum of the rewards is the return that
ranks policies. The fish leaving the arm's reach and a simulation blow-up end an episode with
discount 0. Every reward is in [0, 1]: 1 on a step that meets the task's criterion, the task's
shaping (:mod:`~bravo_sim.tasks.suite.shaping`) below 1 on any other. Observations are on one
scale: angles [rad], positions and displacements [m], joint velocities as a fraction of their
limit (1.57 rad/s). The tasks: :mod:`~bravo_sim.tasks.suite.reach`,
:mod:`~bravo_sim.tasks.suite.fish_pickup`, :mod:`~bravo_sim.tasks.suite.tank_cleaning`.
"""

from __future__ import annotations

import collections

import numpy as np
from dm_control import mujoco
from dm_control.suite import base
from dm_env import specs

import bravo_sim
from bravo_sim.controllers.servo_limits import ServoLimits
from bravo_sim.flow.forcing import relative_fluctuation
from bravo_sim.names import CURRENT_FIELD_NAMES, DEFAULT_ARM, DEFAULT_CURRENT_FIELD
from bravo_sim.tasks.suite.actuation import ACTION_MODES, DEFAULT_ACTION_MODE, Actuation, make_actuation
from bravo_sim.tasks.suite.physics import Physics
from bravo_sim.limits import TURBULENCE_TIME
from bravo_sim.water.turbulence import turbulent_current

CURRENT_UPDATE = 0.02
"""[s] A turbulent current changes every 20 ms (as in ``bravo-sim run``)."""
START_SPREAD = 0.05
"""[rad] Each joint starts up to this far from the stowed pose (uniform), clear of contact."""


class TankTask(base.Task):
    """Common ground: a start near stowed, a random current, the action modes, success.

    Args:
        time_limit: Episode length [s] (the current is pre-sampled for it).
        max_current: Largest mean current speed drawn [m/s] (0..2).
        max_turbulence: Largest turbulence intensity drawn (std per axis / mean speed).
        observe_current: Add ``current`` [m/s] to the observation (a real arm does not know it):
            the water's velocity at the tcp.
        observe_success: Add ``success`` (1.0 once the episode has met its criterion).
        raw_actions: With ``action_mode="torque"``: actions in the actuators' own units (6
            torques [N m], jaw opening [rad]) instead of [-1, 1].
        random: Seed or ``numpy.random.RandomState``: the only source of randomness.
        arm: One of ``bravo_sim.ARMS`` (the environment loads that arm's tank).
        action_mode: One of :data:`~bravo_sim.tasks.suite.actuation.ACTION_MODES` (default
            :data:`~bravo_sim.tasks.suite.actuation.DEFAULT_ACTION_MODE`).
        current_field: One of :data:`bravo_sim.names.CURRENT_FIELD_NAMES`: ``uniform`` (one
            current everywhere: a drawn speed and horizontal heading), ``ras`` (the tank's
            rotational flow, :func:`bravo_sim.current_field`: the drawn speed its wall speed, the
            heading's sign its sense of rotation; each link feels the flow where it is), or
            ``grid`` (the flow of ``field_file``; the drawn speed is not used).
        field_file: The grid field's CSV or NPZ file (``grid`` only).
    """

    def __init__(self, time_limit: float, max_current: float = 0.4, max_turbulence: float = 0.2,
                 observe_current: bool = False, observe_success: bool = False, raw_actions: bool = False, random=None,
                 arm: str = DEFAULT_ARM, action_mode: str = DEFAULT_ACTION_MODE, current_field: str = DEFAULT_CURRENT_FIELD,
                 field_file: str | None = None):
        if arm not in bravo_sim.ARMS:
            raise bravo_sim.UnknownNameError("arm", arm, bravo_sim.ARMS)
        if action_mode not in ACTION_MODES:
            raise bravo_sim.UnknownNameError("action mode", action_mode, ACTION_MODES)
        if raw_actions and action_mode != "torque":
            raise bravo_sim.InvalidArgumentError(f"raw_actions needs action_mode 'torque', got {action_mode!r}")
        if current_field not in CURRENT_FIELD_NAMES:
            raise bravo_sim.UnknownNameError("current field", current_field, CURRENT_FIELD_NAMES)
        if (current_field == "grid") != (field_file is not None):
            raise bravo_sim.InvalidArgumentError("current_field 'grid' takes its velocities from field_file, and only it takes one")
        self._grid = bravo_sim.current_field("grid", path=field_file) if current_field == "grid" else None
        self.current_field = current_field
        """The current's kind (:data:`bravo_sim.names.CURRENT_FIELD_NAMES`)."""
        self.forcing: bravo_sim.FieldForcing | None = None
        """This episode's current-field forcing (None: a uniform current, MuJoCo's wind)."""
        self._tick, self._last_tick = -1, 0
        self.action_mode = action_mode
        """How actions drive the arm (:mod:`~bravo_sim.tasks.suite.actuation`)."""
        self.actuation: Actuation | None = None
        """The action mode bound to the physics (made at the first episode)."""
        self._speed_limits = np.array([hi for _, hi in ServoLimits.for_arm(arm).velocity[:6]])
        self._actuated: Physics | None = None
        self.arm = arm
        """The arm simulated (``bravo_sim.ARMS``)."""
        if not 0.0 <= max_current <= 2.0:
            raise bravo_sim.InvalidArgumentError(f"max_current must be in [0, 2] m/s, got {max_current!r}")
        if not 0.0 <= max_turbulence <= 1.0:
            raise bravo_sim.InvalidArgumentError(f"max_turbulence must be in [0, 1], got {max_turbulence!r}")
        self._time_limit, self._max_current, self._max_turbulence = time_limit, max_current, max_turbulence
        self._observe_current, self._observe_success, self._raw_actions = observe_current, observe_success, raw_actions
        self._currents = np.zeros((1, 3))
        self.time_limit = time_limit
        """[s] The episode's length."""
        self.success = False
        """Whether this episode has met the task's success criterion."""
        super().__init__(random=random)

    # Actions.
    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        raw = mujoco.action_spec(physics)
        if self._raw_actions:
            return raw
        return specs.BoundedArray(raw.shape, np.float64, -np.ones(raw.shape), np.ones(raw.shape), name=raw.name)

    def before_step(self, action, physics: Physics) -> None:
        index = min(int(physics.data.time / CURRENT_UPDATE + 1e-9), self._last_tick)
        if self.forcing is None:
            physics.model.ptr.opt.wind[:] = self._currents[index]
        elif index != self._tick:  # the field's forcing once a tick, as a run's
            self.forcing.update(index)
            self._tick = index
        self.actuation.apply(action, physics)

    # Episodes.
    def initialize_episode(self, physics: Physics) -> None:
        key = physics.model.ptr.key("stowed").id
        stowed = physics.model.key_qpos[key][: len(bravo_sim.ARM_JOINTS)].copy()  # this arm's stowed pose (joint1..6 lead qpos)
        self.draw_scene()
        for attempt in range(50):
            physics.data.qpos[:] = physics.model.key_qpos[key]
            physics.data.qvel[:] = 0.0
            physics.data.ctrl[:] = 0.0
            spread = START_SPREAD if attempt < 49 else 0.0
            physics.named.data.qpos[list(bravo_sim.ARM_JOINTS)] = stowed + self.random.uniform(-spread, spread, 6)
            self.initialize_scene(physics)
            physics.after_reset()
            if not physics.arm_in_contact():
                break
        self._draw_current(physics)
        if self.actuation is None or self._actuated is not physics:
            water = bool(physics.model.opt.density > 0)
            self.actuation, self._actuated = make_actuation(self.action_mode, physics, self.arm, water, self._raw_actions), physics
        self.actuation.reset(physics)
        self.success = False
        self._streak, self._last_time = 0.0, 0.0
        super().initialize_episode(physics)

    def draw_scene(self) -> None:
        """Draw the episode's geometry (fish pose, wall patch) from ``self.random``, once an episode."""

    def initialize_scene(self, physics: Physics) -> None:
        """Place the task's objects (fish, targets) for a new episode."""

    def _draw_current(self, physics: Physics) -> None:
        samples = int(np.ceil(self._time_limit / CURRENT_UPDATE)) + 2
        self.forcing, self._tick, self._currents = None, 0, np.zeros((1, 3))
        water = physics.model.opt.density > 0
        if water and self._max_current > 0:
            speed = self.random.uniform(0.0, self._max_current)
            heading = self.random.uniform(-np.pi, np.pi)
            intensity = self.random.uniform(0.0, self._max_turbulence)
            if self.current_field == "uniform":
                mean = speed * np.array([np.cos(heading), np.sin(heading), 0.0])
                self._currents = turbulent_current(mean, intensity, TURBULENCE_TIME, CURRENT_UPDATE, samples, self.random)
            else:
                field = self._grid or bravo_sim.current_field("ras", speed=speed, clockwise=bool(heading < 0))
                self._start_forcing(physics, field, intensity, samples)
        elif water and self._grid is not None:
            self._start_forcing(physics, self._grid, 0.0, samples)
        self._last_tick = len(self._currents) - 1 if self.forcing is None else samples - 1
        if self.forcing is None:
            physics.model.ptr.opt.wind[:] = self._currents[0]

    def _start_forcing(self, physics: Physics, field, intensity: float, samples: int) -> None:
        fluctuation = relative_fluctuation(intensity, TURBULENCE_TIME, CURRENT_UPDATE, samples, self.random) if intensity > 0 else None
        self.forcing = bravo_sim.FieldForcing(physics.model.ptr, physics.data.ptr, field, fluctuation,
                                              sites=(physics.model.ptr.site(bravo_sim.TCP_SITE).id,))
        self.forcing.update(0)

    # Success and termination.
    def meets_criterion(self, physics: Physics) -> bool:
        """Whether this instant meets the task's success criterion."""
        raise NotImplementedError

    hold_time = 0.0
    """[s] How long the criterion must hold without a break for success."""

    def after_step(self, physics: Physics) -> None:
        now = physics.data.time
        if self.meets_criterion(physics):
            self._streak += now - self._last_time  # the control step, whatever the environment's
            self.success = self.success or self._streak >= self.hold_time - 1e-9
        else:
            self._streak = 0.0
        self._last_time = now
        super().after_step(physics)

    def failed(self, physics: Physics) -> bool:
        """Whether the episode can no longer succeed and should end (discount 0)."""
        return False

    def get_termination(self, physics: Physics) -> float | None:
        if physics.diverged() or self.failed(physics):
            return 0.0
        return None  # a success goes on to the time limit (dm_control's Environment ends it there, discount 1)

    # Observations.
    def common_observation(self, physics: Physics) -> collections.OrderedDict:
        """What every task observes: the arm's joint angles [rad] and velocities (a fraction of
        their limit, 1.57 rad/s), the jaw opening [rad], the tcp [m] and the tool's axis (unit)."""
        obs = collections.OrderedDict()
        obs["joint_angles"] = physics.joint_angles()
        obs["joint_velocities"] = physics.joint_velocities() / self._speed_limits
        obs["jaw_opening"] = np.array([physics.jaw_opening()])
        obs["tcp_position"] = physics.tcp_position()
        obs["tool_axis"] = physics.tool_axis()
        return obs

    def finish_observation(self, physics: Physics, obs: collections.OrderedDict) -> collections.OrderedDict:
        """``obs`` with what the options add last (``current``, ``success``)."""
        if self._observe_current:
            obs["current"] = physics.current() if self.forcing is None else self.forcing.site_flow[0].copy()
        if self._observe_success:
            obs["success"] = np.array([float(self.success)])
        return obs

    def phase(self, physics: Physics) -> str:
        """What the task is asking for now (for captions)."""
        return "success" if self.success else "task"

    def tool_error(self, physics: Physics) -> float:
        """[m] The tcp's distance from where the task wants it now."""
        raise NotImplementedError

