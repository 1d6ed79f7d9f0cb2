"""Each link feels the flow where it is: a current field applied to a model, tick by tick.

MuJoCo's ``opt.wind`` is one vector for the whole model. :class:`FieldForcing` makes a
non-uniform field act locally at a fraction of a per-step callback's cost: at every control
tick it sets ``wind`` to the flow at the arm's base (:data:`~bravo_sim.flow.field.REFERENCE_POINT`)
and writes into ``qfrc_applied`` the generalized force of the difference, for every fluid
element (each ellipsoid-model geom, each inertia-box body: the strip mode's plates), between
MuJoCo's fluid wrench with the local flow and with the reference flow (MuJoCo's own, from a
probe model: :mod:`bravo_sim.flow.fluid_probe`):

    qfrc_applied = sum_e J_e^T [w_e(v_e - u(x_e)) - w_e(v_e - u_ref)],

evaluated at the data's state (that of the last step's forward pass) every
:data:`CORRECTION_EVERY` ticks and held in between. MuJoCo keeps computing the reference part
every step with the arm's own motion, so an arm at rest feels exactly the local flow, and a
moving arm's correction is at most that many ticks old. ``known`` is the same term for the mean field alone (the ``exact`` controller model
subtracts it from its ``mj_inverse``; it does not know the turbulence, as for a uniform current).

Turbulence: one Gauss-Markov fluctuation n(t) per axis (:mod:`bravo_sim.water.turbulence`,
standard deviation I) scaled by the local speed, u(x, t) = U(x) + |U(x)| n(t): the uniform
current's law applied point by point.

Nothing is allocated per tick for the ``uniform`` and ``ras`` fields (the ``grid`` field's
scipy interpolation allocates its result). A uniform field needs no forcing: set the wind.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from bravo_sim.errors import InvalidArgumentError
from bravo_sim.flow.field import REFERENCE_POINT
from bravo_sim.flow.fluid_probe import FluidProbe


CORRECTION_EVERY = 2
"""Ticks between two evaluations of the correction: every 40 ms at the run's 20 ms tick. [A]
What it holds changes slowly: over 40 ms a link moves a few centimetres in a flow that varies
over metres, and the correction's dependence on the link's own velocity is the drag's slope
times the flow's variation over the arm (a second-order term); held that long it costs a
step about half as much as at every tick (benchmarks/current_field_cost.py)."""


def fluid_elements(model: mujoco.MjModel, shields: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The moving fluid elements of ``model`` by MuJoCo's rule (engine_passive.c): a body
    with mass and any ellipsoid-flagged geom uses the ellipsoid model on those geoms; any
    other body with mass uses its inertia box. Bodies welded to the world are left out (no
    generalized force), and so are ellipsoid geoms with all five coefficients zero (the 1 mm
    shields, whose potential-flow and Stokes terms are 1e-5 of the arm's drag) unless
    ``shields`` (what MuJoCo itself computes, exactly).

    Returns:
        (ellipsoid geom ids, inertia-box body ids).
    """
    geoms, bodies = [], []
    for body in range(1, model.nbody):
        if model.body_mass[body] < mujoco.mjMINVAL or model.body_weldid[body] == 0:
            continue
        own = range(model.body_geomadr[body], model.body_geomadr[body] + model.body_geomnum[body])
        flagged = [g for g in own if model.geom_fluid[g, 0] > 0]
        if not flagged:
            bodies.append(body)
        geoms += [g for g in flagged if shields or np.any(model.geom_fluid[g, 1:6] != 0)]
    return np.array(geoms, dtype=int), np.array(bodies, dtype=int)


def relative_fluctuation(intensity: float, time_constant: float, period: float, samples: int,
                         rng: np.random.Generator) -> np.ndarray:
    """n(t) at ``samples`` ticks ``period`` [s] apart (samples, 3) [-]: the turbulence of
    :func:`bravo_sim.water.turbulence.turbulent_current` for a unit mean speed, which the
    forcing scales by the local speed."""
    from bravo_sim.water.turbulence import turbulent_current

    unit = np.array([1.0, 0.0, 0.0])
    return turbulent_current(unit, intensity, time_constant, period, samples, rng) - unit


class FieldForcing:
    """A non-uniform current field applied to one model and its data, tick by tick.

    Args:
        model: The model (water on); its ``opt.wind`` is set here and at every :meth:`update`.
        data: Its data; :meth:`update` reads its kinematics and writes its ``qfrc_applied``.
        field: A current field (:func:`bravo_sim.current_field`).
        fluctuation: n(t) per tick (ticks, 3) [-] (:func:`relative_fluctuation`), or None: steady.
        sites: Site ids whose flow :meth:`update` also evaluates (:attr:`site_flow`; the tcp's
            is logged).
        shields: Include the zero-coefficient shields (see :func:`fluid_elements`).
        every: Evaluate the correction at every ``every``-th tick and hold it in between
            (:data:`CORRECTION_EVERY`); the wind and the sites' flow follow the turbulence at
            every tick.

    Raises:
        InvalidArgumentError: A model without water, or a uniform field (set the wind instead).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, field, fluctuation: np.ndarray | None = None,
                 sites: Sequence[int] = (), shields: bool = False, every: int = CORRECTION_EVERY):
        if not isinstance(every, (int, np.integer)) or isinstance(every, bool) or every < 1:
            raise InvalidArgumentError(f"every must be a whole number of ticks >= 1, got {every!r}")
        self.every = int(every)
        """Ticks between two evaluations of the correction (the wind follows every tick)."""
        self._evaluated = False
        if model.opt.density == 0.0:
            raise InvalidArgumentError("a current field needs water: this model was loaded with water=False")
        if field.uniform:
            raise InvalidArgumentError("a uniform current needs no forcing: set the model's wind (bravo_sim.set_current)")
        self.model, self.data, self.field = model, data, field
        self.geoms, self.bodies = fluid_elements(model, shields)
        self.sites = np.asarray(sites, dtype=int)
        self.fluctuation = None if fluctuation is None else np.asarray(fluctuation, float)
        flows = 2 if self.fluctuation is None else 4  # local, reference; then the mean field's two
        self.mean_reference = field.reference_wind()
        """The mean flow at the reference point [m/s] (3,): the wind without turbulence."""
        self.generalized = np.zeros(model.nv)
        """The correction of the last update [N m] (nv,), also in ``data.qfrc_applied``."""
        self.known = self.generalized if self.fluctuation is None else np.zeros(model.nv)
        """The mean field's correction [N m] (nv,): what the exact controller model knows."""
        self.site_flow = np.zeros((len(self.sites), 3))
        """The flow at ``sites`` at the last update, turbulence included [m/s] (s, 3)."""
        self._bind(flows)
        mujoco.mju_copy(model.opt.wind, self.mean_reference)

    def _bind(self, flows: int) -> None:
        """Buffers, views and the probe, made once."""
        m, d = self.model, self.data
        g, e, s = len(self.geoms), len(self.geoms) + len(self.bodies), len(self.sites)
        ids = np.concatenate([self.geoms, self.bodies]).astype(int)
        self._is_geom = np.arange(e) < g
        body = np.where(self._is_geom, m.geom_bodyid[ids] if g else 0, ids)
        # Element e's frame: a geom's, or a box body's inertia frame. Positions and frames are
        # gathered from one flat table each, geoms first.
        self._points = np.zeros((e + s + 1, 3))
        """Where the field is evaluated: the elements, the sites, the reference point."""
        self._points[-1] = REFERENCE_POINT
        self._mean, self._local = np.zeros_like(self._points), np.zeros_like(self._points)
        self._speed = np.zeros(len(self._points))
        self._evaluate = self.field.bind(self._points, self._mean)
        self._rot = np.zeros((e, 3, 3))
        self._world_vel = np.zeros((e, 6))  # (w, v), world frame, at each element's centre
        self._rel = np.zeros((flows, e, 2, 3))  # (v - u, w), world
        self._flow = np.zeros((flows, e, 3))  # u at each element: local, reference (then the mean field's)
        self._flow_rows = np.array([np.arange(e), np.full(e, len(self._points) - 1)])  # rows of the points' flows
        self._rot_t = self._rot.transpose(0, 2, 1)
        self._diff = np.zeros((e, 2, 3))
        self._world = np.zeros((e, 2, 3))
        self.probe = FluidProbe(m, self.geoms, self.bodies, flows)
        self._probe_velocity = self.probe.velocity.reshape(flows, e, 2, 3)
        # Elements on one rigid body at one point (the strip mode's three plates of a link)
        # share one velocity and one mj_applyFT: the groups.
        mujoco.mj_kinematics(m, scratch := mujoco.MjData(m))
        centre = np.where(self._is_geom[:, None], scratch.geom_xpos[ids] if g else 0.0, scratch.xipos[body])
        weld = m.body_weldid[body]
        keys = [(int(w), *np.round(c, 9)) for w, c in zip(weld, centre)]
        firsts = {}
        for index, key in enumerate(keys):
            firsts.setdefault(key, index)
        leaders = sorted(firsts.values())
        self._member = np.array([leaders.index(firsts[k]) for k in keys])
        self._sum = np.zeros((len(leaders), e))
        self._sum[self._member, np.arange(e)] = 1.0
        self._group_vel = np.zeros((len(leaders), 6))
        self._group_wrench = np.zeros((len(leaders), 6))
        # Velocities and generalized forces from MuJoCo's com-based quantities, all groups at
        # once: a body's cvel is its (w, v) at its tree's subtree_com c, so a point p moves at
        # v + w x (p - c); a wrench (f, tau) at p is the spatial force (tau + (p - c) x f, f) at
        # c, and dof j, whose motion is cdof_j, takes cdof_j . that from every group in its
        # body's subtree (what mj_applyFT gives, one group at a time).
        lead = np.array(leaders, dtype=int)
        group_body = body[lead]
        self._group_rows = lead
        self._group_body = group_body
        self._group_root = m.body_rootid[group_body]
        dof_body = m.dof_bodyid
        below = np.zeros((m.nv, len(leaders)))
        for j in range(m.nv):
            for i, b in enumerate(group_body):
                a = int(b)
                while a > 0 and a != dof_body[j]:
                    a = int(m.body_parentid[a])
                below[j, i] = float(a == dof_body[j])
        self._below = below
        self._offset, self._cross, self._cross_tmp = np.zeros((3, len(leaders), 3))
        self._spatial = np.zeros((len(leaders), 6))
        self._power = np.zeros((m.nv, len(leaders)))
        self._pairs = ((0, 1),) if flows == 2 else ((0, 1), (2, 3))
        gather = []
        if g:
            gather += [(d.geom_xpos.take, self.geoms, self._points[:g]), (d.geom_xmat.take, self.geoms, self._rot[:g].reshape(g, 9))]
        if e > g:
            gather += [(d.xipos.take, self.bodies, self._points[g:e]), (d.ximat.take, self.bodies, self._rot[g:].reshape(e - g, 9))]
        if s:
            gather.append((d.site_xpos.take, self.sites, self._points[e:-1]))
        self._gather = gather
        self._wrench = self.probe.wrench.reshape(flows, e, 2, 3)
        self._world_flat = self._world.reshape(e, 6)
        gw, sp, gv = self._group_wrench, self._spatial, self._group_vel
        self._views = (gv[:, :3], gv[:, 3:], gw[:, :3], gw[:, 3:], sp[:, :3], sp[:, 3:], sp.T)
        self._held = (self._mean[-1], self._speed[-1:], self._mean[e:-1], self._speed[e:-1, None])
        # Everything the tick touches, fetched once (each MjData attribute access builds an array).
        self._hot = (d.cvel.take, d.subtree_com.take, d.cdof, m.opt.wind, d.qfrc_applied)

    def update(self, tick: int = 0) -> None:
        """Set the wind and the correction for tick ``tick`` (its row of the fluctuation), from
        the data's kinematics as they are (after ``mj_forward``, or after ``mj_step``: the
        state that step started from). Allocates no array (but in the grid field's scipy call)."""
        cvel, subtree_com, cdof, wind, applied = self._hot
        if tick % self.every and self._evaluated:
            if self.fluctuation is not None:  # the held means, this tick's turbulence
                ref_mean, ref_speed, site_mean, site_speed = self._held
                np.multiply(ref_speed, self.fluctuation[tick], wind)
                np.add(wind, ref_mean, wind)
                np.multiply(site_speed, self.fluctuation[tick], self.site_flow)
                np.add(self.site_flow, site_mean, self.site_flow)
            return
        self._evaluated = True
        mean, local, e = self._mean, self._local, len(self._is_geom)
        for take, ids, out in self._gather:  # bound ndarray.take, mode "clip": "raise" would buffer the output
            take(ids, 0, out, "clip")
        self._evaluate()
        if self.fluctuation is None:
            local = mean
        else:
            mean.take(self._flow_rows, 0, self._flow[2:], "clip")  # the mean field's, for the controller
            np.multiply(mean, mean, local)
            np.add.reduce(local, 1, out=self._speed)
            np.sqrt(self._speed, self._speed)
            np.multiply(self._speed[:, None], self.fluctuation[tick], local)
            np.add(local, mean, local)  # U + |U| n
        np.copyto(self.site_flow, local[e:-1])
        local.take(self._flow_rows, 0, self._flow[: len(self._flow_rows)], "clip")  # (local, reference) at each element
        mujoco.mju_copy(wind, local[-1])
        group_vel, offset = self._group_vel, self._offset
        cvel(self._group_body, 0, group_vel, "clip")  # (w, v) at c
        self._points.take(self._group_rows, 0, offset, "clip")
        subtree_com(self._group_root, 0, self._cross_tmp, "clip")
        np.subtract(offset, self._cross_tmp, offset)  # p - c
        angular, linear, force, torque, spatial_torque, spatial_force, spatial_t = self._views
        self._cross_product(angular, offset, linear)  # v(p) = v + w x (p - c)
        world_vel, rel = self._world_vel, self._rel
        group_vel.take(self._member, 0, world_vel, "clip")
        np.subtract(world_vel[:, 3:], self._flow, rel[:, :, 0])  # v - u
        np.copyto(rel[:, :, 1], world_vel[:, :3])  # w
        np.matmul(rel, self._rot, out=self._probe_velocity)  # into the elements' frames: R^T x as rows x R
        self.probe.evaluate()
        wrench, diff, world = self._wrench, self._diff, self._world
        for (a, b), target in zip(self._pairs, (self.generalized, self.known)):
            np.subtract(wrench[a], wrench[b], diff)
            np.matmul(diff, self._rot_t, out=world)  # back to the world frame
            np.matmul(self._sum, self._world_flat, out=self._group_wrench)  # (f, tau) per group at its point
            np.copyto(spatial_force, force)
            np.copyto(spatial_torque, torque)
            self._cross_product(offset, force, spatial_torque)  # tau + (p - c) x f
            np.matmul(cdof, spatial_t, out=self._power)
            np.multiply(self._power, self._below, self._power)
            np.add.reduce(self._power, 1, out=target)
        mujoco.mju_copy(applied, self.generalized)

    def _cross_product(self, a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
        """out += a x b, row by row, on the bound buffers (a, b, out: (groups, 3))."""
        t, u = self._cross, self._cross_tmp
        a.take(_NEXT, 1, t, "clip")
        b.take(_AFTER, 1, u, "clip")
        np.multiply(t, u, t)
        np.add(out, t, out)
        a.take(_AFTER, 1, t, "clip")
        b.take(_NEXT, 1, u, "clip")
        np.multiply(t, u, t)
        np.subtract(out, t, out)


_NEXT = np.array([1, 2, 0])
_AFTER = np.array([2, 0, 1])
"""(a x b)_k = a_{k+1} b_{k+2} - a_{k+2} b_{k+1}: the index rolls of a cross product."""
