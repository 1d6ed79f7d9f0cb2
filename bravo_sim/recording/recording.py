"""What a run records, in buffers allocated before it starts.

In the control loop :meth:`Recorder.record` copies the state (qpos, qvel, ctrl, the
controller's unsaturated torque, the current) every log tick: a few array copies, no
allocation. Everything else (body poses, tool pose, the water's forces split three ways) is
a function of that state, and :meth:`Recorder.finish` reconstructs it afterwards with one
``mj_forward`` per tick on a scratch MjData, exactly as the simulation saw it
(:class:`TickReconstructor`, which the live view uses tick by tick too).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import mujoco
import numpy as np

from bravo_sim.planning.collision import ARM_BODIES
from bravo_sim.model import ArmIndex
from bravo_sim.water.forces import HydroForceProbe

_RAW = ("time", "qpos", "qvel", "ctrl", "tau_cmd", "current", "q_ref", "qd_ref")
_DERIVED = ("body_pos", "body_quat", "tcp_pos", "tcp_quat", "drag", "buoyancy", "added_mass", "unintended_contact")


@dataclass
class Recording:
    """Per-tick arrays of one run; ``count`` ticks are valid. Units: [s], [m], [rad],
    [rad/s], [N m], [m/s]; quaternions (w, x, y, z).

    Raw (copied in the loop): time, qpos, qvel, ctrl, tau_cmd (the controller's unsaturated
    torque), current. Derived (by :meth:`Recorder.finish`): q_ref, qd_ref, body_pos,
    body_quat, tcp_pos, tcp_quat, tcp_ref_pos, tcp_ref_quat, drag, buoyancy, added_mass,
    unintended_contact (deepest arm contact other than with the fish [m]).

    With a current field (:class:`bravo_sim.FieldForcing`) ``current`` is the flow at the tcp,
    and two more raw arrays hold what the plant was given: ``wind`` (MuJoCo's, the flow at
    the arm's base) [m/s] and ``applied`` (the local correction, ``qfrc_applied``) [N m]; the
    correction is part of ``drag``. Without one both are None and ``current`` is the wind.
    """

    time: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    tau_cmd: np.ndarray
    current: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    body_pos: np.ndarray
    body_quat: np.ndarray
    tcp_pos: np.ndarray
    tcp_quat: np.ndarray
    tcp_ref_pos: np.ndarray
    tcp_ref_quat: np.ndarray
    drag: np.ndarray
    buoyancy: np.ndarray
    added_mass: np.ndarray
    unintended_contact: np.ndarray
    arm_qpos: np.ndarray
    arm_dof: np.ndarray
    arm_actuators: np.ndarray
    jaw_qpos: int
    count: int = 0
    events: list[tuple[float, str]] = field(default_factory=list)
    wind: np.ndarray | None = None
    applied: np.ndarray | None = None

    @property
    def q(self) -> np.ndarray:
        """Arm joint angles (count, 6) [rad]."""
        return self.qpos[: self.count, self.arm_qpos]

    @property
    def qd(self) -> np.ndarray:
        """Arm joint velocities (count, 6) [rad/s]."""
        return self.qvel[: self.count, self.arm_dof]

    @property
    def tau_applied(self) -> np.ndarray:
        """Motor torques applied (count, 6) [N m]."""
        return self.ctrl[: self.count, self.arm_actuators]

    @property
    def jaw_opening(self) -> np.ndarray:
        """Left finger angle (count,) [rad]."""
        return self.qpos[: self.count, self.jaw_qpos]

    def view(self) -> Recording:
        """The valid part (no copies)."""
        n = self.count
        arrays = {name: getattr(self, name)[:n] for name in (*_RAW, *_DERIVED, "tcp_ref_pos", "tcp_ref_quat")}
        return Recording(
            **arrays,
            wind=None if self.wind is None else self.wind[:n],
            applied=None if self.applied is None else self.applied[:n],
            arm_qpos=self.arm_qpos,
            arm_dof=self.arm_dof,
            arm_actuators=self.arm_actuators,
            jaw_qpos=self.jaw_qpos,
            count=n,
            events=list(self.events),
        )


class TickReconstructor:
    """Fills a tick's derived arrays from its raw state, on its own copy of the model.

    Per tick: one ``mj_forward`` and the hydro split (:class:`HydroForceProbe`); the copy
    takes the tick's current, so the plant is never touched.

    Args:
        model: The plant (copied here, with its options as they are now).
        index: Its :class:`ArmIndex`.
        intended_contact_bodies: Body ids whose contacts with the arm are intended (the fish).
    """

    def __init__(self, model: mujoco.MjModel, index: ArmIndex, intended_contact_bodies=()):
        self.model = copy.deepcopy(model)
        self.index = index
        self.data = mujoco.MjData(self.model)
        self.probe = HydroForceProbe(self.model, index)
        arm = np.zeros(model.nbody, bool)
        arm[[model.body(name).id for name in ARM_BODIES]] = True
        intended = np.zeros(model.nbody, bool)
        intended[list(intended_contact_bodies)] = True
        arm, intended = arm[model.geom_bodyid], intended[model.geom_bodyid]
        # Geom pairs whose contact is unintended: a set lookup per contact is cheaper here than
        # numpy masks (a tick has one to a few contacts).
        table = (arm[:, None] | arm[None, :]) & ~(intended[:, None] | intended[None, :])
        self._unintended_pairs = set(zip(*(axis.tolist() for axis in np.nonzero(table))))
        d = self.data
        # Views fetched once: every attribute access of MjData builds a new array.
        self._state = (d.qpos, d.qvel, d.ctrl, self.model.opt.wind)
        # Flat, for mju_copy; views still (the arrays are contiguous).
        self._poses = (d.xpos.reshape(-1), d.xquat.reshape(-1), d.site_xpos[index.tcp_site], d.site_xmat[index.tcp_site])
        self._split = self.probe.bind(d)
        self._applied, self._arm = d.qfrc_applied, index.dof_slice

    def __call__(self, rec: Recording, start: int = 0, stop: int | None = None) -> None:
        """Reconstruct ticks ``start`` to ``stop`` (default: all valid) of ``rec``: raw arrays
        in, derived arrays out."""
        m, d, split = self.model, self.data, self._split
        qpos, qvel, ctrl, wind = self._state
        xpos, xquat, tcp_pos, tcp_mat = self._poses
        unintended_pairs = self._unintended_pairs
        copy_, forward, mat2quat = mujoco.mju_copy, mujoco.mj_forward, mujoco.mju_mat2Quat
        rows = slice(start, rec.count if stop is None else stop)
        if rec.applied is not None:
            self._field_ticks(rec, rows)
            return
        # zip walks the rows in C; indexing each array per tick would cost more than the copies.
        ticks = zip(
            rec.time[rows].tolist(), rec.qpos[rows], rec.qvel[rows], rec.ctrl[rows], rec.current[rows],
            rec.body_pos[rows].reshape(-1, xpos.size), rec.body_quat[rows].reshape(-1, xquat.size), rec.tcp_pos[rows], rec.tcp_quat[rows],
            rec.drag[rows], rec.buoyancy[rows], rec.added_mass[rows], range(rows.start, rows.stop),
        )  # fmt: skip
        for t, q, qd, u, current, body_pos, body_quat, tool_pos, tool_quat, drag, buoyancy, added, k in ticks:
            copy_(qpos, q)
            copy_(qvel, qd)
            copy_(ctrl, u)
            copy_(wind, current)
            d.time = t
            forward(m, d)
            copy_(body_pos, xpos)
            copy_(body_quat, xquat)
            copy_(tool_pos, tcp_pos)
            mat2quat(tool_quat, tcp_mat)
            split(drag, buoyancy, added)
            deepest = 0.0
            if d.ncon:
                contact = d.contact
                for pair, dist in zip(zip(contact.geom1.tolist(), contact.geom2.tolist()), contact.dist.tolist()):
                    if -dist > deepest and pair in unintended_pairs:
                        deepest = -dist
            rec.unintended_contact[k] = deepest


    def _field_ticks(self, rec: Recording, rows: slice) -> None:
        """The ticks of a run in a current field: the wind and the local correction as the
        plant had them (its flow at the tcp stays as recorded); the correction joins the drag."""
        m, d, split, (qpos, qvel, ctrl, wind), applied = self.model, self.data, self._split, self._state, self._applied
        xpos, xquat, tcp_pos, tcp_mat = self._poses
        copy_ = mujoco.mju_copy
        for k in range(rows.start, rows.stop):
            copy_(qpos, rec.qpos[k])
            copy_(qvel, rec.qvel[k])
            copy_(ctrl, rec.ctrl[k])
            copy_(wind, rec.wind[k])
            copy_(applied, rec.applied[k])
            d.time = rec.time[k]
            mujoco.mj_forward(m, d)
            copy_(rec.body_pos[k].reshape(-1), xpos)
            copy_(rec.body_quat[k].reshape(-1), xquat)
            copy_(rec.tcp_pos[k], tcp_pos)
            mujoco.mju_mat2Quat(rec.tcp_quat[k], tcp_mat)
            split(rec.drag[k], rec.buoyancy[k], rec.added_mass[k])
            rec.drag[k] += rec.applied[k][self._arm]
            rec.unintended_contact[k] = self._deepest(d)

    def _deepest(self, d: mujoco.MjData) -> float:
        """The deepest unintended contact of the arm [m] (0: none)."""
        deepest = 0.0
        if d.ncon:
            contact = d.contact
            for pair, dist in zip(zip(contact.geom1.tolist(), contact.geom2.tolist()), contact.dist.tolist()):
                if -dist > deepest and pair in self._unintended_pairs:
                    deepest = -dist
        return deepest


class Recorder:
    """Records a running simulation.

    Args:
        model: The plant.
        index: Its :class:`ArmIndex`.
        ticks: Capacity.
        intended_contact_bodies: Body ids whose contacts with the arm are intended (the fish).
        forcing: The plant's :class:`bravo_sim.FieldForcing`, if it is in a current field; its
            first site must be the tcp (whose flow is recorded as ``current``).
    """

    def __init__(self, model: mujoco.MjModel, index: ArmIndex, ticks: int, intended_contact_bodies=(), forcing=None):
        self.model = model
        self.index = index
        z = np.zeros
        self.recording = Recording(
            time=z(ticks),
            qpos=z((ticks, model.nq)),
            qvel=z((ticks, model.nv)),
            ctrl=z((ticks, model.nu)),
            tau_cmd=z((ticks, 6)),
            current=z((ticks, 3)),
            q_ref=z((ticks, 6)),
            qd_ref=z((ticks, 6)),
            body_pos=z((ticks, model.nbody, 3)),
            body_quat=z((ticks, model.nbody, 4)),
            tcp_pos=z((ticks, 3)),
            tcp_quat=z((ticks, 4)),
            tcp_ref_pos=z((ticks, 3)),
            tcp_ref_quat=z((ticks, 4)),
            drag=z((ticks, 6)),
            buoyancy=z((ticks, 6)),
            added_mass=z((ticks, 6)),
            unintended_contact=z(ticks),
            arm_qpos=index.qpos.copy(),
            arm_dof=index.dof.copy(),
            arm_actuators=index.actuators.copy(),
            jaw_qpos=int(index.jaw_qpos[0]),
        )
        self._intended_contact_bodies = tuple(intended_contact_bodies)
        rec = self.recording
        # Row views made once, so that recording a tick allocates nothing.
        self._rows = list(zip(rec.qpos, rec.qvel, rec.ctrl, rec.tau_cmd, rec.current))
        self._current = model.opt.wind
        if forcing is not None:
            rec.wind, rec.applied = z((ticks, 3)), z((ticks, model.nv))
            self._field_rows = list(zip(rec.wind, rec.applied))
            self._current = forcing.site_flow[0]
            self.record = self._record_in_field

    def record(self, data: mujoco.MjData, tau_cmd: np.ndarray) -> None:
        """Copy one tick (call just before ``mj_step``, with the controls already set)."""
        rec = self.recording
        k = rec.count
        if k >= len(rec.time):
            return
        rec.time[k] = data.time
        qpos, qvel, ctrl, tau, current = self._rows[k]
        mujoco.mju_copy(qpos, data.qpos)
        mujoco.mju_copy(qvel, data.qvel)
        mujoco.mju_copy(ctrl, data.ctrl)
        mujoco.mju_copy(tau, tau_cmd)
        mujoco.mju_copy(current, self.model.opt.wind)
        rec.count = k + 1

    def _record_in_field(self, data: mujoco.MjData, tau_cmd: np.ndarray) -> None:
        """:meth:`record` in a current field: the tcp's flow as the current, the wind and the
        local correction beside it."""
        rec = self.recording
        k = rec.count
        if k >= len(rec.time):
            return
        rec.time[k] = data.time
        qpos, qvel, ctrl, tau, current = self._rows[k]
        wind, applied = self._field_rows[k]
        mujoco.mju_copy(qpos, data.qpos)
        mujoco.mju_copy(qvel, data.qvel)
        mujoco.mju_copy(ctrl, data.ctrl)
        mujoco.mju_copy(tau, tau_cmd)
        mujoco.mju_copy(current, self._current)
        mujoco.mju_copy(wind, self.model.opt.wind)
        mujoco.mju_copy(applied, data.qfrc_applied)
        rec.count = k + 1

    def finish(
        self,
        tcp_reference: tuple[np.ndarray, np.ndarray] | None = None,
        joint_reference: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Recording:
        """Reconstruct the derived arrays; returns the valid view.

        Args:
            tcp_reference: Desired tool (positions (n, 3), quaternions (n, 4)) at the ticks.
            joint_reference: (q_ref, qd_ref) at the ticks (n, 6) each.
        """
        rec = self.recording
        if joint_reference is not None:
            n = rec.count
            rec.q_ref[:n] = joint_reference[0][:n]
            rec.qd_ref[:n] = joint_reference[1][:n]
        TickReconstructor(self.model, self.index, self._intended_contact_bodies)(rec)
        if tcp_reference is not None:
            n = rec.count
            rec.tcp_ref_pos[:n] = tcp_reference[0][:n]
            rec.tcp_ref_quat[:n] = tcp_reference[1][:n]
        return rec.view()
