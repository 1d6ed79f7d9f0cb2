"""Inverse-dynamics (computed-torque) control of the Bravo 7 on ``mj_inverse``.

a = qdd_ref + Kp (q_ref - q) + Kd (qd_ref - qd); tau = mj_inverse(controller model, q, qd, a),
mapped to the motors, which saturate it at their limits (``ctrlrange``). The controller's
model is its own MjModel/MjData (contacts, joint limits and the fingers' coupling off), so
it never touches the simulation and can differ from the plant as a real controller's would.

The law is written once, in :meth:`InverseDynamicsController.computed_torque_step`, which
both this controller's and the observer's (:mod:`bravo_sim.controllers.robust`) steps call.
The reference part is pre-computed for a whole run (:meth:`InverseDynamicsController.feedforward`:
rows r = qdd_ref + Kp q_ref + Kd qd_ref, thesis eq. 6.4), so a step is a = r - Kp q - Kd qd
and one ``mj_inverse``, done by a closure of C calls on views bound once.
:mod:`bravo_sim.controllers.reference` writes the same law plainly, step by step; the tests
hold this fast path to it.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from bravo_sim import ArmIndex, InvalidArgumentError
from bravo_sim.controllers.protocol import Step

try:  # The ufunc behind np.clip: one C call; np.clip's Python-level dispatch costs ~6x more on six numbers.
    from numpy._core.umath import clip as clip_ufunc
except ImportError:  # numpy < 2
    from numpy.core.umath import clip as clip_ufunc

@dataclass(frozen=True)
class Gains:
    """Joint-space PD gains of the outer loop.

    Attributes:
        kp: Stiffness per joint [1/s^2].
        kd: Damping per joint [1/s].
    """

    kp: np.ndarray
    kd: np.ndarray

    @classmethod
    def critically_damped(cls, bandwidth: float) -> Gains:
        """Kp = w^2, Kd = 2 w for every joint: error dynamics e'' + 2w e' + w^2 e = 0.

        Args:
            bandwidth: Natural frequency w [rad/s], > 0.
        """
        if not bandwidth > 0:
            raise InvalidArgumentError(f"bandwidth must be > 0 rad/s, got {bandwidth!r}")
        return cls(kp=np.full(6, bandwidth**2), kd=np.full(6, 2.0 * bandwidth))


class InverseDynamicsController:
    """Computed-torque controller on its own copy of the dynamics.

    Args:
        model: The controller's model of the arm (e.g. ``bravo_sim.controllers.models.controller_model``,
            contacts and joint limits off); it may differ from the plant. The arm joints
            must be contiguous in qpos and qvel.
        gains: Outer-loop gains.
        torque_limits: Motor limits [N m] (6,); None reads the model's ctrlrange.
    """

    def __init__(self, model: mujoco.MjModel, gains: Gains, torque_limits: np.ndarray | None = None):
        self.model = model
        self.data = mujoco.MjData(model)
        self.index = ArmIndex.of(model)
        self.gains = gains
        if torque_limits is None:
            torque_limits = model.actuator_ctrlrange[self.index.actuators, 1]
        self.torque_limits = np.asarray(torque_limits, dtype=float).copy()
        d, idx = self.data, self.index
        q0, v0 = int(idx.qpos[0]), int(idx.dof[0])
        if not (np.array_equal(idx.qpos, np.arange(q0, q0 + 6)) and np.array_equal(idx.dof, np.arange(v0, v0 + 6))):
            raise InvalidArgumentError("the controller needs the arm joints contiguous in qpos and qvel")
        self._arm = idx.dof_slice
        """The arm's dofs in nv-long vectors."""
        # Views into the controller's MjData: writing them costs no fancy indexing.
        views = idx.views(d)
        self._qpos, self._qvel, self._qacc, self._jaw = views.q, views.qd, d.qacc[self._arm], views.jaw
        self._torque = d.qfrc_inverse[self._arm]
        # Negated so that a step adds; arrays (not scalars) so that one code path serves
        # uniform and per-joint gains at the same cost.
        self._minus_kp = -np.broadcast_to(np.asarray(gains.kp, float), (6,)).copy()
        self._minus_kd = -np.broadcast_to(np.asarray(gains.kd, float), (6,)).copy()
        self._scratch = np.zeros(6)
        self._known_force = None

    def know_force(self, generalized: np.ndarray) -> None:
        """Tell the law of a generalized force on the arm's joints [N m] (6,) that the plant
        applies beyond its model's own passive forces, updated in place by its owner (a current
        field's correction, :attr:`bravo_sim.FieldForcing.known`): every step subtracts it from
        ``mj_inverse``'s torque. Call before :meth:`fast_step`; without it the step is as before.

        Raises:
            InvalidArgumentError: Not a float64 array of shape (6,).
        """
        self._check_views(generalized)
        self._known_force = generalized

    @property
    def commanded_torque(self) -> np.ndarray:
        """The last torque command before saturation [N m] (a view, updated by every step)."""
        return self._torque

    def feedforward(self, q_ref: np.ndarray, qd_ref: np.ndarray, qdd_ref: np.ndarray) -> np.ndarray:
        """Rows r = qdd_ref + Kp q_ref + Kd qd_ref [rad/s^2] for a pre-sampled reference
        (n, 6) [rad, rad/s, rad/s^2] (thesis eq. 6.4): each step then needs only
        a = r - Kp q - Kd qd."""
        return qdd_ref + self.gains.kp * q_ref + self.gains.kd * qd_ref

    def computed_torque_step(self, qpos: np.ndarray, qvel: np.ndarray) -> Step:
        """The computed-torque law as a closure ``law(r)``: a = r - Kp q - Kd qd, then
        ``mj_inverse`` of the controller's model at the plant's (q, qd) with that a, leaving
        the torque [N m] in :attr:`commanded_torque`'s buffer (``qfrc_inverse``) and (q, qd, a)
        in the controller's MjData. The steps of both controllers call it; it writes no
        output of its own.

        Args:
            qpos: The plant's arm joint angles (6,) [rad], read at every call.
            qvel: The plant's arm joint velocities (6,) [rad/s], read at every call.
        """
        model, data, inverse = self.model, self.data, mujoco.mj_inverse
        own_qpos, own_qvel, qacc = self._qpos, self._qvel, self._qacc
        minus_kp, minus_kd, scratch = self._minus_kp, self._minus_kd, self._scratch
        multiply, add, subtract = np.multiply, np.add, np.subtract
        known, torque = self._known_force, self._torque

        def law(r: np.ndarray) -> None:
            multiply(qpos, minus_kp, qacc)
            add(qacc, r, qacc)
            multiply(qvel, minus_kd, scratch)
            add(qacc, scratch, qacc)  # a = r - Kp q - Kd qd
            own_qpos[:] = qpos
            own_qvel[:] = qvel
            inverse(model, data)

        if known is None:
            return law

        def law_knowing_the_force(r: np.ndarray) -> None:
            law(r)
            subtract(torque, known, torque)  # the plant's extra force does that part of the work

        return law_knowing_the_force

    def fast_step(self, qpos: np.ndarray, qvel: np.ndarray, out: np.ndarray) -> Step:
        """The control law as a closure ``step(r)`` for the loop.

        Each call reads the plant's arm state from the views ``qpos`` [rad] and ``qvel``
        [rad/s], and writes the unsaturated torques [N m] into ``out`` (a view of the plant's
        ctrl, whose ctrlrange saturates them). Everything it touches is bound once: a step
        is :meth:`computed_torque_step`'s four ufuncs, two slice copies and ``mj_inverse``,
        and one more copy.

        Args:
            qpos: Arm joint angles (6,), read at every step.
            qvel: Arm joint velocities (6,), read at every step.
            out: Where the torques go (6,).
        """
        self._check_views(qpos, qvel, out)
        law, torque = self.computed_torque_step(qpos, qvel), self._torque

        def step(r: np.ndarray) -> None:
            law(r)
            out[:] = torque

        return step

    @staticmethod
    def _check_views(*arrays: np.ndarray) -> None:
        # A step reads and writes these with ufuncs and slice copies: a wrong shape would
        # broadcast or fail deep inside the loop, a copy instead of a view would go stale.
        for name, array in zip(("qpos", "qvel", "out") if len(arrays) == 3 else ("generalized force",), arrays):
            if not isinstance(array, np.ndarray) or array.shape != (6,) or array.dtype != np.float64:
                raise InvalidArgumentError(
                    f"{name} must be a float64 array of shape (6,) (a view of the plant's data), got {array!r}"
                )

    def set_jaw(self, jaw_qpos: np.ndarray) -> None:
        """Tell the controller's model where the fingers are [rad] (2,) (they shift its inertia)."""
        self._jaw[:] = jaw_qpos

    def reset(self) -> None:
        """Nothing to forget: plain inverse dynamics keeps no state between steps."""
