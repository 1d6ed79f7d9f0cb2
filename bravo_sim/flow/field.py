"""A current field: the water's mean velocity at any point of the tank (built by its kind with
:func:`bravo_sim.flow.factory.current_field`), and the uniform one.

Every field is a frozen value that exposes the tank geometry it assumes (``centre``,
``radius``, ``floor_z``, ``depth``: the layout of :mod:`bravo_sim.scene`) and answers
``velocity(points, t)`` for (N, 3) world points [m] with (N, 3) velocities [m/s]. The fields
are steady (``t`` is accepted for time-varying ones); turbulence is added by the forcing
(:mod:`bravo_sim.flow.forcing`), scaled by the local speed. ``bind(points, out)`` gives the
same mean velocity as a closure on preallocated buffers, what the forcing calls every
control tick.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from bravo_sim import scene
from bravo_sim.errors import InvalidArgumentError

Evaluator = Callable[[], None]
"""``evaluate()``: the mean velocity [m/s] at the rows of the points buffer it was bound to
(n, 3) [m], written into its output buffer (n, 3)."""

REFERENCE_POINT = (0.0, 0.0, 0.0)
"""[m] Where the forcing takes MuJoCo's global ``wind`` from: DH frame 0, the arm's base. Every
link is within the arm's 0.9 m reach of it, so the wind carries most of the flow and the
per-tick correction only its variation over the arm."""


class TankGeometry:
    """The tank a field assumes, read from :mod:`bravo_sim.scene` (never mirrored)."""

    @property
    def centre(self) -> tuple[float, float]:
        """World (x, y) of the tank's axis [m]."""
        return scene.TANK_CENTRE

    @property
    def radius(self) -> float:
        """Inner radius of the tank wall [m]."""
        return scene.TANK_RADIUS

    @property
    def floor_z(self) -> float:
        """World z of the floor [m]."""
        return scene.FLOOR_Z

    @property
    def depth(self) -> float:
        """Water depth [m]; the surface is at ``floor_z + depth``."""
        return scene.WATER_DEPTH

    def reference_wind(self) -> np.ndarray:
        """The field's mean flow at :data:`REFERENCE_POINT` [m/s] (3,): the wind it gives MuJoCo."""
        return np.asarray(self.velocity(np.array([REFERENCE_POINT]))[0], dtype=float)


def as_points(points) -> np.ndarray:
    """``points`` as a float (N, 3) array of finite world coordinates [m].

    Raises:
        InvalidArgumentError: Another shape, or a non-finite coordinate.
    """
    try:
        p = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError(f"points must be an (N, 3) array of numbers [m], got {points!r}") from exc
    if p.ndim == 1 and p.shape == (3,):
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != 3 or not np.all(np.isfinite(p)):
        raise InvalidArgumentError(f"points must be an (N, 3) array of finite numbers [m], got shape {p.shape}")
    return p


@dataclass(frozen=True)
class UniformField(TankGeometry):
    """Today's current: one velocity everywhere (MuJoCo's ``wind``; the forcing is not needed).

    Attributes:
        vector: The water's velocity [m/s] (3,), world frame.
    """

    vector: tuple[float, float, float] = (0.0, 0.0, 0.0)
    kind = "uniform"
    uniform = True

    @classmethod
    def of(cls, speed: float = 0.0, direction: Sequence[float] = (0.0, 1.0, 0.0)) -> UniformField:
        """A speed [m/s] along a direction (normalised): :func:`bravo_sim.current_velocity`'s rules."""
        from bravo_sim.model import current_velocity  # the one place a speed and direction become a vector

        return cls(tuple(float(v) for v in current_velocity(speed, direction)))

    def velocity(self, points, t: float = 0.0) -> np.ndarray:
        """``vector`` at each of ``points`` (N, 3) [m]: (N, 3) [m/s]."""
        return np.tile(np.asarray(self.vector, float), (len(as_points(points)), 1))

    def bind(self, points: np.ndarray, out: np.ndarray) -> Evaluator:
        """See :data:`Evaluator`."""
        vector = np.asarray(self.vector, float)

        def evaluate() -> None:
            out[:] = vector

        return evaluate

    def describe(self) -> dict:
        """The field's parameters, JSON-ready."""
        return {"kind": self.kind, "velocity_m_s": list(self.vector)}
