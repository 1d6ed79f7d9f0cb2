"""Strip-theory drag on the Bravo 7: the thesis' hydrodynamic model, done right.

The thesis (Appendix A, eqs. 5.9-5.19, 7.29-7.31) integrates cross-flow drag along each
link cylinder. This implementation keeps that model and fixes its flaws (see
``shared/design/thesis_review.md``):

* the drag direction is the component of the relative flow normal to the link axis (not
  eq. 5.17's ``arccos(pi/2) - alpha``), with C_N = C_D sin^2(alpha) (eq. 5.10, the
  cross-flow principle) rather than Appendix A's ``sqrt(C_D^2 + sin^4)``;
* each strip's force maps to joint torques through the Jacobian transpose at the strip,
  tau = sum_j J(p_j)^T dF_j; no Euclidean norms replace torque vectors (eq. 7.30);
* all seven moving bodies are included (the thesis dropped the wrist link and the jaws).

It depends only on the DH table and numpy, never on MuJoCo, so the tests can hold MuJoCo's
fluid forces against it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from bravo_sim.arm.arms import arm_parameters
from bravo_sim.arm.kinematics import entry_frames
from bravo_sim.arm.parameters import (
    CYLINDER_DRAG_COEFFICIENT,
    WATER_DENSITY,
    LinkCylinder,
)

DEFAULT_STRIPS = 40
"""Strips per link; the resultant converges to < 0.1 % by 40 for these lengths."""


def cross_flow_force(
    relative_velocity: np.ndarray,
    axis: np.ndarray,
    diameter: float,
    length: float,
    density: float = WATER_DENSITY,
    drag_coefficient: float = CYLINDER_DRAG_COEFFICIENT,
) -> np.ndarray:
    """Cross-flow drag on a cylinder segment in uniform flow [N].

    F = -1/2 rho C_D D L |v_n| v_n, v_n the component of the body's velocity relative to
    the water normal to the axis. Equivalent to eq. 5.9 with C_N = C_D sin^2(alpha).

    Args:
        relative_velocity: Body velocity minus water velocity [m/s].
        axis: Unit vector along the cylinder.
        diameter: [m].
        length: [m].
        density: [kg/m^3].
        drag_coefficient: Cross-flow C_D [-].
    """
    v = np.asarray(relative_velocity, float)
    a = np.asarray(axis, float)
    v_normal = v - (v @ a) * a
    return -0.5 * density * drag_coefficient * diameter * length * np.linalg.norm(v_normal) * v_normal


def _joint_axes(frames: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    # Joint k (1..6) turns about the z axis of entry k's frame, through its origin.
    axes = np.array([frames[k][:3, 2] for k in range(1, 7)])
    origins = np.array([frames[k][:3, 3] for k in range(1, 7)])
    return axes, origins


def strip_drag_generalized_forces(
    q: Sequence[float],
    qd: Sequence[float],
    current: Sequence[float] | Callable[[np.ndarray], np.ndarray],
    n_strips: int = DEFAULT_STRIPS,
    base_pose: np.ndarray | None = None,
    cylinders: Sequence[LinkCylinder] | None = None,
    density: float = WATER_DENSITY,
    drag_coefficient: float = CYLINDER_DRAG_COEFFICIENT,
    drag_scale: Sequence[float] | None = None,
    arm=None,
) -> np.ndarray:
    """Generalized drag forces on q1..q6 by strip theory [N m].

    Args:
        q: Joint angles [rad].
        qd: Joint velocities [rad/s].
        current: Water velocity in the world frame [m/s], or a function of the strips' world
            points (N, 3) [m] giving the water's velocity at each (N, 3) [m/s] (a current
            field's ``velocity``): then each strip sees the flow at its own centre.
        n_strips: Strips per link.
        base_pose: 4x4 pose of DH frame 0 in the world; identity if None.
        cylinders: The seven moving cylinders (links 1..6, jaws), in table order; None: the
            arm's.
        density: [kg/m^3].
        drag_coefficient: Cross-flow C_D [-].
        drag_scale: Optional per-cylinder factor on the drag (e.g. to switch one off).
        arm: Arm name or :class:`bravo_sim.arm.arms.ArmParameters`; None is the 2020 arm.

    Returns:
        tau (6,), the drag's generalized force (positive accelerates q positively).
    """
    if n_strips < 1:
        raise ValueError(f"n_strips must be >= 1, got {n_strips}")
    qd = np.asarray(qd, float)
    flow_at = current if callable(current) else None
    current = None if callable(current) else np.asarray(current, float)
    base = np.eye(4) if base_pose is None else np.asarray(base_pose, float)
    frames = [base @ f for f in entry_frames(q, arm)]
    if cylinders is None:
        cylinders = arm_parameters(arm).link_cylinders
    axes, origins = _joint_axes(frames)
    tau = np.zeros(6)
    fractions = (np.arange(n_strips) + 0.5) / n_strips
    for index, cyl in enumerate(cylinders):
        entry = index + 1  # entries 1..7
        moved_by = min(entry, 6)
        frame = frames[entry]
        rot, pos = frame[:3, :3], frame[:3, 3]
        start = pos + rot @ np.asarray(cyl.start)
        end = pos + rot @ np.asarray(cyl.end)
        axis = (end - start) / np.linalg.norm(end - start)
        strip_length = cyl.length / n_strips
        scale = 1.0 if drag_scale is None else float(drag_scale[index])
        points = start + np.outer(fractions, end - start)
        # Point velocity from the joints that move this body: v = sum_i qd_i z_i x (p - o_i).
        lever = points[:, None, :] - origins[None, :moved_by, :]
        columns = np.cross(axes[None, :moved_by, :], lever)  # (strips, joints, 3)
        velocity = np.einsum("sjk,j->sk", columns, qd[:moved_by])
        relative = velocity - (flow_at(points) if flow_at is not None else current)
        normal = relative - np.outer(relative @ axis, axis)
        speed_normal = np.linalg.norm(normal, axis=1)
        forces = -0.5 * density * drag_coefficient * cyl.diameter * strip_length * speed_normal[:, None] * normal
        tau[:moved_by] += scale * np.einsum("sjk,sk->j", columns, forces)
    return tau
