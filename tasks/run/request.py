"""One run asked for, every parameter explicit: what ``bravo-sim run``'s flags and a sweep's
grid both become, with the scenario's defaults filled in one place.

Light (no numpy, no MuJoCo): the command line and the sweep's grid build and check requests
before anything heavy is imported; :meth:`RunRequest.config` imports the runner's side.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING

from bravo_sim.limits import TURBULENCE_TIME
from bravo_sim.names import DEFAULT_ARM, DEFAULT_CURRENT_FIELD, DEFAULT_DRAG_MODEL
from bravo_sim.controllers.catalog import NOMINAL_DRAG_FACTOR
from bravo_sim.tasks.scenarios.catalog import SCENARIOS

if TYPE_CHECKING:
    from bravo_sim.tasks.run.config import RunConfig

DEFAULT_DIRECTION = (0.0, 1.0, 0.0)
"""The tank's flow past the arm (world +y)."""

DEFAULT_CONTROLLER = "idc"

ADDED_LATER = {"fish": None, "patch": None, "drag_model": DEFAULT_DRAG_MODEL, "arm": DEFAULT_ARM,
               "current_field": DEFAULT_CURRENT_FIELD, "field_file": None}
"""Fields added after the first sweeps, with the defaults that leave a run id as it was."""

NOT_PARAMETERS = ("random_geometry",)
"""Fields that say how a run was chosen, not what it is: outside its id and its parameters
(so also outside its log)."""


@dataclass(frozen=True)
class RunRequest:
    """One run, every parameter explicit.

    Attributes:
        scenario: A scenario name (:data:`bravo_sim.tasks.scenarios.catalog.SCENARIOS`).
        water: Water effects on.
        current: Mean current speed [m/s].
        current_direction: World-frame direction (3,), as given (normalised when run).
        controller: ``idc`` or ``robust``.
        controller_model: ``exact``, ``nominal`` or ``dry``.
        drag_factor: The nominal model's drag factor [-], None for the other models.
        turbulence: Intensity [-].
        turbulence_time: Correlation time [s].
        encoder_noise: [rad].
        encoder_resolution: [rad].
        seed: >= 0.
        drag_model: ``ellipsoid`` or ``strip``.
        fish: fish_pickup's fish pose (x [m], y [m], yaw [rad]); None: the default.
        patch: tank_cleaning's patch (angle [rad], height [m], radius [m], 0: the largest
            that fits); None: the default.
        arm: One of :data:`bravo_sim.names.ARM_NAMES`.
        current_field: One of :data:`bravo_sim.names.CURRENT_FIELD_NAMES` (``ras``: the
            current speed is its wall speed at mid-depth; ``grid``: from ``field_file``).
        field_file: The grid field's file, None for the other kinds.
        random_geometry: The fish or patch was drawn from the seed; the same pose given
            explicitly is the same run, so this is not compared.
    """

    scenario: str
    water: bool
    current: float
    current_direction: tuple[float, float, float]
    controller: str
    controller_model: str
    drag_factor: float | None
    turbulence: float
    turbulence_time: float
    encoder_noise: float
    encoder_resolution: float
    seed: int
    drag_model: str = DEFAULT_DRAG_MODEL
    fish: tuple[float, float, float] | None = None
    patch: tuple[float, float, float] | None = None
    arm: str = DEFAULT_ARM
    current_field: str = DEFAULT_CURRENT_FIELD
    field_file: str | None = None
    random_geometry: bool = field(default=False, compare=False)

    @classmethod
    def resolve(
        cls,
        scenario: str,
        *,
        water: bool | None = None,
        current: float | None = None,
        current_direction: tuple[float, float, float] | None = None,
        controller: str | None = None,
        controller_model: str | None = None,
        drag_factor: float | None = None,
        turbulence: float | None = None,
        turbulence_time: float | None = None,
        encoder_noise: float | None = None,
        encoder_resolution: float | None = None,
        seed: int | None = None,
        drag_model: str | None = None,
        fish: tuple[float, float, float] | None = None,
        patch: tuple[float, float, float] | None = None,
        arm: str | None = None,
        current_field: str | None = None,
        field_file: str | None = None,
        random_geometry: bool = False,
    ) -> RunRequest:
        """A request with the scenario's defaults for what is not given (None).

        The one place the defaults are filled: the current speed and the controller model of
        the scenario (:class:`~bravo_sim.tasks.scenarios.catalog.ScenarioSettings`), the
        tank's flow direction, the nominal drag factor (nominal model only), the turbulence
        time, the default arm, drag model and current field (a grid field's speed is 0: its
        file holds the velocities). Without water there is no current, direction
        or turbulence; a fish applies to fish_pickup only, a patch to tank_cleaning only.
        Values are taken as given: the callers check them first (the CLI's flags, the grid).
        """
        settings = SCENARIOS[scenario]
        water = True if water is None else water
        model = controller_model or settings.controller_model
        speed = settings.current_speed if current is None else current
        direction = current_direction or DEFAULT_DIRECTION
        turbulence = turbulence or 0.0
        kind = current_field or DEFAULT_CURRENT_FIELD
        if kind == "grid" and current is None:
            speed = 0.0  # the file's velocities are the field
        if not water:
            speed, direction, turbulence = 0.0, DEFAULT_DIRECTION, 0.0
        if model == "nominal":
            drag_factor = NOMINAL_DRAG_FACTOR if drag_factor is None else drag_factor
        else:
            drag_factor = None
        return cls(
            scenario=scenario,
            water=water,
            current=float(speed),
            current_direction=tuple(float(v) for v in direction),
            controller=controller or DEFAULT_CONTROLLER,
            controller_model=model,
            drag_factor=drag_factor,
            turbulence=float(turbulence),
            turbulence_time=TURBULENCE_TIME if turbulence_time is None else turbulence_time,
            encoder_noise=encoder_noise or 0.0,
            encoder_resolution=encoder_resolution or 0.0,
            seed=0 if seed is None else seed,
            drag_model=drag_model or DEFAULT_DRAG_MODEL,
            fish=fish if scenario == "fish_pickup" else None,
            patch=patch if scenario == "tank_cleaning" else None,
            arm=arm or DEFAULT_ARM,
            current_field=kind,
            field_file=None if field_file is None else str(field_file),
            random_geometry=random_geometry,
        )

    def config(self) -> RunConfig:
        """The runner's :class:`~bravo_sim.tasks.run.config.RunConfig`: the current as a
        world velocity, the scenario's joint ranges and contacts.

        Raises:
            InvalidArgumentError: A value the runner refuses.
        """
        import bravo_sim
        from bravo_sim.tasks.run.config import RunConfig

        settings = SCENARIOS[self.scenario]
        current = bravo_sim.current_velocity(self.current, self.current_direction) if self.water else (0.0, 0.0, 0.0)
        return RunConfig(
            water=self.water,
            current=tuple(float(v) for v in current),
            controller=self.controller,
            controller_model=self.controller_model,
            **({"drag_factor": self.drag_factor} if self.drag_factor is not None else {}),
            joint_limits=settings.joint_limits,
            contacts=settings.contacts,
            seed=self.seed,
            turbulence=self.turbulence,
            turbulence_time=self.turbulence_time,
            encoder_noise=self.encoder_noise,
            encoder_resolution=self.encoder_resolution,
            drag_model=self.drag_model,
            arm=self.arm,
            current_field=self.current_field,
            field_file=self.field_file,
        )

    @property
    def run_id(self) -> str:
        """Stable id: the first 16 hex digits of the SHA-256 of the parameters' canonical JSON
        (parameters added later are left out at their defaults, so older ids still hold)."""
        params = {k: v for k, v in self.fields().items() if ADDED_LATER.get(k, object()) != v}
        text = json.dumps(params, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def plan_key(self) -> tuple:
        """What the plan depends on: the scenario, its planning model (water or not), the fish,
        the patch and the arm (runs plan with the planner's seed 0: a run's seed varies its
        randomness only)."""
        return (self.scenario, self.water, self.fish, self.patch, self.arm)

    @property
    def heading_deg(self) -> float:
        """Direction of the current in the horizontal plane [deg], atan2(y, x)."""
        x, y, _ = self.current_direction
        return round(math.degrees(math.atan2(y, x)), 6) if (x or y) else float("nan")

    def fields(self) -> dict:
        """The run's parameters as given (what its id hashes)."""
        return {k: v for k, v in asdict(self).items() if k not in NOT_PARAMETERS}

    def parameters(self) -> dict:
        """Flat, CSV-ready parameters."""
        out = self.fields()
        out["current_direction"] = " ".join(f"{v:g}" for v in self.current_direction)
        for key in ("fish", "patch"):
            out[key] = None if out[key] is None else " ".join(f"{v:g}" for v in out[key])
        return out
