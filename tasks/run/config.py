"""What one run is: the plant, the controller, the randomness (:class:`RunConfig`), and how
to watch it live (:class:`LiveOptions`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bravo_sim import InvalidArgumentError, UnknownNameError
from bravo_sim.sensors import EncoderModel
from bravo_sim.limits import TURBULENCE_TIME
from bravo_sim.controllers.catalog import CONTROLLER_MODELS, CONTROLLERS, NOMINAL_DRAG_FACTOR
from bravo_sim.names import ARM_NAMES, CURRENT_FIELD_NAMES, DEFAULT_ARM, DEFAULT_CURRENT_FIELD, DEFAULT_DRAG_MODEL, DRAG_MODEL_NAMES


def _flag(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidArgumentError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def _number(name: str, value, minimum: float = 0.0, strict: bool = False, unit: str = "") -> float:
    ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, (bool, np.bool_))
    if ok:
        value = float(value)
        ok = math.isfinite(value) and (value > minimum if strict else value >= minimum)
    if not ok:
        raise InvalidArgumentError(f"{name} must be a finite number {'>' if strict else '>='} {minimum:g}{unit}, got {value!r}")
    return value


@dataclass(frozen=True)
class RunConfig:
    """The plant, controller and randomness of one run.

    Attributes:
        water: Water effects on.
        current: Mean water velocity [m/s], world frame.
        controller: One of :data:`bravo_sim.controllers.catalog.CONTROLLERS`.
        controller_model: One of :data:`bravo_sim.controllers.catalog.CONTROLLER_MODELS`.
        drag_factor: The nominal model's drag error factor [-] (only with ``"nominal"``).
        joint_limits: Plant joint ranges on.
        contacts: Plant contacts on.
        seed: Seed of every random element (turbulence, encoder noise), >= 0; the same
            seed gives the same run bit for bit.
        turbulence: Turbulence intensity I [-]: each axis of the current fluctuates with
            standard deviation I |current| (Gauss-Markov, see :mod:`bravo_sim.water.turbulence`);
            0 is a steady current. No controller model knows the fluctuation.
        turbulence_time: Its correlation time [s].
        encoder_noise: Standard deviation of the joint-angle readings [rad].
        encoder_resolution: Their quantization step [rad] (0: none); see
            :mod:`bravo_sim.sensors`.
        drag_model: ``ellipsoid`` or ``strip`` (:data:`bravo_sim.DRAG_MODELS`), the plant's
            and the controller model's.
        arm: One of :data:`bravo_sim.names.ARM_NAMES` (``bravo_sim.ARMS``), the plant's
            and the controller model's.
        current_field: One of :data:`bravo_sim.names.CURRENT_FIELD_NAMES`: ``uniform`` (the
            current above, MuJoCo's wind alone), ``ras`` (the tank's rotational flow with
            |current| as the wall speed at mid-depth, rotating so that it passes the arm
            along +y, or -y if the current's y is negative) or ``grid`` (from
            ``field_file``; the current must be zero).
        field_file: The grid field's CSV or NPZ file (``grid`` only).
    """

    water: bool = True
    current: tuple[float, float, float] = (0.0, 0.0, 0.0)
    controller: str = "idc"
    controller_model: str = "exact"
    drag_factor: float = NOMINAL_DRAG_FACTOR
    joint_limits: bool = True
    contacts: bool = True
    seed: int = 0
    turbulence: float = 0.0
    turbulence_time: float = TURBULENCE_TIME
    encoder_noise: float = 0.0
    encoder_resolution: float = 0.0
    drag_model: str = DEFAULT_DRAG_MODEL
    arm: str = DEFAULT_ARM
    current_field: str = DEFAULT_CURRENT_FIELD
    field_file: str | None = None

    def __post_init__(self):
        for name in ("water", "joint_limits", "contacts"):
            _flag(name, getattr(self, name))
        if self.controller not in CONTROLLERS:
            raise UnknownNameError("controller", self.controller, CONTROLLERS)
        if self.controller_model not in CONTROLLER_MODELS:
            raise UnknownNameError("controller model", self.controller_model, CONTROLLER_MODELS)
        _number("drag factor", self.drag_factor, strict=True)
        if self.controller_model != "nominal" and self.drag_factor != NOMINAL_DRAG_FACTOR:
            raise InvalidArgumentError(
                f"drag factor applies to the nominal controller model only, not {self.controller_model!r}: "
                "use controller_model='nominal' (CLI: --controller-model nominal)"
            )
        try:
            current = np.asarray(self.current, dtype=float)
        except (TypeError, ValueError):
            current = None
        if current is None or current.shape != (3,) or not np.all(np.isfinite(current)):
            raise InvalidArgumentError(f"current must be 3 finite numbers [m/s], got {self.current!r}")
        if not self.water and np.any(current != 0):
            raise InvalidArgumentError("a current needs water: water=True or current=(0, 0, 0)")
        if not isinstance(self.seed, (int, np.integer)) or isinstance(self.seed, bool) or self.seed < 0:
            raise InvalidArgumentError(f"seed must be an integer >= 0, got {self.seed!r}")
        _number("turbulence intensity", self.turbulence)
        _number("turbulence time", self.turbulence_time, strict=True, unit=" s")
        EncoderModel(self.encoder_noise, self.encoder_resolution)
        if self.drag_model not in DRAG_MODEL_NAMES:
            raise UnknownNameError("drag model", self.drag_model, DRAG_MODEL_NAMES)
        if self.arm not in ARM_NAMES:
            raise UnknownNameError("arm", self.arm, ARM_NAMES)
        if self.current_field not in CURRENT_FIELD_NAMES:
            raise UnknownNameError("current field", self.current_field, CURRENT_FIELD_NAMES)
        if (self.current_field == "grid") != (self.field_file is not None):
            raise InvalidArgumentError("a grid current field needs its file, and only a grid field takes one "
                                       "(CLI: --current-field grid --field-file PATH)")
        if self.current_field != "uniform" and not self.water:
            raise InvalidArgumentError(f"a {self.current_field} current field needs water: drop --no-water or the field")
        if self.current_field == "grid" and np.any(current != 0):
            raise InvalidArgumentError("the grid current field takes its velocities from its file: no current (CLI: no --current)")

    def field(self):
        """The current field, or None for the uniform current (which takes today's path: the wind alone)."""
        if self.current_field == "uniform":
            return None
        import bravo_sim

        if self.current_field == "grid":
            return bravo_sim.current_field("grid", path=self.field_file)
        current = np.asarray(self.current, dtype=float)
        return bravo_sim.current_field("ras", speed=float(np.linalg.norm(current)), clockwise=bool(current[1] < 0))

    @property
    def encoder(self) -> EncoderModel:
        """The joint encoders."""
        return EncoderModel(self.encoder_noise, self.encoder_resolution)


@dataclass(frozen=True)
class LiveOptions:
    """Stream the run to Foxglove while it runs (see :mod:`bravo_sim.recording.live`).

    Attributes:
        port: TCP port on 127.0.0.1; 0 picks a free one.
        speed: Pace, simulated seconds per wall second; ``math.inf``: unpaced.
        announce: Called with the WebSocket URL once the server listens.
    """

    port: int = 8765
    speed: float = 1.0
    announce: Callable[[str], None] | None = None
