"""Loading the Bravo 7 models and the names and indices a user needs.

``models/bravo7_tank.xml`` is the complete physics, water included; :func:`load_model`
only applies run-time choices (water off, current, joint limits, contacts).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np

from bravo_sim.errors import InvalidArgumentError, UnknownNameError
from bravo_sim.model_files import MODEL_FILES
from bravo_sim.names import ARM_NAMES, DEFAULT_ARM, DEFAULT_DRAG_MODEL, DEFAULT_SCENE

ARM_JOINTS = tuple(f"joint{k}" for k in range(1, 7))
"""Hinge joints q1..q6 (same zero and sign as the DH table)."""
JAW_JOINTS = ("jaw_left_joint", "jaw_right_joint")
"""Finger hinges; coupled by the equality ``jaws_coupling``."""
ARM_ACTUATORS = tuple(f"actuator{k}" for k in range(1, 7))
"""Torque motors of joint1..joint6 [N m]."""
JAW_ACTUATOR = "jaws"
"""Position servo of the fingers; ctrl is the opening [rad], 0 closed to 0.5 open."""
LINK_BODIES = ("link1", "link2", "link3", "link4", "link5", "link6", "jaws")
"""The moving entries 1..7 of the parameter tables."""
HYDRO_BODIES = tuple(f"{b}_hydro" for b in LINK_BODIES)
"""Weightless carriers of each entry's added mass and buoyancy (at its COB)."""
FINGER_BODIES = ("jaw_left", "jaw_right")
BASE_BODY = "base_link"
FLANGE_SITE = "flange"
"""Site at DH frame 6, the wrist flange."""
TCP_SITE = "tcp"
"""Site at the tool centre point (jaw tip), 120 mm beyond the flange."""
FISH_BODY = "fish"
FISH_JOINT = "fish_joint"

DRAG_MODELS = MODEL_FILES[DEFAULT_ARM]
"""Drag model -> scene -> file, of the default arm. ``ellipsoid``: MuJoCo's ellipsoid model on
one proxy per link, exact in cross-flow (the design's choice). ``strip``: MuJoCo's inertia-box
model on three plates per link, which follows the cross-flow principle at every flow angle, as
strip theory does (see :mod:`bravo_sim.mjcf.strip_plates`). Keyed by
:data:`bravo_sim.names.DRAG_MODEL_NAMES`, then :data:`bravo_sim.names.SCENE_NAMES`."""
SCENES = DRAG_MODELS[DEFAULT_DRAG_MODEL]
"""Scene name -> model file of the default arm (ellipsoid drag)."""
ARMS = ARM_NAMES
"""Arms with generated models (:data:`bravo_sim.names.ARM_NAMES`): ``bravo7_2020`` (the
default: the 2020 sheet), ``bravo7_mk2`` (Reach Robotics' MKII, 2022 sheet) and
``bravo7_mk2_ft`` (the MKII with the force/torque sensor on link 6); see
:mod:`bravo_sim.arm.arms`."""


def model_path(scene: str = DEFAULT_SCENE, drag: str = DEFAULT_DRAG_MODEL, arm: str = DEFAULT_ARM) -> Path:
    """Path of a model file.

    Args:
        scene: One of :data:`SCENES`.
        drag: One of :data:`DRAG_MODELS`.
        arm: One of :data:`ARMS`.

    Raises:
        UnknownNameError: For an unknown scene, drag model or arm.
    """
    if scene not in SCENES:
        raise UnknownNameError("scene", scene, SCENES)
    if drag not in DRAG_MODELS:
        raise UnknownNameError("drag model", drag, DRAG_MODELS)
    if arm not in MODEL_FILES:
        raise UnknownNameError("arm", arm, MODEL_FILES)
    name = MODEL_FILES[arm][drag][scene]
    packaged = resources.files("bravo_sim").joinpath("models", name)
    if packaged.is_file():
        return Path(str(packaged))
    source = Path(__file__).resolve().parent.parent / "models" / name
    if source.is_file():
        return source
    raise FileNotFoundError(f"model file {name} not found in the package nor at {source}")


def _vector3(name: str, value: Sequence[float]) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError(f"{name} must be 3 numbers, got {value!r}") from exc
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InvalidArgumentError(f"{name} must be 3 finite numbers, got {value!r}")
    return v


def current_velocity(speed: float, direction: Sequence[float] = (0.0, 1.0, 0.0)) -> np.ndarray:
    """Water velocity from a speed and a direction.

    Args:
        speed: [m/s], >= 0.
        direction: Any non-zero vector in the world frame; normalised here. The default,
            world +y, is the tank's rotational flow past the arm.

    Returns:
        Velocity (3,) [m/s].
    """
    if not isinstance(speed, (int, float, np.floating, np.integer)) or isinstance(speed, bool) or not math.isfinite(speed) or speed < 0:
        raise InvalidArgumentError(f"current speed must be a finite number >= 0 m/s, got {speed!r}")
    d = _vector3("current direction", direction)
    scale = float(np.max(np.abs(d)))
    if scale == 0.0:
        raise InvalidArgumentError(f"current direction must be a non-zero vector, got {direction!r}")
    d = d / scale  # first: the norm of (1e300, 1e300, 0) overflows to inf, and d / inf is 0
    return float(speed) * d / float(np.linalg.norm(d))


def set_current(model: mujoco.MjModel, velocity: Sequence[float]) -> None:
    """Set the water's velocity in the world frame [m/s]; takes effect at the next step.

    Raises:
        InvalidArgumentError: If the velocity is not 3 finite numbers, or the model has no
            water (a current in air would silently do nothing).
    """
    v = _vector3("current", velocity)
    if model.opt.density == 0.0 and np.any(v != 0.0):
        raise InvalidArgumentError("a current needs water: this model was loaded with water=False")
    model.opt.wind[:] = v


def _field_wind(field) -> np.ndarray:
    """The wind a field's model starts with: its velocity (uniform) or its flow at the arm's base."""
    if not hasattr(field, "reference_wind") or not hasattr(field, "uniform"):
        raise InvalidArgumentError(f"current_field must be a current field (bravo_sim.current_field), got {field!r}")
    return np.asarray(field.vector if field.uniform else field.reference_wind(), dtype=float)


def load_model(
    water: bool = True,
    current: Sequence[float] = (0.0, 0.0, 0.0),
    scene: str = DEFAULT_SCENE,
    joint_limits: bool = True,
    contacts: bool = True,
    drag: str = DEFAULT_DRAG_MODEL,
    arm: str = DEFAULT_ARM,
    current_field=None,
) -> mujoco.MjModel:
    """Load the Bravo 7 in its tank (or alone) with the run-time choices applied.

    Args:
        water: False turns every water effect off (density, viscosity, current, buoyancy,
            added mass) in the same scene, for the thesis' "without underwater effects".
        current: Water velocity in the world frame [m/s].
        scene: ``"tank"`` (arm on a vehicle in a smolt tank) or ``"arm"`` (arm alone).
        joint_limits: False removes the joint ranges (for replaying the thesis).
        contacts: False disables all contacts.
        drag: ``"ellipsoid"`` (default) or ``"strip"``; see :data:`DRAG_MODELS`.
        arm: ``"bravo7_2020"`` (default), ``"bravo7_mk2"`` or ``"bravo7_mk2_ft"``; see :data:`ARMS`.
        current_field: A current field (:func:`bravo_sim.current_field`) instead of ``current``.
            A uniform one sets the wind to its velocity (the same model as ``current=``); any
            other sets the wind to its flow at the arm's base, and the local flow needs a
            :class:`bravo_sim.FieldForcing` on the model and its data, updated every tick.

    Returns:
        The compiled model.

    Raises:
        UnknownNameError: Unknown scene, drag model or arm.
        InvalidArgumentError: Bad current, a current without water, or both ``current`` and
            ``current_field``.
    """
    for name, flag in (("water", water), ("joint_limits", joint_limits), ("contacts", contacts)):
        if not isinstance(flag, (bool, np.bool_)):
            raise InvalidArgumentError(f"{name} must be True or False, got {flag!r}")
    velocity = _vector3("current", current)
    if current_field is not None:
        if np.any(velocity != 0.0):
            raise InvalidArgumentError("give current or current_field, not both (a field holds its own speed)")
        velocity = _field_wind(current_field)
    if not water and np.any(velocity != 0.0):
        raise InvalidArgumentError("a current needs water: pass water=True or current=(0, 0, 0)")
    spec = mujoco.MjSpec.from_file(str(model_path(scene, drag, arm)))
    if not water:
        spec.option.density = 0.0
        spec.option.viscosity = 0.0
        for body in spec.bodies:
            if body.name in HYDRO_BODIES:
                body.mass = 0.0
                body.fullinertia = np.full(6, np.nan)  # nan = unset; diagonal below
                body.inertia = np.zeros(3)
                body.gravcomp = 0.0
            elif body.name == FISH_BODY:
                body.gravcomp = 0.0
    if not joint_limits:
        for joint in spec.joints:
            if joint.name in ARM_JOINTS:
                joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    if not contacts:
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    model = spec.compile()
    model.opt.wind[:] = velocity
    return model


@dataclass(frozen=True)
class ArmViews:
    """The arm's state in one MjData as views into it (basic slices: no copies, writing
    through a view writes the data). Bound once, they skip MuJoCo's per-access array building
    in a hot loop.

    Attributes:
        q: ``data.qpos`` of joint1..joint6 [rad] (6,).
        qd: ``data.qvel`` of joint1..joint6 [rad/s] (6,).
        ctrl: ``data.ctrl`` of actuator1..actuator6 [N m] (6,).
        jaw: ``data.qpos`` of the finger joints [rad] (2,), left then right.
    """

    q: np.ndarray
    qd: np.ndarray
    ctrl: np.ndarray
    jaw: np.ndarray


def _span(what: str, addresses: np.ndarray) -> slice:
    """``addresses`` as one slice, so that indexing with it gives a view.

    Raises:
        InvalidArgumentError: They are not consecutive (every bravo-sim model has them so).
    """
    start = int(addresses[0])
    if not np.array_equal(addresses, np.arange(start, start + len(addresses))):
        raise InvalidArgumentError(f"the {what} must be contiguous (as in every bravo-sim model), got {addresses}")
    return slice(start, start + len(addresses))


@dataclass(frozen=True)
class ArmIndex:
    """Indices of the arm's named elements in one model, resolved once.

    Attributes:
        qpos: qpos addresses of joint1..joint6.
        dof: dof addresses of joint1..joint6.
        jaw_qpos: qpos addresses of the finger joints.
        actuators: Actuator ids of actuator1..actuator6.
        jaw_actuator: Actuator id of the jaw servo.
        flange_site: Site id.
        tcp_site: Site id.
        link_bodies: Body ids of link1..link6, jaws.
        hydro_bodies: Body ids of the added-mass/buoyancy carriers (same order).
    """

    qpos: np.ndarray
    dof: np.ndarray
    jaw_qpos: np.ndarray
    actuators: np.ndarray
    jaw_actuator: int
    flange_site: int
    tcp_site: int
    link_bodies: np.ndarray
    hydro_bodies: np.ndarray

    @classmethod
    def of(cls, model: mujoco.MjModel) -> ArmIndex:
        """Resolve the indices in ``model``."""

        def ids(kind: mujoco.mjtObj, names: Sequence[str]) -> np.ndarray:
            out = []
            for name in names:
                i = mujoco.mj_name2id(model, kind, name)
                if i < 0:
                    raise UnknownNameError(kind.name.removeprefix("mjOBJ_").lower(), name, names)
                out.append(i)
            return np.array(out, dtype=int)

        joints = ids(mujoco.mjtObj.mjOBJ_JOINT, ARM_JOINTS)
        jaw_joints = ids(mujoco.mjtObj.mjOBJ_JOINT, JAW_JOINTS)
        return cls(
            qpos=model.jnt_qposadr[joints].copy(),
            dof=model.jnt_dofadr[joints].copy(),
            jaw_qpos=model.jnt_qposadr[jaw_joints].copy(),
            actuators=ids(mujoco.mjtObj.mjOBJ_ACTUATOR, ARM_ACTUATORS),
            jaw_actuator=int(ids(mujoco.mjtObj.mjOBJ_ACTUATOR, (JAW_ACTUATOR,))[0]),
            flange_site=int(ids(mujoco.mjtObj.mjOBJ_SITE, (FLANGE_SITE,))[0]),
            tcp_site=int(ids(mujoco.mjtObj.mjOBJ_SITE, (TCP_SITE,))[0]),
            link_bodies=ids(mujoco.mjtObj.mjOBJ_BODY, LINK_BODIES),
            hydro_bodies=ids(mujoco.mjtObj.mjOBJ_BODY, HYDRO_BODIES),
        )

    @property
    def dof_slice(self) -> slice:
        """joint1..joint6's dofs as one slice: views of any nv-sized array (``qvel``, ``qacc``,
        ``qfrc_inverse``, ``qfrc_fluid``, ...).

        Raises:
            InvalidArgumentError: The dofs are not contiguous.
        """
        return _span("arm's dofs", self.dof)

    def views(self, data: mujoco.MjData) -> ArmViews:
        """The arm's joint positions, velocities, controls and finger positions in ``data``,
        as views (:class:`ArmViews`).

        Raises:
            InvalidArgumentError: The arm's or the fingers' addresses are not contiguous.
        """
        return ArmViews(
            q=data.qpos[_span("arm's joints", self.qpos)],
            qd=data.qvel[self.dof_slice],
            ctrl=data.ctrl[_span("arm's actuators", self.actuators)],
            jaw=data.qpos[_span("finger joints", self.jaw_qpos)],
        )


@dataclass(frozen=True)
class Pose:
    """A rigid pose in the world frame.

    Attributes:
        position: [m] (3,).
        rotation: Rotation matrix (3, 3); columns are the frame's axes in the world.
    """

    position: np.ndarray
    rotation: np.ndarray


def _check_pair(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Data made for another model would be read at wrong addresses: refuse it."""
    own = data.model
    if own is not model and any(
        getattr(own, size) != getattr(model, size) for size in ("nq", "nv", "nu", "nbody", "nsite", "ngeom")
    ):
        raise InvalidArgumentError(
            f"this MjData belongs to another model ({own.nbody} bodies, {own.nsite} sites; the model given has "
            f"{model.nbody} bodies, {model.nsite} sites): pass the model it was made from"
        )


def site_pose(data: mujoco.MjData, site_id: int) -> Pose:
    """Pose of a site as of the last forward kinematics (copies)."""
    if not 0 <= site_id < data.site_xpos.shape[0]:
        raise InvalidArgumentError(f"site id {site_id} out of range: this data has {data.site_xpos.shape[0]} sites")
    return Pose(data.site_xpos[site_id].copy(), data.site_xmat[site_id].reshape(3, 3).copy())


def flange_pose(model: mujoco.MjModel, data: mujoco.MjData) -> Pose:
    """Pose of DH frame 6 (the wrist flange) as of the last forward kinematics."""
    _check_pair(model, data)
    return site_pose(data, model.site(FLANGE_SITE).id)


def tcp_pose(model: mujoco.MjModel, data: mujoco.MjData) -> Pose:
    """Pose of the tool centre point as of the last forward kinematics.

    Raises:
        InvalidArgumentError: ``data`` was made for another model.
    """
    _check_pair(model, data)
    return site_pose(data, model.site(TCP_SITE).id)


def moving_mass(model: mujoco.MjModel) -> float:
    """Mass moved by the joints, links 1..6 + jaws + fingers, without the carriers [kg]."""
    names = LINK_BODIES + FINGER_BODIES
    return float(sum(model.body(name).mass[0] for name in names))


def displaced_volume(model: mujoco.MjModel) -> float:
    """Volume whose buoyancy acts on the moving bodies [m^3] (zero without water).

    Read back from the carriers: buoyancy (gravcomp - 1) m g = rho g V.
    """
    rho = model.opt.density
    if rho == 0.0:
        return 0.0
    total = 0.0
    for name in HYDRO_BODIES:
        body = model.body(name).id
        total += (model.body_gravcomp[body] - 1.0) * model.body_mass[body] / rho
    return float(total)
