"""MuJoCo's own fluid models evaluated for many elements and flows in one call: the probe.

The forcing needs each fluid element's wrench (an ellipsoid-model geom, or an inertia-box
body: the strip mode's plates) at several relative velocities (the local flow's, the
reference flow's). Rather than a second implementation of the formulas, a probe model holds
one free body per element and flow, each carrying a copy of the element (the geom with its
size and ``geom_fluid`` row, or a body with the same mass and inertia, hence the same
equivalent box), at rest at the origin in the world's orientation. Each tick the forcing
writes the elements' velocities relative to the water, in the elements' own frames, as the
probe bodies' velocities; ``mj_comVel`` and ``mj_passive`` then give MuJoCo's wrench on
every copy at once (``qfrc_fluid``: a free joint's six entries are the force in the world
frame and the torque in the body's, here both the element's frame). Its positions never
change, so its position stage runs once.

Probe body k = s * E + e is flow s, element e; its dofs are 6k .. 6k + 5.
"""

from __future__ import annotations

import mujoco
import numpy as np


def probe_model(model: mujoco.MjModel, geoms: np.ndarray, bodies: np.ndarray, flows: int) -> mujoco.MjModel:
    """The probe of ``model``'s ellipsoid geoms and inertia-box bodies, ``flows`` copies each.

    Args:
        model: The model whose water (density, viscosity) and elements are copied.
        geoms: Ellipsoid-model geom ids (G,).
        bodies: Inertia-box body ids (B,).
        flows: Copies of each element (S).

    Returns:
        The compiled probe: S (G + B) free bodies, no gravity, no contacts, no wind.
    """
    spec = mujoco.MjSpec()
    spec.option.density, spec.option.viscosity = model.opt.density, model.opt.viscosity
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.wind = [0.0, 0.0, 0.0]
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    for _ in range(flows):
        for g in geoms:
            body = spec.worldbody.add_body()
            body.add_freejoint()
            body.explicitinertial = True
            body.mass, body.inertia = 1.0, [1.0, 1.0, 1.0]  # the ellipsoid model reads no body inertia; mass > 0 keeps it on
            geom = body.add_geom()
            geom.type, geom.size = mujoco.mjtGeom(int(model.geom_type[g])), model.geom_size[g].copy()
            geom.contype = geom.conaffinity = 0
            geom.fluid_ellipsoid = 1.0
            geom.fluid_coefs = model.geom_fluid[g, 1:6].copy()
        for b in bodies:
            body = spec.worldbody.add_body()
            body.add_freejoint()
            body.explicitinertial = True
            body.mass, body.inertia = float(model.body_mass[b]), model.body_inertia[b].copy()
    probe = spec.compile()
    n = len(geoms)
    for s in range(flows):  # the compiled potential-flow terms, copied exactly
        rows = probe.body_geomadr[1 + s * (n + len(bodies)) + np.arange(n)]
        probe.geom_fluid[rows] = model.geom_fluid[geoms]
    return probe


class FluidProbe:
    """The probe of one model's elements with its data, its position stage done.

    Args:
        model: The model.
        geoms: Ellipsoid-model geom ids (G,).
        bodies: Inertia-box body ids (B,).
        flows: Relative velocities per element (S).

    Attributes:
        velocity: The probe's qvel as (S, E, 6) (E = G + B): linear [m/s] then angular
            [rad/s], in each element's frame; write it, then call :meth:`evaluate`.
        wrench: The probe's ``qfrc_fluid`` as (S, E, 6): force [N] then torque [N m] on each
            copy, element frames, about the element's centre.
    """

    def __init__(self, model: mujoco.MjModel, geoms: np.ndarray, bodies: np.ndarray, flows: int):
        self.model = probe_model(model, geoms, bodies, flows)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        elements = len(geoms) + len(bodies)
        self.velocity = self.data.qvel.reshape(flows, elements, 6)
        self.wrench = self.data.qfrc_fluid.reshape(flows, elements, 6)

    def evaluate(self) -> None:
        """MuJoCo's fluid wrench on every copy at the velocities written (two C calls)."""
        mujoco.mj_comVel(self.model, self.data)
        mujoco.mj_passive(self.model, self.data)
