"""The one call that builds a current field by its kind, from CLI-like arguments."""

from __future__ import annotations

from pathlib import Path

from bravo_sim.errors import InvalidArgumentError, UnknownNameError
from bravo_sim.flow.field import UniformField
from bravo_sim.flow.grid import GridField
from bravo_sim.flow.ras import RAS_OPTIONS, RasField
from bravo_sim.names import CURRENT_FIELD_NAMES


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
