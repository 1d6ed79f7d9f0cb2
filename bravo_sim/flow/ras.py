"""The rotational flow of a circular RAS tank: the ``ras`` current field.

In cylindrical coordinates about the tank's axis (r from the axis, h above the floor), with
S the azimuthal speed at the wall at mid-depth, f the fish factor and models/README.md
section 10 deriving each assumption:

    u_theta = f S F(r) g(h)                          rotation (counter-clockwise from above)
    u_r     = -f beta S (r / R) p(h)                 the tea-cup inflow along the floor
    u_z     = f beta S (2 / R) P(h)                  the upwelling that conserves its mass

* F(r) = r / R: solid-body rotation, velocity "increasing nearly linearly with radial
  distance from the tank center" (Davidson & Summerfelt 2004); with a Rankine core of radius
  a: F = R r / a^2 inside a and R / r outside (a free vortex), F(R) = 1 either way.
* g(h) = ln(1 + h / z0) / ln(1 + delta / z0) below delta, 1 above: the rough-wall log law of
  the bottom boundary layer (zero at the floor), roughness length z0 = k_s / 30 (Nikuradse).
* p(h) = 4 (h / delta)(1 - h / delta) below delta, 0 above, P its integral from the floor
  (2 delta / 3 above the layer): the inflow peaks at beta S r / R mid-layer, and
  (1/r) d(r u_r)/dr + du_z/dz = 0 exactly.
* f: 1 without fish; 0.85 at low or medium density, 0.43 at high (Plew et al. 2015: the fish
  cut the mean velocity by 15 % and 57 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bravo_sim.errors import InvalidArgumentError, UnknownNameError
from bravo_sim.flow.field import Evaluator, TankGeometry, as_points
from bravo_sim.names import FISH_DENSITY_NAMES

FISH_FACTORS = {"none": 1.0, "low": 0.85, "medium": 0.85, "high": 0.43}
"""[-] Factor of the fish on the mean velocity by stocking density: Plew et al. (2015), a
15 m smolt tank with 268,000-318,000 salmon, mean velocity cut by 15 % at low and medium
density and by 57 % at high density."""

ROUGHNESS = 0.003
"""[m] Equivalent sand roughness k_s of the floor [A]: concrete, 0.3-3 mm new, the upper end
for a floor with biofilm and settled feed (Moody-chart values, e.g. White, Fluid Mechanics,
table 6.1)."""

LAYER_THICKNESS = 0.3
"""[m] Bottom boundary layer thickness delta [A]: a turbulent flat-plate layer,
delta = 0.37 x Re_x^(-1/5), grown over half a revolution at mid-radius (x = pi R / 2 = 6.3 m)
at 0.2 m/s in water (Re_x = 1.3e6): 0.14 m; over a full revolution at the wall (25 m) 0.4 m
(Schlichting, Boundary-Layer Theory, ch. 21); 0.3 m between them."""

INFLOW_FRACTION = 0.1
"""[-] Peak radial inflow over the local rotational speed beta [A]: the tea-cup secondary flow
carries settled solids to the centre drain; no measured share was found for smolt tanks, so
a tenth, stated and settable."""

RAS_OPTIONS = ("core_radius", "roughness", "layer_thickness", "inflow", "fish", "clockwise")
"""The options :class:`RasField` takes besides ``speed``."""


def _positive(name: str, value, unit: str, upper: float | None = None, zero_ok: bool = False) -> float:
    ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
    if ok:
        value = float(value)
        ok = math.isfinite(value) and (value >= 0 if zero_ok else value > 0) and (upper is None or value < upper)
    if not ok:
        bound = f" and < {upper:g}{unit}" if upper is not None else ""
        raise InvalidArgumentError(f"{name} must be a finite number {'>=' if zero_ok else '>'} 0{unit}{bound}, got {value!r}")
    return value


@dataclass(frozen=True)
class RasField(TankGeometry):
    """The rotational flow of the tank (see the module docstring for the equations).

    Attributes:
        speed: S, the azimuthal speed at the wall at mid-depth without fish [m/s], >= 0.
        core_radius: Rankine core radius a [m] (0 < a < R), or None: solid-body rotation.
        roughness: Floor roughness k_s [m].
        layer_thickness: Bottom boundary layer delta [m], below mid-depth.
        inflow: beta, the peak radial inflow over the rotational speed [-], 0 to 1.
        fish: Stocking density, one of :data:`bravo_sim.names.FISH_DENSITY_NAMES`.
        clockwise: Rotation seen from above; False (counter-clockwise) gives world +y past the
            arm, the uniform current's default direction.
    """

    speed: float
    core_radius: float | None = None
    roughness: float = ROUGHNESS
    layer_thickness: float = LAYER_THICKNESS
    inflow: float = INFLOW_FRACTION
    fish: str = "none"
    clockwise: bool = False
    kind = "ras"
    uniform = False

    def __post_init__(self):
        _positive("ras speed", self.speed, " m/s", zero_ok=True)
        if self.core_radius is not None:
            _positive("core radius", self.core_radius, " m", upper=self.radius)
        _positive("roughness", self.roughness, " m", upper=self.layer_thickness if math.isfinite(self.layer_thickness) else None)
        _positive("layer thickness", self.layer_thickness, " m", upper=self.depth / 2)
        _positive("inflow fraction", self.inflow, "", upper=1.0 + 1e-12, zero_ok=True)
        if self.fish not in FISH_DENSITY_NAMES:
            raise UnknownNameError("fish density", self.fish, FISH_DENSITY_NAMES)
        if not isinstance(self.clockwise, (bool, np.bool_)):
            raise InvalidArgumentError(f"clockwise must be True or False, got {self.clockwise!r}")

    @property
    def fish_factor(self) -> float:
        """f, the fish's factor on the mean velocity [-]."""
        return FISH_FACTORS[self.fish]

    def velocity(self, points, t: float = 0.0) -> np.ndarray:
        """The mean velocity (N, 3) [m/s] at world points (N, 3) [m] (steady: ``t`` unused).

        Raises:
            InvalidArgumentError: A point outside the water (beyond the wall, below the floor,
                above the surface), named with its radius and height.
        """
        p = as_points(points)
        r = np.hypot(p[:, 0] - self.centre[0], p[:, 1] - self.centre[1])
        h = p[:, 2] - self.floor_z
        outside = (r > self.radius * (1 + 1e-9)) | (h < -1e-9) | (h > self.depth * (1 + 1e-9))
        if np.any(outside):
            i = int(np.argmax(outside))
            raise InvalidArgumentError(
                f"point {p[i].tolist()} is outside the water (r = {r[i]:.3f} m from the axis, h = {h[i]:.3f} m above the floor); "
                f"the tank holds 0 <= r <= {self.radius:g} m, 0 <= h <= {self.depth:g} m"
            )
        out = np.empty_like(p)
        self.bind(p, out)()
        return out

    def bind(self, points: np.ndarray, out: np.ndarray) -> Evaluator:
        """The field at the rows of ``points`` (n, 3) [m], written into ``out`` (n, 3) [m/s],
        as a closure on preallocated buffers: a call allocates no array (every operation has
        its output). Heights are clipped to the water, so a point a hair below the floor gets
        the floor's zero."""
        n = len(points)
        s = self.fish_factor * self.speed * (-1.0 if self.clockwise else 1.0)
        radius, a, delta = self.radius, self.core_radius, self.layer_thickness
        z0 = self.roughness / 30.0  # Nikuradse: the roughness length of a fully rough wall
        log_scale = 1.0 / math.log1p(delta / z0)
        inflow = self.fish_factor * self.speed * self.inflow / radius  # u_r = -inflow r p(h)
        origin = np.array([self.centre[0], self.centre[1], self.floor_z])
        rel, horizontal = np.zeros((n, 3)), np.zeros((n, 2))
        h, g, eta, work, lam, r2 = (np.zeros(n) for _ in range(6))
        mask = np.zeros(n, bool)
        turn = np.array([[0.0, 1.0], [-1.0, 0.0]])  # (dx, dy) @ turn = (-dy, dx): the azimuthal direction times r
        planar, z, ux_uy, uz = rel[:, :2], rel[:, 2], out[:, :2], out[:, 2]
        core = None if a is None else s * radius / (a * a)
        tiny = (1e-9 * radius) ** 2
        np_ = np

        def evaluate() -> None:
            np_.subtract(points, origin, rel)  # (dx, dy, h)
            np_.maximum(z, 0.0, out=h)
            np_.minimum(h, delta, out=h)  # the layer's laws hold below delta; above it they are constant
            np_.multiply(h, 1.0 / z0, g)
            np_.log1p(g, g)  # g(h) ln(1 + delta / z0)
            # lam = u_theta / r, the angular velocity: no singularity on the axis
            if core is None:
                np_.multiply(g, s * log_scale / radius, lam)
            else:
                np_.multiply(planar, planar, horizontal)
                np_.add.reduce(horizontal, 1, out=r2)
                np_.less(r2, a * a, mask)
                np_.maximum(r2, tiny, out=r2)
                np_.divide(s * radius * log_scale, r2, lam)  # free vortex: S R / r^2
                np_.copyto(lam, core * log_scale, where=mask)  # the core: solid body
                np_.multiply(lam, g, lam)
            np_.multiply(h, 1.0 / delta, eta)
            np_.subtract(eta, 1.0, work)
            np_.multiply(work, eta, work)
            np_.multiply(work, 4.0 * inflow, work)  # u_r / r = -inflow p(h) = 4 inflow eta (eta - 1)
            np_.matmul(planar, turn, horizontal)
            np_.multiply(horizontal, lam[:, None], ux_uy)
            np_.multiply(planar, work[:, None], horizontal)
            np_.add(ux_uy, horizontal, ux_uy)
            # u_z = 2 inflow P(h), P = 4 delta eta^2 (1/2 - eta / 3) = (2 delta / 3) eta^2 (3 - 2 eta)
            np_.multiply(eta, -2.0 * 4.0 * delta * inflow / 3.0, work)
            np_.add(work, 4.0 * delta * inflow, work)
            np_.multiply(work, eta, work)
            np_.multiply(work, eta, uz)

        return evaluate

    def describe(self) -> dict:
        """The field's parameters, JSON-ready."""
        return {
            "kind": self.kind, "speed_m_s": self.speed, "core_radius_m": self.core_radius, "roughness_m": self.roughness,
            "layer_thickness_m": self.layer_thickness, "inflow": self.inflow, "fish": self.fish, "clockwise": bool(self.clockwise),
        }
