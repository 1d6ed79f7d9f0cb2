"""The Foxglove messages of a recording, encoded in batches; shared by the log and the live view.

Per tick a run sends the same messages with new numbers in them: the transforms of the moving
bodies, two poses, two joint-state sets, three small JSON objects. Building them as protobuf
objects in Python cost ~75 % of writing a log, so they come from the byte templates of
:mod:`bravo_sim.recording.wire_templates`, filled for all ticks at once.

Bodies without joints (the base, the vehicle, the jaws and the ``*_hydro`` carriers) never
move relative to their parent: their transforms go once on ``/tf_static`` (parent -> child,
from ``body_pos``/``body_quat``), and ``/tf`` carries world -> body for the moving ones only.
A separate topic, not one early ``/tf`` message, because a viewer that seeks fetches the
latest message of each topic, which would drop the static transforms after the first tick.
"""

from __future__ import annotations

import math
from functools import cache

import mujoco
import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.JointStates_pb2 import JointStates
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.timestamp_pb2 import Timestamp

from bravo_sim.errors import BravoSimError
from bravo_sim.model import ARM_JOINTS
from bravo_sim.recording.recording import Recording
from bravo_sim.recording.wire_templates import F64, STAMP, JsonTemplate, MessageTemplate, json_bytes, stamp_bytes

WORLD_FRAME = "world"
PROTOBUF_TOPICS = {
    "/tf": FrameTransforms,
    "/tf_static": FrameTransforms,
    "/scene": SceneUpdate,
    "/tool/actual": PoseInFrame,
    "/tool/desired": PoseInFrame,
    "/joints/actual": JointStates,
    "/joints/desired": JointStates,
}
JSON_TOPICS = ("/tracking_error", "/hydro", "/current", "/events", "/metrics")
TOPICS = tuple(PROTOBUF_TOPICS) + JSON_TOPICS
"""Every topic a bravo-sim log (and the live view) carries."""
JSON_SCHEMA = ("bravo_sim.Json", "jsonschema", b'{"type": "object"}')
"""(name, encoding, data) of the JSON topics' schema."""

DRAWN_GEOM_GROUPS = (0, 1, 2)
"""MuJoCo geom groups drawn in the scene (arm visuals are group 2, tank geoms 0 and 2)."""

_XYZW = [1, 2, 3, 0]  # MuJoCo quaternions are (w, x, y, z); Foxglove's fields x, y, z, w


# --- the scene and the frames -----------------------------------------------------------------


def _stamp(nanos: int) -> Timestamp:
    ts = Timestamp()
    ts.seconds, ts.nanos = divmod(nanos, 1_000_000_000)
    return ts


def time_ns(seconds: float) -> int:
    """Simulation time [s] as a message time [ns]."""
    return int(round(seconds * 1e9))


def _pose(position: np.ndarray, quat_wxyz: np.ndarray) -> Pose:
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in position)
    w, x, y, z = (float(v) for v in quat_wxyz)
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = x, y, z, w
    return pose


def _color(rgba: np.ndarray) -> Color:
    return Color(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))


def body_frame(model: mujoco.MjModel, body: int) -> str:
    """Foxglove frame id of a body (its name; the world body is ``world``)."""
    return WORLD_FRAME if body == 0 else model.body(body).name


def fixed_bodies(model: mujoco.MjModel) -> np.ndarray:
    """Bodies rigidly attached to their parent (no joints, not mocap), world excluded."""
    return np.flatnonzero((model.body_jntnum == 0) & (model.body_mocapid < 0) & (np.arange(model.nbody) > 0))


def scene_update(model: mujoco.MjModel, time: float = 0.0, field=None) -> SceneUpdate:
    """Entities drawing every visible geom, frame-locked to its body, and a current ``field``'s
    arrows (entity ``current_field``, world frame; :mod:`bravo_sim.recording.field_scene`) if given."""
    update = SceneUpdate()
    if field is not None:
        from bravo_sim.recording.field_scene import fill_field_entity

        arrows = update.entities.add()
        arrows.timestamp.CopyFrom(_stamp(time_ns(time)))
        arrows.id = "current_field"
        fill_field_entity(arrows, field, WORLD_FRAME)
    entities: dict[int, SceneEntity] = {}
    for geom in range(model.ngeom):
        if model.geom_group[geom] not in DRAWN_GEOM_GROUPS or model.geom_rgba[geom, 3] == 0:
            continue
        body = int(model.geom_bodyid[geom])
        entity = entities.get(body)
        if entity is None:
            entity = update.entities.add()
            entity.timestamp.CopyFrom(_stamp(time_ns(time)))
            entity.frame_id = body_frame(model, body)
            entity.id = f"body/{entity.frame_id}"
            entity.frame_locked = True
            entities[body] = entity
        material = model.geom_matid[geom]
        rgba = model.mat_rgba[material] if material >= 0 else model.geom_rgba[geom]
        size, kind = model.geom_size[geom], int(model.geom_type[geom])
        pose = _pose(model.geom_pos[geom], model.geom_quat[geom])
        if kind == int(mujoco.mjtGeom.mjGEOM_BOX):
            prim = entity.cubes.add(pose=pose, color=_color(rgba))
            prim.size.x, prim.size.y, prim.size.z = (2 * float(v) for v in size)
        elif kind in (int(mujoco.mjtGeom.mjGEOM_CYLINDER), int(mujoco.mjtGeom.mjGEOM_CAPSULE)):
            prim = entity.cylinders.add(pose=pose, color=_color(rgba))
            prim.size.x = prim.size.y = 2 * float(size[0])
            prim.size.z = 2 * float(size[1])
            if kind == int(mujoco.mjtGeom.mjGEOM_CAPSULE):
                axis = np.zeros(3)
                mujoco.mju_rotVecQuat(axis, np.array([0.0, 0.0, float(size[1])]), model.geom_quat[geom])
                for sign in (1.0, -1.0):
                    cap = entity.spheres.add(pose=_pose(model.geom_pos[geom] + sign * axis, model.geom_quat[geom]), color=_color(rgba))
                    cap.size.x = cap.size.y = cap.size.z = 2 * float(size[0])
        elif kind in (int(mujoco.mjtGeom.mjGEOM_SPHERE), int(mujoco.mjtGeom.mjGEOM_ELLIPSOID)):
            prim = entity.spheres.add(pose=pose, color=_color(rgba))
            semi = size if kind == int(mujoco.mjtGeom.mjGEOM_ELLIPSOID) else np.full(3, size[0])
            prim.size.x, prim.size.y, prim.size.z = (2 * float(v) for v in semi)
    return update


def static_transforms(model: mujoco.MjModel, time: float = 0.0) -> FrameTransforms:
    """Parent -> child of every body in :func:`fixed_bodies`, from the model."""
    msg = FrameTransforms()
    for body in fixed_bodies(model).tolist():
        p, (w, x, y, z) = model.body_pos[body].tolist(), model.body_quat[body].tolist()
        transform = msg.transforms.add(parent_frame_id=body_frame(model, int(model.body_parentid[body])), child_frame_id=body_frame(model, body))
        transform.timestamp.CopyFrom(_stamp(time_ns(time)))
        transform.translation.x, transform.translation.y, transform.translation.z = p
        transform.rotation.x, transform.rotation.y, transform.rotation.z, transform.rotation.w = x, y, z, w
    return msg


def _rows(values: np.ndarray) -> np.ndarray:
    """``values`` as (ticks, everything else): ``reshape(n, -1)`` cannot infer the width of
    no ticks (a run that diverged before its first tick)."""
    return values.reshape(len(values), math.prod(values.shape[1:]))


_VECTOR = {"x": F64, "y": F64, "z": F64}
_QUATERNION = {"x": F64, "y": F64, "z": F64, "w": F64}


class TickEncoder:
    """Encodes a recording's ticks, and the messages sent once, for one model.

    Args:
        model: The plant whose recording is encoded.
    """

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        fixed = set(fixed_bodies(model).tolist())
        self.moving = np.array([b for b in range(1, model.nbody) if b not in fixed], int)
        """Bodies whose world transform goes on ``/tf`` every tick."""
        self._tf = MessageTemplate(FrameTransforms, {"transforms": [
            {"timestamp": STAMP, "parent_frame_id": WORLD_FRAME, "child_frame_id": body_frame(model, b),
             "translation": _VECTOR, "rotation": _QUATERNION}
            for b in self.moving.tolist()
        ]})  # fmt: skip
        self._pose = MessageTemplate(PoseInFrame, {"timestamp": STAMP, "frame_id": WORLD_FRAME,
                                                   "pose": {"position": _VECTOR, "orientation": _QUATERNION}})  # fmt: skip
        self._joints = MessageTemplate(JointStates, {"timestamp": STAMP, "joints": [
            {"name": name, "position": F64, "velocity": F64, "effort": F64} for name in ARM_JOINTS
        ]})  # fmt: skip
        self._tracking = JsonTemplate((("tcp_error_mm", None), ("joint_error_rad", 6)))
        self._hydro = JsonTemplate((("drag", 6), ("buoyancy", 6), ("added_mass", 6)))
        self._current = JsonTemplate((("velocity", 3), ("speed", None)))

    def once(self, time: float, field=None) -> list[tuple[str, bytes]]:
        """(topic, payload) of the messages sent once, at ``time`` [s]: the scene (with a
        current ``field``'s arrows, if given), static frames."""
        return [
            ("/scene", scene_update(self.model, time, field).SerializeToString()),
            ("/tf_static", static_transforms(self.model, time).SerializeToString()),
        ]

    def ticks(self, rec: Recording) -> tuple[list[int], list[tuple[str, list[bytes]]]]:
        """Every per-tick message of ``rec`` (a valid view, derived arrays filled).

        Returns:
            The ticks' times [ns], and (topic, one payload per tick) in sending order.
        """
        nanos = [time_ns(t) for t in rec.time.tolist()]
        stamps = [stamp_bytes(t) for t in nanos]
        moving = self.moving
        tf = np.concatenate([rec.body_pos[:, moving], rec.body_quat[:, moving][..., _XYZW]], axis=2)
        tool = np.hstack([rec.tcp_pos, rec.tcp_quat[:, _XYZW]])
        tool_ref = np.hstack([rec.tcp_ref_pos, rec.tcp_ref_quat[:, _XYZW]])
        q, qd, tau = rec.q, rec.qd, rec.tau_applied  # each a gather: take them once
        tcp_error = 1e3 * np.linalg.norm(rec.tcp_pos - rec.tcp_ref_pos, axis=1)
        speed = np.linalg.norm(rec.current, axis=1)
        return nanos, [
            ("/tf", self._tf.encode(stamps, _rows(tf))),
            ("/tool/actual", self._pose.encode(stamps, tool)),
            ("/tool/desired", self._pose.encode(stamps, tool_ref)),
            ("/joints/actual", self._joints.encode(stamps, _rows(np.stack([q, qd, tau], axis=2)))),
            ("/joints/desired", self._joints.encode(stamps, _rows(np.stack([rec.q_ref, rec.qd_ref, rec.tau_cmd], axis=2)))),
            ("/tracking_error", self._tracking.encode(np.column_stack([tcp_error, rec.q_ref - q]))),
            ("/hydro", self._hydro.encode(np.hstack([rec.drag, rec.buoyancy, rec.added_mass]))),
            ("/current", self._current.encode(np.column_stack([rec.current, speed]))),
        ]

    @staticmethod
    def event(text: str) -> bytes:
        """Payload of an ``/events`` message."""
        return json_bytes({"event": text}, "an event")


# --- channels ---------------------------------------------------------------------------------


def foxglove_sdk():
    """The ``foxglove`` package (foxglove-sdk).

    Raises:
        BravoSimError: If it is not installed.
    """
    try:
        import foxglove
        import foxglove.mcap  # noqa: F401
    except ImportError as exc:
        raise BravoSimError(
            "foxglove-sdk, a bravo-sim dependency that writes logs and serves the live view, is missing: "
            f"pip install 'foxglove-sdk>=0.30,<0.31' (import failed: {exc})"
        ) from exc
    return foxglove


@cache
def _descriptor_set(message_type) -> bytes:
    from mcap_protobuf.schema import build_file_descriptor_set

    return build_file_descriptor_set(message_type).SerializeToString()


def open_channels(context) -> dict[str, object]:
    """Create every topic's channel on a foxglove-sdk Context, in :data:`TOPICS` order.

    Returns:
        Topic -> ``foxglove.Channel``.
    """
    fg = foxglove_sdk()
    channels = {}
    for topic, message_type in PROTOBUF_TOPICS.items():
        schema = fg.Schema(name=message_type.DESCRIPTOR.full_name, encoding="protobuf", data=_descriptor_set(message_type))
        channels[topic] = fg.Channel(topic, schema=schema, message_encoding="protobuf", context=context)
    name, encoding, data = JSON_SCHEMA
    for topic in JSON_TOPICS:
        channels[topic] = fg.Channel(topic, schema=fg.Schema(name=name, encoding=encoding, data=data), message_encoding="json", context=context)
    return channels

