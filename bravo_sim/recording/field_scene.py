"""A current field drawn in Foxglove: arrows on a lattice over the arm's work zone, one entity
of the run's ``/scene`` (a ``SceneUpdate``), in the world frame.

Each arrow starts at its lattice point and points along the mean flow there; its length is
the distance the water covers in :data:`ARROW_TIME` (0.3 m/s: 0.12 m) and its colour runs from
blue (slow) to red (the fastest on the lattice).
"""

from __future__ import annotations

import math

import numpy as np
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity

from bravo_sim import scene

LATTICE = (9, 9, 6)
"""Arrows along world x, y, z: every 0.2 m over the arm's reach, 0.16 m up from the floor."""
REACH = 0.9
"""[m] Half-width of the lattice around the arm's base (its reach)."""
ARROW_TIME = 0.4
"""[s] Arrow length over speed [A]: long enough to read, short of the 0.2 m spacing at 0.5 m/s."""


def lattice_points() -> np.ndarray:
    """The lattice [m] (n, 3): the arm's reach from the floor to 0.8 m above its base, inside the wall."""
    xs = np.linspace(-REACH, REACH, LATTICE[0])
    ys = np.linspace(-REACH, REACH, LATTICE[1])
    zs = np.linspace(scene.FLOOR_Z + 0.02, 0.8, LATTICE[2])
    points = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
    radius = np.hypot(points[:, 0] - scene.TANK_CENTRE[0], points[:, 1] - scene.TANK_CENTRE[1])
    return points[radius < scene.TANK_RADIUS - 0.05]


def _quat_from_x(direction: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the shortest rotation taking +x to the unit ``direction``."""
    x = np.array([1.0, 0.0, 0.0])
    axis = np.cross(x, direction)
    s, c = float(np.linalg.norm(axis)), float(x @ direction)
    if s < 1e-12:
        return (0.0, 0.0, 0.0, 1.0) if c > 0 else (0.0, 0.0, 1.0, 0.0)
    half = math.atan2(s, c) / 2
    ax = axis / s * math.sin(half)
    return float(ax[0]), float(ax[1]), float(ax[2]), math.cos(half)


def fill_field_entity(entity: SceneEntity, field, frame_id: str) -> None:
    """Add the field's arrows to ``entity`` (its id, frame and time are the caller's)."""
    points = lattice_points()
    try:
        velocity = field.velocity(points)
    except Exception:  # a grid field's data may not cover the lattice: draw where they do
        velocity = np.array([_or_nan(field, p) for p in points])
    speed = np.linalg.norm(velocity, axis=1)
    fastest = float(np.nanmax(speed)) if np.any(np.isfinite(speed)) else 0.0
    entity.frame_id = frame_id
    for point, v, u in zip(points, velocity, speed):
        if not np.isfinite(u) or u < 1e-6:
            continue
        arrow = entity.arrows.add()
        arrow.pose.position.x, arrow.pose.position.y, arrow.pose.position.z = (float(c) for c in point)
        q = _quat_from_x(v / u)
        arrow.pose.orientation.x, arrow.pose.orientation.y, arrow.pose.orientation.z, arrow.pose.orientation.w = q
        length = ARROW_TIME * float(u)
        arrow.shaft_length, arrow.head_length = 0.7 * length, 0.3 * length
        arrow.shaft_diameter, arrow.head_diameter = 0.006, 0.016
        share = float(u) / fastest if fastest > 0 else 0.0
        arrow.color.r, arrow.color.g, arrow.color.b, arrow.color.a = share, 0.3, 1.0 - share, 0.8


def _or_nan(field, point: np.ndarray) -> np.ndarray:
    try:
        return field.velocity(point[None, :])[0]
    except Exception:
        return np.full(3, np.nan)
