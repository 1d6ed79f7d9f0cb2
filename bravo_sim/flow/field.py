"""A current field: the water's mean velocity at any point of the tank, and the one call that
builds one by its kind (:func:`current_field`).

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
from pathlib import Path

import numpy as np

from bravo_sim import scene
from bravo_sim.errors import InvalidArgumentError, UnknownNameError
from bravo_sim.names import CURRENT_FIELD_NAMES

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


def current_field(kind: str, speed: float | None = None, **options):
    """The current field called ``kind``, from CLI-like arguments.

    Args:
        kind: One of :data:`bravo_sim.names.CURRENT_FIELD_NAMES`: ``"uniform"`` (options:
            ``direction``), ``"ras"`` (options: see :class:`bravo_sim.flow.ras.RasField`), or
            ``"grid"`` (options: ``path``, a CSV or NPZ file; see :mod:`bravo_sim.flow.grid`).
        speed: [m/s] ``uniform``: the current's speed (default 0); ``ras``: the azimuthal
            speed at the wall at mid-depth (required); ``grid``: not taken (the file's
            velocities are the field).
        **options: The kind's own options.

    Returns:
        A :class:`UniformField`, :class:`~bravo_sim.flow.ras.RasField` or
        :class:`~bravo_sim.flow.grid.GridField`.

    Raises:
        UnknownNameError: Unknown kind (the message lists them).
        InvalidArgumentError: An option the kind does not take (the message lists those it
            takes), or a bad value.
    """
    from bravo_sim.flow.grid import GridField
    from bravo_sim.flow.ras import RAS_OPTIONS, RasField

    if kind not in CURRENT_FIELD_NAMES:
        raise UnknownNameError("current field", kind, CURRENT_FIELD_NAMES)
    takes = {"uniform": ("direction",), "ras": RAS_OPTIONS, "grid": ("path",)}[kind]
    unknown = sorted(set(options) - set(takes))
    if unknown:
        raise InvalidArgumentError(f"the {kind} current field takes no option {', '.join(unknown)}; it takes: {', '.join(takes) or 'none'}")
    if kind == "uniform":
        return UniformField.of(0.0 if speed is None else speed, options.get("direction", (0.0, 1.0, 0.0)))
    if kind == "ras":
        if speed is None:
            raise InvalidArgumentError("the ras current field needs a speed: the azimuthal speed at the wall at mid-depth [m/s]")
        return RasField(speed=speed, **options)
    if speed is not None:
        raise InvalidArgumentError("the grid current field takes its velocities from its file: give no speed (CLI: no --current)")
    if "path" not in options:
        raise InvalidArgumentError("the grid current field needs path=, a CSV or NPZ file of points and velocities")
    return GridField.from_file(Path(options["path"]))
