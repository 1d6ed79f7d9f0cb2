"""What each of the Bravo 7's servos is and may do: the devices, the modes and the limits.

The devices are Reach's protocol devices in its order here: index 0..5 are joint1..joint6
(device IDs 0x07 rotate base .. 0x02 rotate end effector; Blueprint Lab's axes G..B) and
index 6 is the jaws (0x01, axis A). Units are SI throughout: the joints in rad, rad/s,
rad/s^2; the jaws in metres of push-rod travel (the protocol's mm, see :func:`jaw_opening`);
currents in A (the protocol's mA: converting is the protocol side's job).

Sources:
    [S]   Reach Robotics, "Reach System - Communication Protocol" (2022; the PDF in
          ``Reach-Robotics/reach_robotics_sdk``): section 5.2 (modes: Table 7; a control packet
          switches the mode except in Disabled or Passive; positions outside the limits are
          ignored; velocities and currents above the limits saturate), section 5.4 (limits are
          [max, min] pairs that do not override the factory limits).
    [P]   pybravo 0.1.1 (PyPI, MIT) ``protocol/device_id.py``: the Bravo 7's device IDs.
    [K]   Blueprint Lab, "Reach Bravo MKII Kinematic and Dynamic Properties", V2 (2022), Table 6:
          torque constants and the gear ratio (:mod:`bravo_sim.arm.parameters`).
    [U]   Blueprint Lab's ROS1 URDF ``bravo_description/urdf/bravo_7.urdf``: the push rod
          ``bravo_axis_a`` (prismatic, 0..0.035 m) drives each finger by ``mimic
          multiplier="15"`` [rad/m].
    [U2]  Reach's ROS2 xacro ``reach_bravo_description_mk2/urdf/end_effectors/finger_jaws.urdf.xacro``
          (commit 935ba1e): the MKII's push rod (0..0.01 m) drives the fingers by ``mimic
          multiplier="54"`` [rad/m].
    [A]   An assumption of this project, argued where it is made.
    The arm's own figures (ranges, speed, accelerations, motor constants) come from
    :mod:`bravo_sim.arm.parameters` with their sources.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import mujoco

from bravo_sim import ArmIndex
from bravo_sim.arm import parameters as p
from bravo_sim.arm.arms import arm_parameters
from bravo_sim.errors import InvalidArgumentError, UnknownNameError
from bravo_sim.names import ARM_NAMES, DEFAULT_ARM
from bravo_sim.reach.devices import AXIS_DEVICES, JAW_ROD_RATIO
from bravo_sim.reach.ids import Mode

DEVICE_IDS = tuple(int(d) for d in reversed(AXIS_DEVICES))
"""Reach's device ID of each device index: joint1 (rotate base, 0x07) .. joint6, then the jaws (0x01) [P]."""

DEVICE_NAMES = ("rotate base", "bend shoulder", "bend elbow", "rotate elbow", "bend forearm",
                "rotate end effector", "linear jaws")
"""[P]'s names of the devices, in index order."""

N_DEVICES = len(DEVICE_IDS)
JAWS = N_DEVICES - 1
"""The jaws' device index."""


SIMULATED_MODES = (Mode.STANDBY, Mode.DISABLED, Mode.POSITION, Mode.VELOCITY, Mode.CURRENT, Mode.TORQUE,
                   Mode.INDEXED_RELATIVE_POSITION)
"""The protocol's modes [S] Table 7 a servo here runs (torque on the MKII only)."""

POSITION_MODES = (Mode.POSITION, Mode.INDEXED_RELATIVE_POSITION)
"""Modes whose setpoint is a position the profiled loop moves to (absolute, or from the index)."""

DIRECT_MODES = (Mode.CURRENT, Mode.TORQUE)
"""Modes that set the device's torque directly, bypassing the tracking."""

NOT_SIMULATED = {
    0x0D: "jaw calibration",
    0x14: "position preset",
    0x15: "zero velocity",
    0x17: "kinematic position (base frame)",
    0x18: "kinematic velocity (base frame)",
    0x1A: "kinematic velocity (end-effector frame)",
    0x1C: "position velocity",
    0x1D: "position hold",
    0x26: "passive",
}
"""Modes [S] Table 7 names without a definition a servo could follow (or, the kinematic ones,
whole-arm modes that a server's IK runs through the joints' position and velocity modes)."""

JAW_OPENING_SPEED = 1.0
"""[rad/s] The fingers' opening speed limit [A]: not published; full stroke (0.5 rad) in about
0.6 s with :data:`JAW_OPENING_ACCELERATION`, within the case studies' 1.2 s grasp dwell."""

JAW_OPENING_ACCELERATION = 10.0
"""[rad/s^2] The fingers' acceleration limit [A]: full speed in 0.1 s."""

JAW_TORQUE_PER_AMP = p.JAW_GRIP_TORQUE / p.MOTOR_CURRENT_LIMIT
"""[N m/A] Finger torque per jaw-motor current, 1 N m/A [A]: the jaw motor is not in the sheets,
so its factory current limit (:data:`bravo_sim.arm.parameters.MOTOR_CURRENT_LIMIT`) is taken
to give the jaw servo's force limit (:data:`bravo_sim.arm.parameters.JAW_GRIP_TORQUE`)."""


def joint_torque_per_amp() -> tuple[float, ...]:
    """[N m/A] Joint torque per motor current, Kt N eta, q1..q6: the torque constant and the
    gear ratio of [K] Table 6 (:mod:`bravo_sim.arm.parameters`) and the gearbox efficiency the
    model's torque limits already carry [A]; so that the current limit gives the actuator's
    torque limit exactly, written as tau_max / I_max."""
    return tuple(limit / p.MOTOR_CURRENT_LIMIT for limit in p.torque_limits())


def jaw_opening(travel: float, arm: str = DEFAULT_ARM) -> float:
    """Finger opening [rad] at a push-rod travel [m]: opening = k travel, k from :data:`JAW_ROD_RATIO`.

    The protocol's jaw position (device 0x01, in mm [S]) is read as the push rod's travel, the
    prismatic axis A of Reach's URDFs, which drive the fingers through ``mimic`` by k [U, U2]
    [A: the protocol does not say what its jaw millimetres measure; the URDFs' axis A is the
    only linear coordinate of the jaws they give]. Closed is 0 in both.
    """
    return _jaw_gain(arm) * travel


def jaw_travel(opening: float, arm: str = DEFAULT_ARM) -> float:
    """Push-rod travel [m] at a finger opening [rad]: the inverse of :func:`jaw_opening`."""
    return opening / _jaw_gain(arm)


def _jaw_gain(arm: str) -> float:
    if arm not in JAW_ROD_RATIO:
        raise UnknownNameError("arm", str(arm), JAW_ROD_RATIO)
    return JAW_ROD_RATIO[arm]


def device_index(device_id: int) -> int:
    """The device index of a Reach device ID (0x07 -> 0, ..., 0x01 -> 6).

    Raises:
        UnknownNameError: Not one of :data:`DEVICE_IDS` (0xFF, all joints, is the caller's to expand).
    """
    if isinstance(device_id, bool) or not isinstance(device_id, numbers.Integral) or device_id not in DEVICE_IDS:
        raise UnknownNameError("device id", repr(device_id), (f"0x{d:02x}" for d in DEVICE_IDS))
    return DEVICE_IDS.index(int(device_id))


def describe(index: int) -> str:
    """``device 2 (0x05, bend elbow)``: how messages name a device."""
    return f"device {index} (0x{DEVICE_IDS[index]:02x}, {DEVICE_NAMES[index]})"


def _mode_list(modes) -> str:
    return ", ".join(f"{m.name.lower()} (0x{m.value:02x})" for m in modes)


def check_mode(mode: int, torque_mode: bool) -> Mode:
    """``mode`` as a :class:`Mode`, checked.

    Args:
        mode: A protocol MODE value.
        torque_mode: Whether the arm has the torque mode (the MKII; not the MKI [S]).

    Raises:
        UnknownNameError: Not a mode of the protocol (the message lists the valid ones).
        InvalidArgumentError: A mode the protocol names that is not simulated, or torque on the MKI.
    """
    valid = [m for m in SIMULATED_MODES if torque_mode or m != Mode.TORQUE]
    if isinstance(mode, bool) or not isinstance(mode, numbers.Integral):
        raise InvalidArgumentError(f"a servo mode is an integer, got {mode!r}; valid: {_mode_list(valid)}")
    mode = int(mode)
    if mode in NOT_SIMULATED:
        raise InvalidArgumentError(f"servo mode 0x{mode:02x} ({NOT_SIMULATED[mode]}) is not simulated; valid: {_mode_list(valid)}")
    if mode == Mode.TORQUE and not torque_mode:
        raise InvalidArgumentError(f"servo mode 0x30 (torque) is not available on the Bravo MKI (the 2020 arm); valid: {_mode_list(valid)}")
    if mode not in {m.value for m in valid}:
        raise UnknownNameError("servo mode", f"0x{mode:02x}", (f"{m.name.lower()} (0x{m.value:02x})" for m in valid))
    return Mode(mode)


LIMIT_KINDS = ("position", "velocity", "current")
"""The limits a device has, as the protocol's POSITION_LIMITS, VELOCITY_LIMITS and CURRENT_LIMITS [S]."""

Pair = tuple[float, float]


def indexed_target(origin: float, offset: float, reference: float, rotary: bool) -> float:
    """Where an INDEXED_POSITION demand puts a device: ``origin + offset`` [rad | m]. A rotary
    joint's offset is an angle, which [S] Table 11 wraps to [0, 2 pi) when read: of its turns
    (``+ 2 pi k``), the one nearest to ``reference`` (where the joint's reference is) [A], so
    that sending back what was read does not move the joint. The jaws' is a travel, not wrapped.
    """
    target = origin + offset
    if rotary:
        target += TURN * round((reference - target) / TURN)
    return target


TURN = 2.0 * math.pi
"""[rad] One turn: what an indexed angle is wrapped by."""


def read_only(array):
    """A view of ``array`` that cannot be written through (the servos' state, for their readers)."""
    view = array.view()
    view.flags.writeable = False
    return view


def finite(value, what: str) -> float:
    """``value`` as a float, checked finite.

    Raises:
        InvalidArgumentError: Not a real number, NaN or infinite (``what`` names it).
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise InvalidArgumentError(f"{what} must be a finite number, got {value!r}: refused")
    return float(value)


@dataclass(frozen=True)
class ServoLimits:
    """The factory limits of the seven devices, in index order, (min, max) each.

    Attributes:
        arm: The arm's name (``bravo_sim.names.ARM_NAMES``).
        position: [rad] for the joints, [m] of push-rod travel for the jaws.
        velocity: [rad/s], [m/s].
        current: Motor current [A].
        acceleration: The profiles' acceleration limit [rad/s^2], [m/s^2] (not a protocol limit).
        torque_per_amp: Joint torque (the jaws: finger torque) per motor current [N m/A].
        jaw_rad_per_m: Finger opening per push-rod travel [rad/m].
        torque_mode: Whether the arm has the torque mode (0x30).
    """

    arm: str
    position: tuple[Pair, ...]
    velocity: tuple[Pair, ...]
    current: tuple[Pair, ...]
    acceleration: tuple[float, ...]
    torque_per_amp: tuple[float, ...]
    jaw_rad_per_m: float
    torque_mode: bool

    @classmethod
    def for_arm(cls, arm: str = DEFAULT_ARM, acceleration: tuple[float, ...] | None = None) -> ServoLimits:
        """The factory limits of ``arm``.

        * position: the model's joint ranges (the arm record's, from the URDFs) and the jaws'
          opening range (:data:`bravo_sim.arm.parameters.JAW_RANGE`) as push-rod travel;
        * velocity: +-:data:`~bravo_sim.arm.parameters.MAX_JOINT_SPEED` (the datasheet's 1.57
          rad/s), the jaws +-:data:`JAW_OPENING_SPEED` as travel;
        * current: +-:data:`~bravo_sim.arm.parameters.MOTOR_CURRENT_LIMIT` (2 A [A]) for all;
        * acceleration: the planner's (:data:`~bravo_sim.arm.parameters.PLANNING_ACCELERATIONS`,
          MoveIt's), the jaws :data:`JAW_OPENING_ACCELERATION`, unless ``acceleration`` (7) is given.

        Raises:
            UnknownNameError: Unknown arm.
            InvalidArgumentError: ``acceleration`` not 7 finite numbers > 0.
        """
        record = arm_parameters(arm)
        k = _jaw_gain(record.name)
        if acceleration is None:
            acceleration = (*p.PLANNING_ACCELERATIONS, JAW_OPENING_ACCELERATION / k)
        acceleration = tuple(acceleration)
        if len(acceleration) != N_DEVICES or not all(_positive(a) for a in acceleration):
            raise InvalidArgumentError(f"acceleration must be {N_DEVICES} finite numbers > 0 [rad/s^2, m/s^2], got {acceleration!r}")
        speed, current = p.MAX_JOINT_SPEED, p.MOTOR_CURRENT_LIMIT
        return cls(
            arm=record.name,
            position=(*record.joint_ranges, (p.JAW_RANGE[0] / k, p.JAW_RANGE[1] / k)),
            velocity=(*((-speed, speed),) * 6, (-JAW_OPENING_SPEED / k, JAW_OPENING_SPEED / k)),
            current=((-current, current),) * N_DEVICES,
            acceleration=tuple(float(a) for a in acceleration),
            torque_per_amp=(*joint_torque_per_amp(), JAW_TORQUE_PER_AMP),
            jaw_rad_per_m=k,
            torque_mode=record.name != ARM_NAMES[0],
        )


    def check(self, kind: str, i: int, low, high) -> Pair:
        """Custom ``kind`` limits (min, max) of device ``i``, checked: within these, which they cannot
        override [S], and position min < max, velocity min < 0 < max (a move can always go both
        ways), current min <= 0 <= max.

        Raises:
            UnknownNameError: ``kind`` is not one of :data:`LIMIT_KINDS`.
            InvalidArgumentError: Not finite, out of order or beyond the factory's (the message says which rule).
        """
        if kind not in LIMIT_KINDS:
            raise UnknownNameError("kind of limit", str(kind), LIMIT_KINDS)
        row = LIMIT_KINDS.index(kind)
        lo = finite(low, f"the minimum {kind} limit of {describe(i)}")
        hi = finite(high, f"the maximum {kind} limit of {describe(i)}")
        f_lo, f_hi = (self.position, self.velocity, self.current)[row][i]
        ordered, rule = ((lo < hi, "min < max"), (lo < 0.0 < hi, "min < 0 < max"), (lo <= 0.0 <= hi, "min <= 0 <= max"))[row]
        if not (ordered and f_lo <= lo and hi <= f_hi):
            raise InvalidArgumentError(
                f"{kind} limits ({lo!r}, {hi!r}) of {describe(i)} refused: they must be {rule} within the factory limits [{f_lo:g}, {f_hi:g}]"
            )
        return lo, hi


def _positive(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, numbers.Real) and math.isfinite(value) and value > 0


@dataclass(frozen=True)
class JawServo:
    """The model's jaw actuator (a position servo on the finger opening).

    Attributes:
        kp: Its stiffness [N m/rad] (MuJoCo's ``position`` kp).
        opening: Its command range (closed, open) [rad].
    """

    kp: float
    opening: tuple[float, float]

    @classmethod
    def of(cls, model: mujoco.MjModel) -> JawServo:
        """Read from ``model``'s ``jaws`` actuator."""
        act = ArmIndex.of(model).jaw_actuator
        lo, hi = model.actuator_ctrlrange[act]
        return cls(kp=float(model.actuator_gainprm[act, 0]), opening=(float(lo), float(hi)))
