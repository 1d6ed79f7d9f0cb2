"""What a sweep runs: a grid (the product of lists, from flags or a TOML file) plus explicit
runs, expanded into :class:`RunRequest` values with stable ids.

A TOML grid names any of :data:`GRID_KEYS` at the top level, each a value or a list, and
may add explicit runs (any keys; the rest take the defaults)::

    scenario = ["fish_pickup", "tank_cleaning"]
    current = [0.0, 0.25, 0.4, 1.0]                      # [m/s]
    current_direction = [[0, 1, 0], [1, 0, 0], [0, -1, 0], [-1, 0, 0]]
    controller_model = ["exact", "nominal", "dry"]
    seed = [0, 1, 2]
    fish = [[0.42, 0.0, 1.5708], [0.35, 0.2, 0.3]]       # fish_pickup: x [m], y [m], yaw [rad]
    patch = [[0.0, 0.0, 0.2]]                            # tank_cleaning: angle [rad], height [m], radius [m] (0: largest)
    current_field = ["uniform", "ras"]                   # ras: the tank's flow, current = its wall speed

    [[runs]]
    scenario = "thesis_pickup"
    controller = "robust"

Combinations that do not apply collapse into one run (a drag factor without the nominal
model; a current, direction or turbulence without water; a direction or turbulence at
zero current, which keep the grid's first; a field file but for the grid field, and a
current with it; seeds when nothing draws from them: no
turbulence in a current, no encoder noise, no random fish or patch), so the grid holds no
duplicates. A run that is left keeps its id.
"""

from __future__ import annotations

import itertools
import math
import os
import reprlib
import stat
import tomllib
from dataclasses import replace
from pathlib import Path

from bravo_sim import limits
from bravo_sim.errors import InvalidArgumentError, UnknownNameError
from bravo_sim.controllers.catalog import CONTROLLER_MODELS, CONTROLLERS
from bravo_sim.names import ARM_NAMES, CURRENT_FIELD_NAMES, DRAG_MODEL_NAMES
from bravo_sim.tasks.run.request import DEFAULT_DIRECTION, RunRequest
from bravo_sim.tasks.scenarios.catalog import SCENARIOS

GRID_KEYS = (
    "scenario", "water", "current", "current_direction", "controller", "controller_model", "drag_factor",
    "turbulence", "turbulence_time", "encoder_noise", "encoder_resolution", "seed", "drag_model", "fish", "patch", "arm",
    "current_field", "field_file",
)
"""Keys a grid may vary; ``runs`` adds explicit runs."""

MAX_GRID_BYTES = 1 << 20
"""Largest grid file read (1 MiB: some ten thousand explicit runs)."""

MAX_RUNS = 100_000
"""Most combinations a grid may expand to unless the caller allows more (``--max-runs``):
counted before expanding, so a grid of millions is refused at once rather than after
minutes (100 000 runs are some days of one core)."""

_SHOWN = reprlib.Repr()
_SHOWN.maxstring, _SHOWN.maxother, _SHOWN.maxlist, _SHOWN.maxlevel = 40, 40, 6, 3


def _shown(value) -> str:
    """A value as messages show it: short, whatever its size or nesting."""
    return _SHOWN.repr(value)


class GridError(InvalidArgumentError):
    """A grid that cannot be expanded (bad TOML, unknown key, bad value, no runs)."""


def _as_list(key: str, value) -> list:
    values = value if isinstance(value, list) else [value]
    if not values:
        raise GridError(f"grid key {key!r} has an empty list: give at least one value")
    return values


def _number(key: str, value, minimum: float = 0.0, strict: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise GridError(f"{key} must be finite numbers, got {_shown(value)}")
    if value < minimum or (strict and value == minimum):
        raise GridError(f"{key} must be {'>' if strict else '>='} {minimum:g}, got {_shown(value)}")
    return float(value)


def _choice(key: str, value, valid) -> str:
    if value not in valid:
        raise UnknownNameError(key.replace("_", " "), value if isinstance(value, str) and len(value) <= 40 else _shown(value), valid)
    return value


def _direction(value) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise GridError(f"current_direction must be 3 numbers (or a list of such), got {_shown(value)}")
    d = tuple(_number("current_direction", v, minimum=-math.inf) for v in value)
    if not any(d):
        raise GridError(f"current_direction must be a non-zero vector, got {_shown(list(value))}")
    return d


RANDOM = "random"
"""A ``fish`` or ``patch`` value: drawn from each run's seed within the reachable region, as
``bravo-sim run --random-fish`` / ``--random-patch`` draw it (the same seed, the same pose)."""


_PLANNER = []


def _drawing_planner():
    """One planner for every random draw of an expansion (building one takes ~0.1 s)."""
    if not _PLANNER:
        from bravo_sim.tasks.scenarios.plans import Planner

        _PLANNER.append(Planner())
    return _PLANNER[0]


def _triples(key: str, raw) -> list:
    items = raw if isinstance(raw, list) and raw and isinstance(raw[0], (list, tuple, str)) else [raw]
    out = []
    for value in items:
        if value == RANDOM:
            out.append(RANDOM)
            continue
        if not isinstance(value, (list, tuple)) or len(value) != 3:
            what = "x [m], y [m], yaw [rad]" if key == "fish" else "angle [rad], height [m], radius [m] (0: the largest)"
            raise GridError(f"{key} must be 3 numbers ({what}), \"random\", or a list of such, got {_shown(value)}")
        triple = tuple(_number(key, v, minimum=-math.inf) for v in value)
        _check_geometry(key, triple)
        out.append(triple)
    return out


def _check_geometry(key: str, triple: tuple[float, float, float]) -> None:
    """A fish pose or a wall patch, checked as ``bravo-sim run`` checks ``--fish`` and
    ``--patch``/``--radius``: the same bounds, the same messages (where an arm can reach is each
    run's own outcome, found when it is planned)."""
    from bravo_sim.tasks.scenarios.geometry import FishPose, WallPatch  # only for a grid that names one

    if key == "fish":
        limits.check_run(fish=triple)
        FishPose(*triple)
    else:
        radius = triple[2] or None  # 0: the largest that fits
        limits.check_run(radius=radius)
        WallPatch(triple[0], triple[1], radius)


def _water(value) -> list[bool]:
    if value == "both":
        return [True, False]
    if isinstance(value, bool):
        return [value]
    raise GridError(f"water must be true, false or \"both\", got {_shown(value)}")


def _axes(entry: dict, where: str) -> dict[str, list]:
    """Validated value lists per key of one grid or explicit run (None: the default)."""
    unknown = sorted(set(entry) - set(GRID_KEYS))
    if unknown:
        raise GridError(f"unknown {where} key {_shown(unknown[0])}; valid: {', '.join(GRID_KEYS)}")
    axes: dict[str, list] = {}
    for key in GRID_KEYS:
        if key not in entry:
            axes[key] = [None]
            continue
        raw = entry[key]
        if key == "current_direction":
            items = raw if isinstance(raw, list) and raw and isinstance(raw[0], (list, tuple)) else [raw]
            axes[key] = [_direction(v) for v in items]
        elif key in ("fish", "patch"):
            axes[key] = _triples(key, raw)
        elif key == "water":
            axes[key] = sorted({w for v in _as_list(key, raw) for w in _water(v)}, reverse=True)
        elif key == "scenario":
            axes[key] = [_choice(key, v, SCENARIOS) for v in _as_list(key, raw)]
        elif key == "controller":
            axes[key] = [_choice(key, v, CONTROLLERS) for v in _as_list(key, raw)]
        elif key == "controller_model":
            axes[key] = [_choice(key, v, CONTROLLER_MODELS) for v in _as_list(key, raw)]
        elif key == "drag_model":
            axes[key] = [_choice(key, v, DRAG_MODEL_NAMES) for v in _as_list(key, raw)]
        elif key == "arm":
            axes[key] = [_choice(key, v, ARM_NAMES) for v in _as_list(key, raw)]
        elif key == "current_field":
            axes[key] = [_choice(key, v, CURRENT_FIELD_NAMES) for v in _as_list(key, raw)]
        elif key == "field_file":
            values = _as_list(key, raw)
            if any(not isinstance(v, str) or not v for v in values):
                raise GridError(f"field_file must be paths of CSV or NPZ files (strings), got {_shown(raw)}")
            axes[key] = values
        elif key == "seed":
            values = _as_list(key, raw)
            if any(isinstance(v, bool) or not isinstance(v, int) or v < 0 for v in values):
                raise GridError(f"seed must be integers >= 0, got {_shown(raw)}")
            axes[key] = values
        elif key in ("encoder_noise", "encoder_resolution"):
            name = key.removeprefix("encoder_")
            axes[key] = [limits.encoder(name, _number(key, v)) for v in _as_list(key, raw)]
        else:
            strict = key in ("drag_factor", "turbulence_time")
            axes[key] = [_number(key, v, strict=strict) for v in _as_list(key, raw)]
    if axes["scenario"] == [None]:
        raise GridError(f"the {where} names no scenario; valid: {', '.join(SCENARIOS)}")
    return axes


def _spec(values: dict, first: dict) -> RunRequest:
    """One run from one combination, defaults filled and inapplicable values collapsed
    (``first``: each key's first value, which a collapsed key keeps where it has no default
    of its own, so that the run left keeps the id it had)."""
    request = RunRequest.resolve(values["scenario"], **{k: v for k, v in values.items() if k != "scenario"})
    if request.current_field != "grid" and request.field_file is not None:
        request = replace(request, field_file=None)  # a file is the grid field's only
    elif request.current_field == "grid":
        if request.field_file is None:
            raise GridError("current_field \"grid\" needs field_file, a CSV or NPZ file of points and velocities")
        request = replace(request, current=0.0)  # the file's velocities are the field
    if request.water and request.current == 0.0:
        # Still water has no direction and no fluctuation (its sigma is I |U|).
        direction = first["current_direction"] or DEFAULT_DIRECTION
        request = replace(request, current_direction=tuple(float(v) for v in direction), turbulence=float(first["turbulence"] or 0.0))
    random_geometry = RANDOM in (request.fish, request.patch)
    seed = request.seed
    # Seeds that nothing draws from would repeat the same run: one is left.
    if request.encoder_noise == 0.0 and not random_geometry:
        if request.turbulence == 0.0:
            seed = 0
        elif request.current == 0.0:  # still water's turbulence draws nothing either
            seed = first["seed"] or 0
    fish, patch = request.fish, request.patch
    if random_geometry:  # drawn now, so that the run's parameters say where it was
        from bravo_sim.tasks.scenarios import placement

        planner = _drawing_planner()
        if fish == RANDOM:
            drawn = placement.random_fish(seed, planner)
            fish = (drawn.x, drawn.y, drawn.yaw)
        if patch == RANDOM:
            drawn = placement.random_patch(seed, planner)
            patch = (drawn.angle, drawn.height, drawn.radius)
    return replace(request, seed=seed, fish=fish, patch=patch, random_geometry=random_geometry)


def expand(grid: dict, max_runs: int | None = MAX_RUNS) -> list[RunRequest]:
    """Every run of a grid: the product of its lists, then its explicit ``runs``, without
    duplicates, in a stable order.

    Args:
        grid: The grid's keys (and ``runs``).
        max_runs: Most combinations it may have, counted before anything is expanded (None:
            no bound); see :data:`MAX_RUNS`.

    Raises:
        GridError: Unknown key, bad value, no runs at all, or more than ``max_runs``.
    """
    if not isinstance(grid, dict):
        raise GridError("a grid must be a table of keys")
    grid = dict(grid)
    explicit = grid.pop("runs", [])
    if not isinstance(explicit, list) or not all(isinstance(r, dict) for r in explicit):
        raise GridError("runs must be a list of tables ([[runs]] in TOML)")
    entries = ([_axes(grid, "grid")] if grid else []) + [_axes(run, f"runs[{i}]") for i, run in enumerate(explicit)]
    combinations = sum(math.prod(len(values) for values in axes.values()) for axes in entries)
    if max_runs is not None and combinations > max_runs:
        raise GridError(f"the grid has {combinations} combinations, more than the limit of {max_runs}: "
                        "narrow it, or raise the limit with --max-runs")
    specs: list[RunRequest] = []
    for axes in entries:
        first = {key: values[0] for key, values in axes.items()}
        for combination in itertools.product(*axes.values()):
            specs.append(_spec(dict(zip(axes, combination)), first))
    unique = list(dict.fromkeys(specs))
    if not unique:
        raise GridError("the grid is empty: give at least a scenario")
    return unique


def load_grid(path: str | Path) -> dict:
    """A grid from a TOML file: a regular file of at most :data:`MAX_GRID_BYTES`.

    Raises:
        GridError: Missing, unreadable, not a regular file (a device, a pipe), too large, too
            deeply nested or malformed (naming the file, and the line where TOML says).
    """
    path = Path(path)
    try:
        # Non-blocking: opening a named pipe would otherwise wait for a writer.
        with open(os.open(path, os.O_RDONLY | os.O_NONBLOCK), "rb") as stream:
            mode = os.fstat(stream.fileno()).st_mode
            if stat.S_ISDIR(mode):
                raise IsADirectoryError
            if not stat.S_ISREG(mode):
                raise GridError(f"grid file {path} is not a regular file (a device, a pipe or a socket?)")
            data = stream.read(MAX_GRID_BYTES + 1)
    except FileNotFoundError:
        raise GridError(f"no grid file at {path}") from None
    except IsADirectoryError:
        raise GridError(f"grid file {path} is a directory, not a TOML file") from None
    except OSError as exc:
        raise GridError(f"cannot read grid file {path}: {exc.strerror or exc}") from None
    if len(data) > MAX_GRID_BYTES:
        raise GridError(f"grid file {path} is larger than {MAX_GRID_BYTES // 1024} KiB: not a grid")
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise GridError(f"cannot read grid file {path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise GridError(f"{path}: malformed TOML: {exc}") from None
    except RecursionError:
        raise GridError(f"{path}: its arrays or tables are nested too deeply to be a grid") from None
