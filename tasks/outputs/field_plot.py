"""The current field as a picture: its speed against the radius and the height above the floor.

Left: the horizontal speed [m/s] over a vertical section through the tank's axis towards
the arm (radius 0 to the wall, floor to the surface), the arm's base and work zone marked.
Right: profiles of the speed against the height at a few radii, the bottom boundary layer
in view. Written by ``bravo-sim water --plots`` and by ``bravo-sim run --plots`` in a field.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from bravo_sim import scene
from bravo_sim.tasks.outputs.figure_files import plt, save_figure

RADII = 60
HEIGHTS = 80
"""Samples of the section (radius, height)."""


def section(field, radii: int = RADII, heights: int = HEIGHTS, top: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The field's horizontal speed over the section through the axis and the arm's base,
    from the floor to ``top`` [m] above it (None: the surface).

    Returns:
        Radii (radii,) [m], heights above the floor (heights,) [m] and the speed
        (heights, radii) [m/s].
    """
    toward = -np.asarray(scene.TANK_CENTRE) / np.linalg.norm(scene.TANK_CENTRE)
    r = np.linspace(0.0, field.radius * (1 - 1e-9), radii)
    h = np.linspace(0.0, field.depth if top is None else top, heights)
    rr, hh = np.meshgrid(r, h)
    points = np.column_stack([
        field.centre[0] + rr.ravel() * toward[0], field.centre[1] + rr.ravel() * toward[1], field.floor_z + hh.ravel(),
    ])
    velocity = field.velocity(points)
    return r, h, np.hypot(velocity[:, 0], velocity[:, 1]).reshape(hh.shape)


def write_field_plot(field, path: str | Path) -> Path:
    """Draw the field (see the module docstring) into the PNG ``path``, whole or not at all.

    A grid field is drawn where its data are (elsewhere blank).

    Raises:
        OutputWriteError: It could not be written.
    """
    path = Path(path)
    if field.kind == "grid":
        speed_at = _grid_speed(field)
        r, h = np.linspace(0.0, field.radius, RADII), np.linspace(0.0, field.depth, HEIGHTS)
        speed, near_h = speed_at(r, h), np.linspace(0.0, 1.0, 400)
        near = speed_at(r, near_h)
    else:
        r, h, speed = section(field)
        _, near_h, near = section(field, heights=400, top=1.0)
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": [1.6, 1]})
    image = left.pcolormesh(r, h, speed, shading="auto", cmap="viridis")
    fig.colorbar(image, ax=left, label="horizontal speed [m/s]")
    base = math.hypot(*scene.TANK_CENTRE)
    left.plot([base], [scene.BASE_HEIGHT_ABOVE_FLOOR], "w^", label="arm base")
    left.axvspan(base - 0.9, min(base + 0.9, field.radius), color="w", alpha=0.12, label="arm's reach")
    left.set(xlabel="radius from the tank's axis [m]", ylabel="height above the floor [m]",
             title=f"{field.kind} current field: speed over a section through the axis")
    left.legend(loc="upper left", fontsize=8)
    for k in np.linspace(0, RADII - 1, 5).astype(int)[1:]:
        right.plot(near[:, k], near_h, label=f"r = {r[k]:.1f} m")
    right.set(xlabel="horizontal speed [m/s]", ylabel="height above the floor [m]", ylim=(0, 1.0),
              title="near the floor (the bottom metre)")
    right.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)
    return path


def _grid_speed(field):
    """The grid field's speed on the section, NaN outside its data (its ``velocity`` refuses
    such points; the plot leaves them blank)."""
    from scipy.interpolate import LinearNDInterpolator

    interpolate = LinearNDInterpolator(field.points, field.velocities)
    toward = -np.asarray(scene.TANK_CENTRE) / np.linalg.norm(scene.TANK_CENTRE)

    def speed(r: np.ndarray, h: np.ndarray) -> np.ndarray:
        rr, hh = np.meshgrid(r, h)
        points = np.column_stack([field.centre[0] + rr.ravel() * toward[0], field.centre[1] + rr.ravel() * toward[1],
                                  field.floor_z + hh.ravel()])
        out = interpolate(points)
        return np.hypot(out[:, 0], out[:, 1]).reshape(rr.shape)

    return speed
