"""The arm's own end-effector commands: KM_END_POS (a tcp pose), KM_END_VEL and KM_END_VEL_LOCAL
(a tcp velocity in the base frame, or in the tool's own).

Reach's protocol (Tables 14-16) sends them to the base computer (device 0x0E), the pose and
the global velocity in "the base frame", the local velocity in "the end-effector frame", and
names no point on the end effector. Assumed here [A]:

* the base frame is the model's world frame, where the arm stands: for the 2020 arm that is
  Reach's URDF ``base_link`` (the bottom of the base housing, z up along joint 1's axis; the
  model's body ``base_link`` sits there unrotated); for the MKII it is the same mount frame,
  z up along joint 1's axis (its body ``base_link`` is the sheet's DH frame 0, turned upside
  down: see models/README.md sections 3 and 9);
* the end effector is the model's ``tcp`` site (:data:`bravo_sim.model.TCP_SITE`), and its frame
  the site's (x along the jaws: the tool axis);
* the Euler angles [yaw, pitch, roll] are extrinsic about the base's z, y, x axes:
  ``R = Rz(yaw) Ry(pitch) Rx(roll)``.

On the wire positions are [mm] and velocities [mm/s] (the protocol's); inside, [m], [m/s]; angles
[rad], rates [rad/s]. KM_END_POS is solved by the project's IK (mink, within the joint limits) in
a thread of its own (:class:`PoseSolver`: the protocol's stays fast), from several seeds in turn
within :data:`SOLVE_BUDGET` (:meth:`EndPose.seeds`: the current joints first), and becomes six
position setpoints (the servos' profiled loop moves the arm). KM_END_VEL and KM_END_VEL_LOCAL
become joint velocities each control step by a damped least-squares Jacobian (the local twist
turned into the base frame by the tcp's rotation at that step), through the servos' velocity
mode: all six rates scaled down together when one would pass its velocity limit (the tcp keeps
its direction), a joint stopping at its position limits.
"""

from __future__ import annotations

import math
import threading
import time
from collections import Counter
from collections.abc import Iterator

import mujoco
import numpy as np

from bravo_sim.arm.arms import arm_parameters
from bravo_sim.controllers.servo import ServoBank
from bravo_sim.errors import BravoSimError, InvalidArgumentError, UnreachableTargetError
from bravo_sim.model import ARM_JOINTS, TCP_SITE, load_model
from bravo_sim.planning.ik import InverseKinematics, ToolTarget
from bravo_sim.reach.ids import DeviceID
from bravo_sim.tasks.serve.session_log import ProtocolLog
from bravo_sim.tasks.serve.shared import Command, CommandQueue, Snapshot
from bravo_sim.tasks.serve.units import DeviceUnits

MM = 1e-3
"""[m/mm] The protocol's lengths."""
DAMPING = 0.02
"""[m] The damped least-squares lambda: ``qd = J^T (J J^T + lambda^2 I)^-1 v``. Far from a
singularity (J's smallest singular value >> lambda) the tcp follows ``v`` to within
(lambda/sigma)^2; near one the joint rates stay bounded (at most |v| / (2 lambda)) [A]."""
LIMIT_MARGIN = 0.01
"""[rad] Within this of a position limit, a joint does not run further towards it."""
JOINTS = len(ARM_JOINTS)
SOLVE_BUDGET = 0.3
"""[s] Wall time a KM_END_POS may spend on seeds: one more is tried while it lasts (a solve takes
up to ~30 ms here; a reachable pose is found within the first few seeds, an unreachable one is
refused after this)."""
SPREAD_SEEDS = 12
"""Fixed configurations spread over the joint ranges that :meth:`EndPose.seeds` adds [A]."""
SPREAD_SEED = 16
"""The random generator's seed that draws them (the same every session)."""


def euler_to_matrix(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` (extrinsic x, y, z) [rad] -> a rotation matrix (3, 3)."""
    cy, sy, cp, sp, cr, sr = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch), math.cos(roll), math.sin(roll)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def matrix_to_euler(rotation: np.ndarray) -> tuple[float, float, float]:
    """The inverse of :func:`euler_to_matrix`: (yaw, pitch, roll) [rad], pitch in [-pi/2, pi/2]."""
    r = rotation
    pitch = math.asin(max(-1.0, min(1.0, -float(r[2, 0]))))
    return math.atan2(float(r[1, 0]), float(r[0, 0])), pitch, math.atan2(float(r[2, 1]), float(r[2, 2]))


class EndPose:
    """KM_END_POS: a pose's joints by IK, and the tcp's pose at given joints.

    Args:
        arm: The arm's name (:data:`bravo_sim.names.ARM_NAMES`).
        units: Its devices' units (:class:`~bravo_sim.tasks.serve.units.DeviceUnits`).
    """

    def __init__(self, arm: str, units: DeviceUnits):
        model = load_model(scene="arm", water=False, arm=arm)
        self.ik = InverseKinematics(model)
        self.units = units
        ids = [model.joint(n).id for n in ARM_JOINTS]
        self.lower, self.upper = model.jnt_range[ids, 0].copy(), model.jnt_range[ids, 1].copy()
        self.stowed = np.array(arm_parameters(arm).stowed_pose)
        span = np.random.default_rng(SPREAD_SEED).uniform(size=(SPREAD_SEEDS, JOINTS))
        self.spread = self.lower + span * (self.upper - self.lower)
        # Which way q1 turns the tcp about the base's z (the MKII's joint 1 may run either way).
        ahead = self._azimuth(self.stowed + np.r_[0.1, np.zeros(JOINTS - 1)])
        self._sense = math.copysign(1.0, _wrap(ahead - self._azimuth(self.stowed)))

    def model_joints(self, readings: np.ndarray) -> np.ndarray:
        """q1..q6 [rad] from the seven devices' position readings (device order)."""
        u = self.units
        return (u.model_scale * readings + u.model_offset)[:0:-1]

    def readings(self, q: np.ndarray) -> np.ndarray:
        """The position readings of devices 0x02..0x07 (6,) for joints ``q`` [rad]."""
        u = self.units
        return (np.asarray(q)[::-1] - u.model_offset[1:]) / u.model_scale[1:]

    def seeds(self, position: np.ndarray, current: np.ndarray) -> Iterator[np.ndarray]:
        """Where the IK starts, in turn: the current joints, the stowed pose, then each of these
        and of :data:`SPREAD_SEEDS` fixed configurations turned at the base (q1) so that the tcp
        lies in the target's direction from the base's axis (``position`` [m])."""
        yield current
        yield self.stowed
        for q in (current, self.stowed, *self.spread):
            yield self._aimed(q, position)

    def _azimuth(self, q: np.ndarray) -> float:
        x, y, _ = self.ik.tcp_pose(q)[0]
        return math.atan2(y, x)

    def _aimed(self, q: np.ndarray, position: np.ndarray) -> np.ndarray:
        aimed = np.array(q, dtype=float)
        turn = self._sense * _wrap(math.atan2(position[1], position[0]) - self._azimuth(q))
        q1 = aimed[0] + turn
        for shift in (0.0, 2.0 * math.pi, -2.0 * math.pi):  # the turn within joint 1's range, if one is
            if self.lower[0] <= q1 + shift <= self.upper[0]:
                q1 += shift
                break
        aimed[0] = min(max(q1, self.lower[0]), self.upper[0])
        return aimed

    def joints(self, pose: tuple[float, ...], current: np.ndarray, budget: float = SOLVE_BUDGET) -> np.ndarray:
        """Joint angles q1..q6 [rad] putting the tcp at ``pose`` (the wire's [X, Y, Z] [mm],
        [yaw, pitch, roll] [rad]), solved from :meth:`seeds` (``current``: the joints now [rad])
        until one converges or ``budget`` [s] of wall time is spent.

        Raises:
            InvalidArgumentError: A value not finite.
            UnreachableTargetError: No seed reached it within the joint limits (the last one's message).
        """
        x, y, z, yaw, pitch, roll = pose
        if not all(math.isfinite(v) for v in pose):
            raise InvalidArgumentError(f"KM_END_POS must be 6 finite numbers ([mm], [rad]), got {list(pose)}")
        target = ToolTarget(np.array([x, y, z]) * MM, euler_to_matrix(yaw, pitch, roll))
        ends, failure = time.perf_counter() + budget, None
        for seed in self.seeds(target.position, np.asarray(current, dtype=float)):
            try:
                return self.ik.solve(target, seed)
            except UnreachableTargetError as exc:
                failure = exc
            if time.perf_counter() > ends:
                break
        raise failure

    def pose(self, q: np.ndarray) -> tuple[float, ...]:
        """The tcp's pose at joints ``q`` [rad] in the wire's form ([mm], [rad])."""
        position, rotation = self.ik.tcp_pose(q)
        return (*(float(v) / MM for v in position), *matrix_to_euler(rotation))


def _wrap(angle: float) -> float:
    """``angle`` [rad] into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class PoseSolver:
    """KM_END_POS solved in a thread of its own, so that the protocol's thread answers at once.

    The latest pose asked is solved (one asked before it and not yet started is dropped); its six
    position setpoints are queued for the physics unless a newer command to the arm came
    meanwhile (:meth:`supersede`: the newer command wins, as it would had the pose been solved
    at once). A pose out of reach, or whose joints fall outside the position limits now, is
    refused (counted in :attr:`refused`, noted in the log) and nothing moves.

    Args:
        end_pose: The kinematics.
        snapshot: The state the physics publishes (the joints' position limits).
        commands: Where the setpoints go.
        log: Where a refusal is noted (the session log's ``/protocol``), or None.

    Attributes (written by its thread only):
        queued: Position setpoints queued.
        refused: Poses refused, by reason (``unreachable``, ``outside limits``).
        superseded: Solutions dropped for a newer command.
    """

    def __init__(self, end_pose: EndPose, snapshot: Snapshot, commands: CommandQueue, log: ProtocolLog | None = None):
        self.end_pose, self.snapshot, self.commands, self.log = end_pose, snapshot, commands, log
        self.queued, self.refused, self.superseded = 0, Counter(), 0
        self._state = snapshot.record()
        self._wake = threading.Condition()
        self._job: tuple[int, tuple[float, ...], np.ndarray] | None = None
        self._generation, self._stopping = 0, False
        self._thread = threading.Thread(target=self._run, name="bravo-sim ik", daemon=True)
        self._thread.start()

    def pose(self, readings: np.ndarray) -> tuple[float, ...]:
        """The tcp's pose at the devices' position ``readings`` (device order), the wire's form."""
        return self.end_pose.pose(self.end_pose.model_joints(readings))

    def submit(self, pose: tuple[float, ...], readings: np.ndarray) -> None:
        """Solve ``pose`` (the wire's) from the joints at ``readings`` (device order)."""
        with self._wake:
            self._generation += 1
            self._job = (self._generation, pose, self.end_pose.model_joints(readings))
            self._wake.notify()

    def supersede(self) -> None:
        """Another command to the arm came: a pose being solved, or waiting, is dropped."""
        with self._wake:
            self._generation += 1
            self._job = None

    def stop(self, timeout: float = 2.0 * SOLVE_BUDGET) -> None:
        """End the thread (after the solve under way)."""
        with self._wake:
            self._stopping = True
            self._wake.notify()
        self._thread.join(timeout)

    def _run(self) -> None:
        while True:
            with self._wake:
                while self._job is None and not self._stopping:
                    self._wake.wait()
                if self._stopping:
                    return
                (generation, pose, current), self._job = self._job, None
            try:
                readings = self.end_pose.readings(self.end_pose.joints(pose, current))
            except BravoSimError as exc:
                self._refuse(refusal(exc), pose)
                continue
            limits = self._state.limits
            self.snapshot.read_into(self._state)
            if not all(limits[k + 1, 1] <= r <= limits[k + 1, 0] for k, r in enumerate(readings)):
                self._refuse("outside limits", pose)
                continue
            with self._wake:  # under the lock: a supersede() comes wholly before or after
                if generation != self._generation:
                    self.superseded += 1
                    continue
                for k, r in enumerate(readings):
                    self.commands.put(Command("position", k + 1, (float(r),)))
                self.queued += len(readings)

    def _refuse(self, reason: str, pose: tuple[float, ...]) -> None:
        self.refused[reason] += 1
        if self.log is not None:
            self.log.note(None, device=int(DeviceID.COMPUTE), packet="KM_END_POS", values=[round(v, 4) for v in pose], result=f"refused: {reason}")


class EndVelocity:
    """KM_END_VEL and KM_END_VEL_LOCAL: a tcp twist held, turned into joint velocities each control
    step (the physics thread's).

    Args:
        model, data: The plant (the arm at the world origin: the base frame [A]).
        bank: The servos (:class:`bravo_sim.controllers.servo.ServoBank`, index i = joint i + 1).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, bank: ServoBank):
        self.model, self.data, self.bank = model, data, bank
        self.active = False
        self._site = model.site(TCP_SITE).id
        self._dofs = np.array([model.joint(n).dofadr[0] for n in ARM_JOINTS])
        self._qpos = tuple(int(model.joint(n).qposadr[0]) for n in ARM_JOINTS)
        self._jacp, self._jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        self._jacobian = np.zeros((6, JOINTS))
        self._twist, self._local = np.zeros(6), np.zeros(6)
        self._frame = False
        self._rotation = data.site_xmat[self._site]  # views bound once: a tick makes none
        self._halves = (self._twist[:3], self._local[:3]), (self._twist[3:], self._local[3:])
        self._gram = np.zeros((6, 6))
        self._solved = np.zeros(6)
        self._rates = np.zeros(JOINTS)

    def set(self, values: tuple[float, ...], local: bool = False) -> None:
        """Hold the wire's [X, Y, Z] [mm/s], [RZ, RY, RX] [rad/s] (a zero twist stops the joints),
        in the base frame, or with ``local`` in the tcp's (turned with it at every step)."""
        vx, vy, vz, rz, ry, rx = values
        self._local[:] = (vx * MM, vy * MM, vz * MM, rx, ry, rz)
        self._twist[:] = self._local
        self._frame = local
        self.active = bool(np.any(self._twist))
        if not self.active:
            for i in range(JOINTS):
                self.bank.set_velocity(i, 0.0)

    def stop(self) -> None:
        """Another joint command took over: the twist is dropped (the joints keep that command)."""
        self.active = False

    def tick(self) -> None:
        """One control step: the joint rates [rad/s] that give the twist, to the servos (no
        allocation: a Cholesky solve into preallocated arrays)."""
        model, data, jac, gram, solved, twist = self.model, self.data, self._jacobian, self._gram, self._solved, self._twist
        if self._frame:  # the tool's frame now: its twist in the base's
            for world, local in self._halves:
                mujoco.mju_mulMatVec3(world, self._rotation, local)
        mujoco.mj_jacSite(model, data, self._jacp, self._jacr, self._site)
        jac[:3] = self._jacp[:, self._dofs]
        jac[3:] = self._jacr[:, self._dofs]
        np.matmul(jac, jac.T, gram)
        gram.flat[::7] += DAMPING * DAMPING
        mujoco.mju_cholFactor(gram, 0.0)
        mujoco.mju_cholSolve(solved, gram, twist)
        np.matmul(jac.T, solved, self._rates)
        limits, qpos, bank, rates = self.bank.custom_limits, data.qpos, self.bank, self._rates
        scale = 1.0
        for i, rate in enumerate(rates):  # the largest share of the velocity limits: all rates by it
            low, high = limits[1, i]
            scale = min(scale, high / rate) if rate > high else min(scale, low / rate) if rate < low else scale
        for i, (adr, rate) in enumerate(zip(self._qpos, rates)):
            q = qpos[adr]
            if (rate < 0.0 and q <= limits[0, i, 0] + LIMIT_MARGIN) or (rate > 0.0 and q >= limits[0, i, 1] - LIMIT_MARGIN):
                rate = 0.0
            bank.set_velocity(i, float(rate * scale))


def refusal(exc: BravoSimError) -> str:
    """The refusal reason a failed KM_END_POS is counted under."""
    return "unreachable" if isinstance(exc, UnreachableTargetError) else "not finite"
