"""The ``bravo7_mk2_ft`` arm's force/torque sensor: what link 6 exerts on the jaws, water included.

MuJoCo's ``force`` and ``torque`` sensors at the sensor's site (:data:`bravo_sim.mjcf.jaws.FT_SITE`,
DH frame 6 at the flange, in body ``jaws``) are built by the post-constraint Newton-Euler pass from
the bodies' accelerations, gravity, contacts and applied forces; the passive forces are not in it
(MuJoCo's ``mj_rnePostConstraint``: "gravity compensation, fluid forces ... are not yet collected
and are attributed to the joints"). In this model those are the water's: the buoyancy carriers'
lift (``gravcomp``) and the drag, lift and added-mass velocity terms of the fluid model on the
jaws and fingers. Without them the sensor would weigh the jaws' added mass and not their
buoyancy, and feel no current.

Their wrench on the bodies beyond the sensor is taken from MuJoCo itself: a probe model holds
those bodies alone (attached from the same model file) on a mount with three slides and a ball
joint at the bodies' root. Given the root's pose and velocity and the fingers' angles and rates,
MuJoCo's passive forces on the mount's six joints are the passive wrench on the subtree: the
slides' the force (world axes), the ball's the torque about the root (its frame). The reading
is the sensors' less that wrench, at the site, in its frame. The fingers' state is the plant's
``qpos``/``qvel`` after the step, the rest before it (the sensors' own): a step apart (2 ms) [A].
"""

from __future__ import annotations

import mujoco
import numpy as np

from bravo_sim.errors import InvalidArgumentError
from bravo_sim.mjcf.jaws import FT_FORCE, FT_SITE, FT_TORQUE
from bravo_sim.model import model_path

MOUNT = "ft_probe_mount"
"""The probe model's mount body: its slides and ball joint carry the subtree's passive wrench."""
PREFIX = "probe/"
"""Before the names of the bodies, geoms and joints attached to the probe's mount."""


def subtree_probe(model: mujoco.MjModel, root: int, arm: str, drag: str) -> mujoco.MjModel:
    """The bodies of ``model`` from ``root`` on, alone on a mount with 3 slides (world x, y, z) and a
    ball joint at the root, from the model file of ``arm`` and ``drag``; their masses, inertias,
    ``gravcomp``, fluid parameters and the water's density and viscosity as ``model`` has them.
    """
    source = mujoco.MjSpec.from_file(str(model_path("arm", drag, arm)))
    spec = mujoco.MjSpec()
    for option in ("density", "viscosity", "impratio", "cone"):  # as the source's: no conflict on attaching
        setattr(spec.option, option, getattr(source.option, option))
    mount = spec.worldbody.add_body(name=MOUNT)
    for axis in np.eye(3):
        mount.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis)
    mount.add_joint(type=mujoco.mjtJoint.mjJNT_BALL)
    attached = mount.add_frame().attach_body(source.body(model.body(root).name), PREFIX, "")
    attached.pos, attached.quat = [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]
    probe = spec.compile()
    probe.opt.density, probe.opt.viscosity = model.opt.density, model.opt.viscosity
    for b in range(1, probe.nbody):
        if (name := probe.body(b).name) != MOUNT:
            mine = model.body(name.removeprefix(PREFIX)).id
            probe.body_mass[b], probe.body_inertia[b], probe.body_gravcomp[b] = (
                model.body_mass[mine], model.body_inertia[mine], model.body_gravcomp[mine])
    for g in range(probe.ngeom):
        mine = model.geom(probe.geom(g).name.removeprefix(PREFIX)).id
        probe.geom_fluid[g], probe.geom_size[g] = model.geom_fluid[mine], model.geom_size[mine]
    return probe


class ForceTorque:
    """The F/T sensor's reading, updated after each ``mj_step`` (no allocation).

    Args:
        model, data: The plant (an arm with the sensor).
        arm: Its name (the probe's model file).
        drag: Its drag model (:data:`bravo_sim.DRAG_MODELS`).

    Attributes:
        reading: [FX, FY, FZ, TX, TY, TZ] (6,) [N, N m]: the wrench link 6 exerts on the jaws, at
            the site, in its frame (the sensor's, untared).
        passive: The water's (passive) wrench on the bodies beyond the sensor, [F, T about the
            site] (6,) [N, N m] in the world frame, as the last update found it.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, arm: str, drag: str):
        self.model, self.data, self.site = model, data, model.site(FT_SITE).id
        self.root = int(model.site_bodyid[self.site])
        self.probe = subtree_probe(model, self.root, arm, drag)
        self.probe_data = mujoco.MjData(self.probe)
        joints = [j for j in range(self.probe.njnt) if self.probe.jnt_bodyid[j] != self.probe.body(MOUNT).id]
        names = [self.probe.joint(j).name.removeprefix(PREFIX) for j in joints]
        p = self.probe_data
        # Views bound once (the fingers' joints are consecutive in both models): an update makes none.
        self._fingers = ((_span(p.qpos, [self.probe.jnt_qposadr[j] for j in joints]), _span(data.qpos, [model.joint(n).qposadr[0] for n in names])),
                         (_span(p.qvel, [self.probe.jnt_dofadr[j] for j in joints]), _span(data.qvel, [model.joint(n).dofadr[0] for n in names])))
        self._velocity = np.zeros(6)
        self.reading, self.passive = np.zeros(6), np.zeros(6)
        self._arm, self._moment, self._local = np.zeros(3), np.zeros(3), np.zeros(3)
        force, torque = (data.sensordata[model.sensor(n).adr[0]:model.sensor(n).adr[0] + 3] for n in (FT_FORCE, FT_TORQUE))
        self._plant = (data.xpos[self.root], data.xquat[self.root], data.xmat[self.root], data.site_xpos[self.site],
                       data.site_xmat[self.site], force, torque)
        self._probe = (p.qpos[0:3], p.qpos[3:7], p.qvel[0:3], p.qvel[3:6], p.qfrc_passive[0:3], p.qfrc_passive[3:6])
        self._halves = (self._velocity[:3], self._velocity[3:], self.passive[:3], self.passive[3:], self.reading[:3], self.reading[3:])

    def update(self) -> None:
        """The reading from the sensors as the last ``mj_step`` computed them, less the passive
        wrench on the jaws (the probe's)."""
        m, d, probe, p = self.model, self.data, self.probe, self.probe_data
        root_position, root_quat, rotation, site_position, site_rotation, sensed_force, sensed_torque = self._plant
        position, quat, linear, angular, force, torque = self._probe
        spin, velocity, passive_force, passive_torque, read_force, read_torque = self._halves
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, self.root, self._velocity, 0)  # [angular, linear], world
        position[:], quat[:], linear[:] = root_position, root_quat, velocity
        mujoco.mju_mulMatTVec3(angular, rotation, spin)  # the ball's rates: in the root's frame
        for (to, source) in self._fingers:
            to[:] = source
        probe.opt.wind[:] = m.opt.wind
        mujoco.mj_kinematics(probe, p)
        mujoco.mj_comPos(probe, p)
        mujoco.mj_comVel(probe, p)
        mujoco.mj_passive(probe, p)
        passive_force[:] = force
        mujoco.mju_mulMatVec3(passive_torque, rotation, torque)  # about the root
        np.subtract(root_position, site_position, self._arm)
        mujoco.mju_cross(self._moment, self._arm, force)
        passive_torque += self._moment  # about the site
        mujoco.mju_mulMatTVec3(self._local, site_rotation, passive_force)
        np.subtract(sensed_force, self._local, read_force)
        mujoco.mju_mulMatTVec3(self._local, site_rotation, passive_torque)
        np.subtract(sensed_torque, self._local, read_torque)


def _span(array: np.ndarray, addresses) -> np.ndarray:
    """``array[addresses]`` as a view: the addresses must be consecutive."""
    start = int(addresses[0])
    if list(addresses) != list(range(start, start + len(addresses))):
        raise InvalidArgumentError(f"the finger joints' addresses must be consecutive, got {addresses}")
    return array[start:start + len(addresses)]
