"""A measured or computed current field from a file: the ``grid`` kind.

Users plug in their own ADV/PIV measurements or CFD results as points and velocities in the
world frame (DH frame 0 of the arm, z up; :mod:`bravo_sim.scene` places the tank in it):

* CSV: a header naming the columns ``x, y, z, u, v, w`` (any order; [m] and [m/s]), one point
  a row;
* NPZ: arrays ``points`` (N, 3) [m] and ``velocities`` (N, 3) [m/s].

The field is scipy's piecewise-linear interpolation on the Delaunay triangulation of the
points (``LinearNDInterpolator``): exact at the points, continuous, defined inside their
convex hull only. ``velocity`` refuses points outside it; the forcing, which must not stop a
run, gives such a point the nearest data point's velocity and counts it.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bravo_sim.errors import InvalidArgumentError
from bravo_sim.flow.field import Evaluator, TankGeometry, as_points

COLUMNS = ("x", "y", "z", "u", "v", "w")
"""The CSV columns: the point [m], then the velocity [m/s]."""

MIN_POINTS = 4
"""A 3-D triangulation needs four points not in one plane."""


def _read_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    with path.open(newline="") as handle:
        reader = csv.reader(handle)
        header = [name.strip().lower() for name in next(reader, [])]
        missing = [c for c in COLUMNS if c not in header]
        if missing:
            raise InvalidArgumentError(f"grid file {path}: the header must name the columns {', '.join(COLUMNS)}; missing {', '.join(missing)}")
        columns = [header.index(c) for c in COLUMNS]
        rows = []
        for line, row in enumerate(reader, start=2):
            if not row or all(not cell.strip() for cell in row):
                continue
            try:
                rows.append([float(row[c]) for c in columns])
            except (ValueError, IndexError):
                raise InvalidArgumentError(f"grid file {path}, line {line}: expected numbers in columns {', '.join(COLUMNS)}, got {row!r}") from None
    data = np.array(rows, dtype=float).reshape(-1, 6)
    return data[:, :3], data[:, 3:]


def _read_npz(path: Path) -> tuple[np.ndarray, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as archive:
            if "points" not in archive or "velocities" not in archive:
                raise InvalidArgumentError(f"grid file {path}: an NPZ needs arrays 'points' and 'velocities'; it has {', '.join(archive.files) or 'none'}")
            return np.asarray(archive["points"], float), np.asarray(archive["velocities"], float)
    except (ValueError, OSError) as exc:
        raise InvalidArgumentError(f"grid file {path} is not a readable NPZ archive ({exc})") from None


@dataclass(frozen=True)
class GridField(TankGeometry):
    """Velocities given at scattered points, interpolated linearly.

    Attributes:
        points: (N, 3) [m], world frame.
        velocities: (N, 3) [m/s].
        source: The file they came from ("" if given directly).
    """

    points: np.ndarray
    velocities: np.ndarray
    source: str = ""
    _interpolators: tuple = field(init=False, repr=False, compare=False)
    kind = "grid"
    uniform = False

    def __post_init__(self):
        from scipy.interpolate import LinearNDInterpolator, NearestNDInterpolator
        from scipy.spatial import QhullError

        where = f"grid file {self.source}" if self.source else "grid field"
        p, v = np.asarray(self.points, float), np.asarray(self.velocities, float)
        if p.ndim != 2 or p.shape[1:] != (3,) or v.shape != p.shape:
            raise InvalidArgumentError(f"{where}: points and velocities must both be (N, 3), got {p.shape} and {v.shape}")
        if len(p) < MIN_POINTS:
            raise InvalidArgumentError(f"{where}: needs at least {MIN_POINTS} points not in one plane, got {len(p)}")
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(v))):
            raise InvalidArgumentError(f"{where}: every coordinate and velocity must be finite")
        try:
            linear = LinearNDInterpolator(p, v)
        except QhullError:
            raise InvalidArgumentError(f"{where}: the points span no volume (all in one plane or line); give a 3-D set") from None
        object.__setattr__(self, "points", p)
        object.__setattr__(self, "velocities", v)
        object.__setattr__(self, "_interpolators", (linear, NearestNDInterpolator(p, v)))

    @classmethod
    def from_file(cls, path: Path) -> GridField:
        """Read a CSV or NPZ file (see the module docstring).

        Raises:
            InvalidArgumentError: Missing or unreadable file, another extension, missing
                columns or arrays, a non-number, fewer than four points or a flat set.
        """
        path = Path(path)
        if not path.is_file():
            raise InvalidArgumentError(f"grid file {path} does not exist")
        suffix = path.suffix.lower()
        if suffix not in (".csv", ".npz"):
            raise InvalidArgumentError(f"grid file {path}: unknown format {suffix or '(none)'}; valid: .csv, .npz")
        points, velocities = (_read_csv if suffix == ".csv" else _read_npz)(path)
        return cls(points, velocities, str(path))

    def velocity(self, points, t: float = 0.0) -> np.ndarray:
        """The interpolated velocity (N, 3) [m/s] at world points (N, 3) [m] (steady).

        Raises:
            InvalidArgumentError: A point outside the data's convex hull (named, with the
                data's bounding box).
        """
        p = as_points(points)
        out = self._interpolators[0](p)
        outside = np.isnan(out[:, 0])
        if np.any(outside):
            i = int(np.argmax(outside))
            low, high = self.points.min(axis=0), self.points.max(axis=0)
            raise InvalidArgumentError(
                f"point {p[i].tolist()} is outside the grid field's data (their convex hull, within x {low[0]:g}..{high[0]:g}, "
                f"y {low[1]:g}..{high[1]:g}, z {low[2]:g}..{high[2]:g} m{', ' + self.source if self.source else ''})"
            )
        return out

    def bind(self, points: np.ndarray, out: np.ndarray) -> Evaluator:
        """The field at ``points`` into ``out``, a point outside the hull taking the nearest
        data point's velocity (counted in the closure's ``outside`` attribute). scipy's
        interpolators allocate their results: the one field whose tick allocates."""
        linear, nearest = self._interpolators
        isnan, copyto = np.isnan, np.copyto

        def evaluate() -> None:
            copyto(out, linear(points))
            missing = isnan(out[:, 0])
            if missing.any():
                evaluate.outside += int(missing.sum())
                copyto(out, nearest(points), where=missing[:, None])

        evaluate.outside = 0
        return evaluate

    def describe(self) -> dict:
        """The field's parameters, JSON-ready."""
        return {"kind": self.kind, "source": self.source, "points": len(self.points)}
