"""The protocol's numbers and the simulation's: one device's reading is the model's (or the
servo's) value by a scale and an offset.

Three frames meet here, each in its own order:

* the protocol's: device order (``[device_id - 1]``: the jaws first, the base last), the real
  arm's units and conventions ([rad], the jaws' push rod [mm], [mA]; zeros and signs of Reach's
  URDFs) -- :mod:`bravo_sim.reach.devices`;
* the model's: [q1..q6] [rad] and the finger opening [rad];
* the servo bank's (:class:`bravo_sim.controllers.servo.ServoBank`): index order (joint1..joint6,
  then the jaws), SI ([rad], the push rod [m], [A]).

Device ``d`` (0-based) is servo index ``6 - d``. Positions: ``servo = a * reading + b``;
rates: ``servo = a * reading``; currents: ``servo [A] = c * reading [mA]``, where for a joint
``a`` is the URDF's sign (+-1) and ``b`` its offset, for the jaws ``a`` is 1e-3 m/mm and ``b``
0, and ``c = sign(a) * 1e-3`` (a current drives its device's positive direction); torques
[N m]: ``servo = sign(a) * reading``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bravo_sim.reach.devices import device_maps

DEVICES = 7
MILLI = 1e-3
"""[m/mm], [A/mA]."""


def servo_index(device: int) -> int:
    """The servo bank's index of device index ``device`` (0: the jaws .. 6: the base)."""
    return DEVICES - 1 - device


@dataclass(frozen=True)
class DeviceUnits:
    """Each device's scale and offset, in device order (7,) each.

    Attributes:
        model_scale, model_offset: model value = scale * reading + offset ([rad/rad] or the
            jaws' [rad/mm]; [rad]).
        servo_scale, servo_offset: servo value = scale * reading + offset ([rad/rad], the jaws'
            [m/mm]; [rad]).
        current_scale: servo current [A] = scale * reading [mA].
    """

    model_scale: np.ndarray
    model_offset: np.ndarray
    servo_scale: np.ndarray
    servo_offset: np.ndarray
    current_scale: np.ndarray

    @classmethod
    def for_arm(cls, arm: str) -> DeviceUnits:
        maps = device_maps(arm)
        model_scale = np.array([m.scale for m in maps])
        model_offset = np.array([m.offset for m in maps])
        servo_scale = np.array([MILLI if m.linear else m.scale for m in maps])
        servo_offset = np.array([0.0 if m.linear else m.offset for m in maps])
        return cls(model_scale, model_offset, servo_scale, servo_offset, np.sign(servo_scale) * MILLI)

    def to_servo(self, kind: str, device: int, value: float) -> float:
        """A setpoint of ``kind`` (``position``, ``velocity``, ``current``, ``torque``, or
        ``indexed_position``: a position from the index, so scaled and not offset) in the servo's units."""
        if kind == "position":
            return float(self.servo_scale[device] * value + self.servo_offset[device])
        if kind in ("velocity", "indexed_position"):
            return float(self.servo_scale[device] * value)
        if kind == "torque":  # [N m], the device's sense
            return float(np.sign(self.servo_scale[device]) * value)
        return float(self.current_scale[device] * value)

    def limits_to_servo(self, kind: str, device: int, high: float, low: float) -> tuple[float, float]:
        """The protocol's [max, min] limits of ``kind`` -> the servo's (min, max)."""
        a, b = self.to_servo(kind, device, high), self.to_servo(kind, device, low)
        return min(a, b), max(a, b)

    def limits_from_servo(self, custom: np.ndarray, out: np.ndarray) -> None:
        """The servo's limits (3, 7, 2): (min, max) of position, velocity, current in index order
        -> the protocol's (7, 6) in device order: [max, min] of each, into ``out``."""
        for d in range(DEVICES):
            i = servo_index(d)
            for row, (scale, offset) in enumerate(((self.servo_scale[d], self.servo_offset[d]), (self.servo_scale[d], 0.0),
                                                   (self.current_scale[d], 0.0))):
                ends = (custom[row, i] - offset) / scale
                out[d, 2 * row] = ends.max()
                out[d, 2 * row + 1] = ends.min()
