"""The suite's action modes: how an action in [-1, 1] (six joints, then the jaws) drives the arm.

* ``torque``: joint torques scaled to the motors' limits, the jaw opening to [0, 0.5] rad
  (``raw_actions``: N m and rad). Zero action is zero torque: the arm sags.
* ``torque_residual``: torques of up to :data:`RESIDUAL_RANGE` of the motors' limits added to
  the holding torque against gravity and buoyancy at the pose of the step (``mj_inverse`` of the
  still-water model of the arm at zero velocity and acceleration): zero action holds the arm up
  (the current still pushes it).
* ``joint_velocity``: velocity setpoints, a fraction of each joint's velocity limit
  (1.57 rad/s; the jaws' push rod 0.067 m/s), run by the arm's servos in their velocity mode.
* ``joint_position``: position setpoints across each joint's range (the jaws' travel), run by
  the servos in their position mode: a profiled move to the setpoint, re-planned when it changes.
  Zero is the stowed pose (the episodes start near it), 1 and -1 the range's ends (linear on
  each side); zero opens the jaws halfway.

The two joint modes are :class:`~bravo_sim.controllers.servo.ServoBank`, the model of
``bravo-sim serve``'s servos (one model for both), tracked by the computed-torque controller on
the still-water model of the arm (it does not know the current) and bound to the plant by
:func:`~bravo_sim.controllers.servo_drive.drive` into the closure that
:class:`~bravo_sim.tasks.suite.physics.Physics` runs before every physics step.
"""

from __future__ import annotations

import mujoco
import numpy as np

import bravo_sim
from bravo_sim.controllers.factory import make_controller
from bravo_sim.controllers.models import controller_model
from bravo_sim.controllers.servo import ServoBank
from bravo_sim.controllers.servo_drive import drive
from bravo_sim.arm.arms import arm_parameters
from bravo_sim.controllers.servo_limits import ServoLimits
from bravo_sim.tasks.suite.physics import Physics

RESIDUAL_RANGE = 0.2
"""The residual torque's range in ``torque_residual``, a fraction of each motor's limit (the sum
is clipped at the limit): the expert's reaches need at most 13.5 % beyond the holding torque
(99 % of their steps under 2 %, the current up to 0.4 m/s included). The full range made an
agent's first exploration (SB3's Gaussian, std 1) spin the joints at a median 12.6 rad/s and
throw the tcp 0.6 m in 2 s (4.5 rad/s at 0.2): the arm seldom stayed near the target long enough
to learn the last centimetres (PPO's final distance stalled near 45 mm, docs/baselines_modes.csv)."""
ACTION_MODES = ("torque", "torque_residual", "joint_velocity", "joint_position")
"""The action modes (``task_kwargs={"action_mode": ...}``)."""
DEFAULT_ACTION_MODE = "torque_residual"
"""The suite's default, from PPO (SB3 defaults, VecNormalize) on ``reach`` in each mode
(benchmarks/train_baselines.py, docs/baselines_modes.csv; all at 10 ms a step): in
``torque_residual`` the deterministic policy's median final distance was 110 and 171 mm (two
seeds) at 51k env steps and 37 and 60 mm at 154k, while in ``joint_position`` and
``joint_velocity`` it was still 337 and 772 mm at 41k (no better than at 20k), at 2.3 times the
CPU per step (the servos' Python). At 10 ms a step, one setpoint moves a
servo's profiled move (accelerations of 0.29 to 0.79 rad/s^2) too little for PPO's one-second
horizon to credit it, while a torque acts at once; zero action holding the arm spares the
policy learning gravity and buoyancy first, which plain ``torque`` makes it do. With the
residual's range cut to :data:`RESIDUAL_RANGE` and reach's 20 ms period, PPO meets reach's
criterion on >= 80 % of held-out episodes within 500k env steps (README, "Reinforcement learning")."""


class Actuation:
    """Torque actions (``torque``): the base of every mode.

    Args:
        physics: The plant (its actuators' ranges scale the actions).
        raw: Actions in the actuators' own units (N m, rad) instead of [-1, 1].
    """

    name = "torque"

    def __init__(self, physics: Physics, raw: bool = False):
        self.raw = raw
        low, high = physics.model.actuator_ctrlrange.T.copy()
        self._low, self._top, self._span = low, high, high - low
        self._scaled = np.zeros(len(low))

    def normalized(self, action) -> np.ndarray:
        """``action`` clipped to [-1, 1] (a buffer of this object's)."""
        return np.clip(action, -1.0, 1.0, out=self._scaled)

    def reset(self, physics: Physics) -> None:
        """At an episode's start, the plant in its first state."""
        physics.substep = None

    def apply(self, action, physics: Physics) -> None:
        """Command ``action`` for the control step to come."""
        if self.raw:
            physics.set_control(action)
            return
        a = self.normalized(action)
        a += 1.0
        a *= 0.5 * self._span
        a += self._low
        physics.set_control(a)


class ResidualTorque(Actuation):
    """``torque_residual``: torques added to the holding torque at the step's pose.

    Args:
        physics: The plant.
        arm: Its arm (the model of the holding torque is this arm's, in still water).
        water: Whether the tank holds water (buoyancy).
    """

    name = "torque_residual"

    def __init__(self, physics: Physics, arm: str, water: bool = True):
        super().__init__(physics)
        self._model = controller_model("exact", water=water, arm=arm)
        self._data = mujoco.MjData(self._model)
        own = bravo_sim.ArmIndex.of(self._model)
        views = own.views(self._data)
        self._q, self._jaw = views.q, views.jaw
        self._hold = self._data.qfrc_inverse[own.dof_slice]
        self._high = RESIDUAL_RANGE * physics.model.actuator_ctrlrange[:6, 1]
        self._plant = physics.ids.arm

    def holding_torque(self, physics: Physics) -> np.ndarray:
        """[N m] (6,) Gravity less buoyancy at the plant's pose (a view, updated by each call)."""
        data = physics.data.ptr
        self._q[:] = data.qpos[self._plant.qpos]
        self._jaw[:] = data.qpos[self._plant.jaw_qpos]
        mujoco.mj_inverse(self._model, self._data)  # qvel and qacc stay 0: the static torque
        return self._hold

    def apply(self, action, physics: Physics) -> None:
        a = self.normalized(action)
        ctrl = physics.data.ptr.ctrl
        np.multiply(a[:6], self._high, ctrl[:6])
        ctrl[:6] += self.holding_torque(physics)
        np.clip(ctrl, self._low, self._top, out=ctrl)
        ctrl[6] = self._low[6] + 0.5 * (a[6] + 1.0) * self._span[6]


class JointServo(Actuation):
    """``joint_velocity`` and ``joint_position``: setpoints for the servos of ``bravo-sim serve``.

    Args:
        physics: The plant.
        arm: Its arm (the servos' limits, the controller's model).
        mode: ``"joint_velocity"`` or ``"joint_position"``.
        water: Whether the tank holds water (the controller's model).
    """

    def __init__(self, physics: Physics, arm: str, mode: str, water: bool = True):
        super().__init__(physics)
        self.name = mode
        model, data = physics.model.ptr, physics.data.ptr
        self._arm = physics.ids.arm
        still = controller_model("exact", water=water, arm=arm)
        self.controller = make_controller("idc", still, model.opt.timestep, model.actuator_ctrlrange[self._arm.actuators, 1].copy())
        self.bank = ServoBank.for_model(model, data, arm)
        self._data = data
        self._step = drive(self.bank, self.controller, model, data)
        limits = ServoLimits.for_arm(arm)
        if mode == "joint_velocity":
            self._command, self._centre = self.bank.set_velocity, np.zeros(7)
            self._up = self._down = np.array([hi for _, hi in limits.velocity])
        else:
            low, high = np.array(limits.position).T
            centre = np.array([*arm_parameters(arm).stowed_pose, 0.5 * (low[6] + high[6])])
            self._command, self._centre, self._up, self._down = self.bank.set_position, centre, high - centre, centre - low
            self._bounds = low, high
        self._setpoint, self._below, self._negative = np.zeros(7), np.zeros(7), np.zeros(7, dtype=bool)

    def reset(self, physics: Physics) -> None:
        data = self._data
        self.bank.reset(data.qpos[self._arm.qpos], float(data.qpos[self._arm.jaw_qpos[0]]))
        self.controller.reset()
        physics.substep = self._step

    def apply(self, action, physics: Physics) -> None:
        setpoint, a = self._setpoint, self.normalized(action)
        np.multiply(a, self._up, setpoint)
        np.multiply(a, self._down, self._below)
        np.less(a, 0.0, out=self._negative)
        np.copyto(setpoint, self._below, where=self._negative)
        setpoint += self._centre
        if self.name == "joint_position":  # rounding must not push a setpoint past a limit: the servo refuses those
            np.clip(setpoint, *self._bounds, out=setpoint)
        command = self._command
        for i in range(7):
            command(i, float(setpoint[i]))


def make_actuation(mode: str, physics: Physics, arm: str, water: bool = True, raw: bool = False) -> Actuation:
    """The actuation of ``mode`` (one of :data:`ACTION_MODES`) on ``physics``.

    Raises:
        UnknownNameError: Not an action mode (the message lists them).
        InvalidArgumentError: ``raw`` with a mode other than ``torque``.
    """
    if mode not in ACTION_MODES:
        raise bravo_sim.UnknownNameError("action mode", mode, ACTION_MODES)
    if raw and mode != "torque":
        raise bravo_sim.InvalidArgumentError(f"raw_actions needs action_mode 'torque', got {mode!r}")
    if mode == "torque":
        return Actuation(physics, raw)
    if mode == "torque_residual":
        return ResidualTorque(physics, arm, water)
    return JointServo(physics, arm, mode, water)
