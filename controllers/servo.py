"""Each joint's servo as the real actuator runs it: :class:`ServoBank`, the six joints and the jaws.

What a Reach Bravo 7 actuator does with its modes and setpoints ([S]: Reach's protocol, see
:mod:`bravo_sim.controllers.servo_limits` for the sources and the units), on the simulated arm:

* **position**: a profiled move (:mod:`bravo_sim.controllers.servo_profile`) from the current
  reference to the setpoint within the velocity and acceleration limits, re-planned from where
  the reference is when a new setpoint arrives; positions outside the limits are refused
  (the real arm ignores them [S]); **indexed relative position** the same, to a setpoint given
  from the position index (:meth:`ServoBank.set_indexed_position`);
* **velocity**: the reference velocity ramped to the setpoint at the acceleration limit, the
  position integrated, braking to rest at the position limit ahead (a move to that limit at the
  setpoint's speed); setpoints beyond the velocity limits saturate [S];
* **current**: joint torque = Kt N eta I, the current clipped at its limits [S] with the
  over-current flag set; the torque goes to the motor directly, bypassing the tracking
  (the arm may drop, as [S] warns); **torque** (the MKII only [S]): the same in N m;
* **standby** and **disabled** hold the joint where it is (measured) when the mode is entered
  [A: the protocol does not say what the actuator does]; a position, velocity, current or torque
  command switches the device into that mode from any mode but disabled, where it is ignored [S].

The joints in the tracking modes (standby, disabled, position, velocity) are tracked by the
project's computed-torque controller: :meth:`ServoBank.step` writes their reference
(``q_ref``, ``qd_ref``, ``qdd_ref``), :meth:`ServoBank.feedforward` the controller's row, and
:meth:`ServoBank.merge` puts the controller's torques and the current-mode torques together,
clipped at the current limits. The jaws' position servo (the model's ``jaws`` actuator, an
opening [rad]) gets :attr:`ServoBank.jaw_command`. :func:`bravo_sim.controllers.servo_drive.drive`
binds all of it to a plant into one closure per physics step. A step allocates nothing.
"""

from __future__ import annotations

import math
import numbers

import mujoco
import numpy as np

from bravo_sim import ArmIndex, InvalidArgumentError
from bravo_sim.controllers.inverse_dynamics import clip_ufunc
from bravo_sim.controllers.servo_limits import (DIRECT_MODES, JAWS, LIMIT_KINDS, N_DEVICES, POSITION_MODES, JawServo, Mode,
                                                 ServoLimits, check_mode, describe, finite, indexed_target, read_only)
from bravo_sim.controllers.servo_profile import Move, Moves, stopping_point
from bravo_sim.names import DEFAULT_ARM


class ServoBank:
    """The seven servos (device index 0..5: joint1..joint6, 6: the jaws), vectorised.

    Units [rad, rad/s, rad/s^2] for the joints, [m, m/s, m/s^2] of push-rod travel for the jaws,
    [A] and [N m] for both. Every device starts in standby, holding the given state.

    Args:
        limits: The factory limits (:meth:`ServoLimits.for_arm`); the custom limits start there.
        jaw: The jaw actuator.
        q: The arm's joint angles now (6,) [rad].
        jaw_opening: The finger opening now [rad].

    Attributes (buffers the caller reads; updated in place):
        q_ref, qd_ref, qdd_ref: The joints' reference (6,) [rad, rad/s, rad/s^2] (:meth:`step`).
        torque: The joints' direct torques (6,) [N m], where ``torque_mask`` (6,) is set.
        jaw_command: The jaw actuator's command (1,) [rad].
        current: Each device's motor current (7,) [A] (:meth:`merge`).
        over_current: Where a current is at its limit (7,) (:meth:`merge`).
        modes: Every device's mode value (7,) (read-only, as the three below).
        setpoints: (3, 7) The last accepted position [rad | m], velocity [rad/s | m/s] and current
            [A] setpoints, the last two saturated at the limits.
        custom_limits: (3, 7, 2) The custom (min, max) limits of :data:`LIMIT_KINDS`: position,
            velocity, current (the protocol sends them as [max, min]).
        position_index: (7,) Each device's position index [rad | m] (0 until one is captured).
    """

    def __init__(self, limits: ServoLimits, jaw: JawServo, q, jaw_opening: float):
        self.limits, self.jaw, n = limits, jaw, N_DEVICES
        self._per_amp = np.array(limits.torque_per_amp)
        self._moves = Moves(n)
        self._p, self._v, self._a, self._measured_q, self._measured_qd, self._torque_setpoint, self.current = np.zeros((7, n))
        self.q_ref, self.qd_ref, self.qdd_ref = self._p[:JAWS], self._v[:JAWS], self._a[:JAWS]
        self._direct, self._saturated, self.over_current = np.zeros((3, n), dtype=bool)
        """Devices in current or torque mode; current setpoints saturated; currents at a limit."""
        self.torque_mask = self._direct[:JAWS]
        self.torque, self._clipped, self._scratch = np.zeros((3, JAWS))
        self._hit = np.zeros(JAWS, dtype=bool)
        self.jaw_command = np.zeros(1)
        self._modes = np.zeros(n, dtype=np.int16)
        self._setpoints = np.zeros((3, n))
        """Position, velocity and current setpoints [rad | m, rad/s | m/s, A]."""
        self._custom = np.zeros((3, n, 2))
        """Custom position, velocity and current limits (min, max) per device."""
        self._torque_bounds, self._origin = np.zeros((2, JAWS)), np.zeros(n)
        self.modes, self.setpoints, self.custom_limits = read_only(self._modes), read_only(self._setpoints), read_only(self._custom)
        self.position_index = read_only(self._origin)
        self.reset(q, jaw_opening)

    @classmethod
    def for_model(cls, model: mujoco.MjModel, data: mujoco.MjData, arm: str = DEFAULT_ARM,
                  acceleration: tuple[float, ...] | None = None) -> ServoBank:
        """The servos of ``arm`` (``bravo_sim.names.ARM_NAMES``) on the plant ``model``'s jaw
        actuator, at ``data``'s state; ``acceleration``: the profiles' acceleration limits (7)
        [rad/s^2, m/s^2], None: the planner's."""
        views = ArmIndex.of(model).views(data)
        return cls(ServoLimits.for_arm(arm, acceleration), JawServo.of(model), views.q, float(views.jaw[0]))

    def reset(self, q, jaw_opening: float) -> None:
        """As at power-up: every device in standby holding ``q`` (6,) [rad] and ``jaw_opening``
        [rad], setpoints and position indexes cleared, the custom limits back to the factory's
        (unsaved configuration is lost at power-down [S])."""
        q = np.asarray(q, dtype=float)
        if q.shape != (JAWS,) or not np.all(np.isfinite(q)) or not math.isfinite(jaw_opening):
            raise InvalidArgumentError(f"the state must be 6 finite joint angles [rad] and a finite opening [rad], got {q!r}, {jaw_opening!r}")
        f = self.limits
        self._custom[:] = np.array([f.position, f.velocity, f.current])
        self._update_torque_bounds()
        self._measured_q[:JAWS], self._measured_q[JAWS] = q, jaw_opening / f.jaw_rad_per_m
        self._measured_qd[:], self._setpoints[:], self._torque_setpoint[:], self._origin[:], self._modes[:] = 0.0, 0.0, 0.0, 0.0, Mode.STANDBY
        self._direct[:], self._saturated[:], self.over_current[:], self._any_direct, self._dt = False, False, False, False, 0.0
        for i in range(N_DEVICES):
            self._hold(i)
        self._p[:], self._v[:], self._a[:] = self._measured_q, 0.0, 0.0

    def mode(self, i: int) -> Mode:
        """Device ``i``'s mode."""
        return Mode(int(self._modes[self._index(i)]))

    def set_mode(self, i: int, mode: int) -> None:
        """Put device ``i`` in ``mode`` (a :class:`Mode` or its protocol value); the same mode
        again changes nothing. Entered by this call, position (and indexed relative position,
        its index captured where the joint is [S]) comes to rest where the reference can stop
        (its stopping point) [A], velocity ramps to 0 [A], current and torque start at 0 (the
        arm may drop [S]), standby and disabled hold where the joint is.

        Raises:
            InvalidArgumentError, UnknownNameError: A bad index or mode (the message lists the valid ones).
        """
        i, mode = self._index(i), check_mode(mode, self.limits.torque_mode)
        if mode == self._modes[i]:
            return
        if mode in (Mode.STANDBY, Mode.DISABLED):
            self._enter(i, mode)
            self._hold(i)
        elif mode in POSITION_MODES:
            if mode == Mode.INDEXED_RELATIVE_POSITION:
                self._origin[i] = self._measured_q[i]
            p, v = self._reference(i)
            lo, hi = self._custom[0, i]
            self._enter(i, mode)
            self._go_to(i, p, v, min(max(stopping_point(p, v, self.limits.acceleration[i]), lo), hi))
        elif mode == Mode.VELOCITY:
            self._command_velocity(i, 0.0)
        else:
            self._command_torque(i, mode, 0.0, False)

    def set_position(self, i: int, position: float) -> bool:
        """Move device ``i`` to ``position`` [rad | m], switching it to position mode. Returns
        False if the device is disabled (ignored [S]), else True.

        Raises:
            InvalidArgumentError: A bad index, a position not finite or outside the position
                limits (the real arm ignores it [S]): refused, nothing changes.
        """
        if (accepted := self._accepted(i, position, "position")) is None:
            return False
        i, x, _ = accepted
        p, v = self._reference(i)
        self._enter(i, Mode.POSITION)
        self._go_to(i, p, v, x)
        return True

    def set_indexed_position(self, i: int, offset: float) -> bool:
        """Move device ``i`` to ``offset`` [rad | m] from its position index (a joint to the
        nearest turn: :func:`~bravo_sim.controllers.servo_limits.indexed_target`), switching it to
        indexed relative position; entered so (from any mode but disabled), the index is captured
        so that this first demand is where the joint is [A] (Reach's earlier SDK: "an offset is
        created between the indexed position demand received and the current position").
        Returns False if disabled (ignored [S]), else True. Raises InvalidArgumentError (refused,
        nothing changes): a bad index, an offset not finite, its target outside the position limits.
        """
        i = self._index(i)
        x = finite(offset, f"the indexed position setpoint of {describe(i)}")
        if self._modes[i] == Mode.DISABLED:
            return False
        p, v = self._reference(i)
        origin = self._origin[i] if self._modes[i] == Mode.INDEXED_RELATIVE_POSITION else self._measured_q[i] - x
        target, (lo, hi) = indexed_target(origin, x, p, i < JAWS), self._custom[0, i]
        if not lo <= target <= hi:
            raise InvalidArgumentError(f"the indexed position {x!r} of {describe(i)} puts it at {target:g}, outside its limits [{lo:g}, {hi:g}]: refused")
        self._origin[i] = origin
        self._enter(i, Mode.INDEXED_RELATIVE_POSITION)
        self._go_to(i, p, v, target)
        return True

    def set_velocity(self, i: int, velocity: float) -> bool:
        """Run device ``i`` at ``velocity`` [rad/s | m/s], saturated at its velocity limits [S],
        switching it to velocity mode. Returns False if disabled (ignored [S]), else True.

        Raises:
            InvalidArgumentError: A bad index or a velocity not finite: refused, nothing changes.
        """
        if (accepted := self._accepted(i, velocity, "velocity")) is None:
            return False
        self._command_velocity(accepted[0], accepted[2])
        return True

    def set_current(self, i: int, current: float) -> bool:
        """Drive device ``i``'s motor with ``current`` [A], saturated at its current limits [S]
        (the over-current flag then set), switching it to current mode. Returns False if
        disabled (ignored [S]), else True.

        Raises:
            InvalidArgumentError: A bad index or a current not finite: refused, nothing changes.
        """
        if (accepted := self._accepted(i, current, "current")) is None:
            return False
        i, amps, clipped = accepted
        self._command_torque(i, Mode.CURRENT, clipped, clipped != amps)
        return True

    def set_torque(self, i: int, torque: float) -> bool:
        """Drive device ``i`` with ``torque`` [N m], saturated at its current limits' torque, in
        torque mode (the MKII only [S]). Returns False if disabled (ignored [S]), else True.

        Raises:
            InvalidArgumentError: A bad index, no torque mode on this arm, or a torque not
                finite: refused, nothing changes.
        """
        check_mode(Mode.TORQUE, self.limits.torque_mode)
        if (accepted := self._accepted(i, torque, "torque")) is None:
            return False
        i, tau, clipped = accepted
        self._command_torque(i, Mode.TORQUE, clipped / self._per_amp[i], clipped != tau)
        return True

    def set_limits(self, kind: str, i: int, low: float, high: float) -> None:
        """Device ``i``'s custom ``kind`` limits (one of :data:`LIMIT_KINDS`) within the factory's,
        which they cannot override [S]: position low < high [rad | m], velocity low < 0 < high
        [rad/s | m/s], current low <= 0 <= high [A]. A move under way is re-planned under them (to
        its target clipped into new position limits); a current or torque setpoint is saturated.

        Raises:
            UnknownNameError, InvalidArgumentError: Not a kind of limit, a bad index, limits not
                finite, out of order or beyond the factory's: refused, nothing changes.
        """
        i = self._index(i)
        lo, hi = self.limits.check(kind, i, low, high)
        row = LIMIT_KINDS.index(kind)
        self._custom[row, i] = lo, hi
        if row < 2:
            v_lo, v_hi = self._custom[1, i]
            self._setpoints[1, i] = min(max(self._setpoints[1, i], v_lo), v_hi)
            self._replan(i)
            return
        self._update_torque_bounds()
        if self._direct[i]:
            amps = self._setpoints[2, i]
            clipped = min(max(amps, lo), hi)
            self._command_torque(i, Mode(int(self._modes[i])), clipped, bool(self._saturated[i]) or clipped != amps)

    def step(self, q: np.ndarray, qd: np.ndarray, jaw_opening: float, dt: float) -> None:
        """One control step at the plant's state: the reference now into ``q_ref``, ``qd_ref``,
        ``qdd_ref`` (the measured state where a joint is in current or torque mode, so that the
        controller does not fight it), the direct torques into ``torque``, the jaw command into
        ``jaw_command``; then every move ``dt`` on. ``q`` (6,) [rad], ``qd`` (6,) [rad/s] and
        ``jaw_opening`` [rad] are the plant's, ``dt`` the control period [s] (> 0).
        """
        if not dt > 0.0:
            raise InvalidArgumentError(f"the control period must be > 0 s, got {dt!r}")
        measured_q, measured_qd, direct, k = self._measured_q, self._measured_qd, self._direct, self.limits.jaw_rad_per_m
        measured_q[:JAWS] = q
        measured_q[JAWS] = jaw_opening / k
        measured_qd[:JAWS] = qd
        self._moves.evaluate(self._p, self._v, self._a)
        if self._any_direct:
            np.copyto(self._p, measured_q, where=direct)
            np.copyto(self._v, measured_qd, where=direct)
            np.copyto(self._a, 0.0, where=direct)
        self.torque[:] = self._torque_setpoint[:JAWS]
        lo, hi = self.jaw.opening
        if direct[JAWS]:  # a torque through the position servo: its spring stretched by tau / kp
            command = jaw_opening + self._torque_setpoint[JAWS] / self.jaw.kp
        else:
            command = k * self._p[JAWS]
        self.jaw_command[0] = min(max(command, lo), hi)
        self._moves.advance(dt)
        self._dt = dt

    def feedforward(self, kp: np.ndarray, kd: np.ndarray, out: np.ndarray) -> None:
        """The computed-torque controller's row r = qdd_ref + Kp q_ref + Kd qd_ref (6,) [rad/s^2]
        into ``out``, as :meth:`InverseDynamicsController.feedforward
        <bravo_sim.controllers.inverse_dynamics.InverseDynamicsController.feedforward>` makes it,
        from the controller's stiffness ``kp`` (6,) [1/s^2] and damping ``kd`` (6,) [1/s] (``controller.gains``).
        """
        np.multiply(kp, self.q_ref, out)
        np.add(out, self.qdd_ref, out)
        np.multiply(kd, self.qd_ref, self._scratch)
        np.add(out, self._scratch, out)

    def merge(self, controller_torque: np.ndarray, out: np.ndarray, jaw_force: float = 0.0) -> None:
        """The joints' motor torques into ``out`` (6,) [N m]: the controller's clipped at the
        current limits (the motor's current limit applies in every mode), the direct torques where
        a joint is in current or torque mode; ``current`` (7,) [A] and ``over_current`` (7,) with them.

        Args:
            controller_torque: The tracking controller's torques (6,) [N m].
            out: Where the torques go (6,) (e.g. the plant's ctrl).
            jaw_force: The jaw actuator's force [N m] (``data.actuator_force``), for the jaws'
                current outside current and torque mode.
        """
        clipped, hit, direct = self._clipped, self._hit, self.torque_mask
        clip_ufunc(controller_torque, self._torque_bounds[0], self._torque_bounds[1], clipped)
        np.not_equal(clipped, controller_torque, hit)
        np.copyto(clipped, self.torque, where=direct)
        out[:] = clipped
        np.divide(clipped, self._per_amp[:JAWS], self.current[:JAWS])
        self.over_current[:JAWS] = hit
        np.copyto(self.over_current[:JAWS], self._saturated[:JAWS], where=direct)
        if self._direct[JAWS]:
            self.current[JAWS], self.over_current[JAWS] = self._setpoints[2, JAWS], self._saturated[JAWS]
        else:
            amps = jaw_force / self._per_amp[JAWS]
            lo, hi = self._custom[2, JAWS]
            self.current[JAWS], self.over_current[JAWS] = amps, not lo < amps < hi

    def _index(self, i) -> int:
        if isinstance(i, bool) or not isinstance(i, numbers.Integral) or not 0 <= i < N_DEVICES:
            raise InvalidArgumentError(f"device index must be 0..{N_DEVICES - 1} (joint1..joint6, the jaws), got {i!r}")
        return int(i)

    def _accepted(self, i, value, what: str) -> tuple[int, float, float] | None:
        """(index, value, value saturated at the limits [S]) of a ``what`` setpoint (position,
        velocity, current or torque) for device ``i``; None if it is disabled (ignored [S]).

        Raises:
            InvalidArgumentError: A bad index, a value not finite, a position outside the limits
                (the real arm ignores it [S]).
        """
        i = self._index(i)
        x = finite(value, f"the {what} setpoint of {describe(i)}")
        row = ("position", "velocity", "current", "torque").index(what)
        lo, hi = self._custom[min(row, 2), i] * (self._per_amp[i] if row == 3 else 1.0)
        if row == 0 and not lo <= x <= hi:
            raise InvalidArgumentError(f"the position setpoint {x!r} of {describe(i)} is outside its limits [{lo:g}, {hi:g}]: refused")
        return None if self._modes[i] == Mode.DISABLED else (i, x, float(min(max(x, lo), hi)))

    def _enter(self, i: int, mode: Mode) -> None:
        self._modes[i] = mode
        self._direct[i] = mode in DIRECT_MODES
        self._any_direct = bool(self._direct.any())
        if not self._direct[i]:
            self._torque_setpoint[i] = self._setpoints[2, i] = 0.0
            self._saturated[i] = False

    def _reference(self, i: int) -> tuple[float, float]:
        """Where device ``i``'s reference is at the next step (in current or torque mode: where the
        joint will be, from its last measured state)."""
        if self._direct[i]:
            return float(self._measured_q[i] + self._dt * self._measured_qd[i]), float(self._measured_qd[i])
        p, v, _ = self._moves.state(i)
        return p, v

    def _hold(self, i: int) -> None:
        self._moves.load(i, Move.hold(float(self._measured_q[i])))

    def _go_to(self, i: int, p: float, v: float, target: float, up: float | None = None, down: float | None = None) -> None:
        lo, hi = self._custom[1, i]
        self._moves.load(i, Move.plan(p, v, target, hi if up is None else up, -lo if down is None else down, self.limits.acceleration[i]))
        if self._modes[i] in POSITION_MODES:
            self._setpoints[0, i] = target

    def _command_velocity(self, i: int, v: float) -> None:
        p, v0 = self._reference(i)
        self._enter(i, Mode.VELOCITY)
        self._setpoints[1, i] = v
        lo, hi = self._custom[0, i]
        if v == 0.0:  # come to rest, braking at the acceleration limit
            self._go_to(i, p, v0, stopping_point(p, v0, self.limits.acceleration[i]))
        else:
            self._go_to(i, p, v0, hi if v > 0.0 else lo, abs(v), abs(v))

    def _command_torque(self, i: int, mode: Mode, amps: float, saturated: bool) -> None:
        self._enter(i, mode)
        self._setpoints[2, i], self._saturated[i] = amps, saturated
        self._torque_setpoint[i] = amps * self._per_amp[i]
        self.over_current[i] = saturated

    def _replan(self, i: int) -> None:
        mode = self._modes[i]
        if mode in POSITION_MODES:
            p, v = self._reference(i)
            lo, hi = self._custom[0, i]
            self._go_to(i, p, v, min(max(self._setpoints[0, i], lo), hi))
        elif mode == Mode.VELOCITY:
            self._command_velocity(i, float(self._setpoints[1, i]))

    def _update_torque_bounds(self) -> None:
        np.multiply(self._custom[2, :JAWS].T, self._per_amp[:JAWS], self._torque_bounds)
