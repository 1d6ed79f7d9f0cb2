"""The suite's ``Physics``: named accessors for the Bravo 7 tank scene, in the world frame and
SI units, and a step that reports MuJoCo's bad states instead of raising and can run a hook
before every physics step (the servos of the joint action modes).

The accessors read through addresses looked up once per model (:class:`SceneIds`): dm_control's
``named`` indexing parses the names on every call, which was 40 % of a step.
"""

from __future__ import annotations

import numpy as np
from collections.abc import Callable
from dataclasses import dataclass

import mujoco as mj
from dm_control import mujoco
from dm_control.mujoco.wrapper import MjModel

import bravo_sim
from bravo_sim.names import DEFAULT_ARM
from bravo_sim.runtime.mujoco_warnings import BAD_STATE_WARNINGS

FINGER_BODIES = ("jaw_left", "jaw_right")
"""The two fingers' bodies."""

ARM_VISUAL_MATERIALS = {"bravo_grey": "self", "bravo_black": "self", "bravo_jaws": "effector"}
"""With ``visualize_reward`` the arm's geoms take dm_control's reward-coloured materials."""


@dataclass(frozen=True)
class SceneIds:
    """The scene's addresses the accessors read (looked up once per model).

    Attributes:
        arm: The arm's joint and actuator addresses.
        tcp: The tool centre point's site id.
        link1: Link 1's body id.
        fish: The fish's body id.
        fish_dof: The fish's free joint's first dof address.
        fingers: The two fingers' body ids.
        base: The arm's base body id.
    """

    arm: bravo_sim.ArmIndex
    tcp: int
    link1: int
    fish: int
    fish_dof: int
    fingers: tuple[int, int]
    base: int

    @classmethod
    def of(cls, model: mj.MjModel) -> SceneIds:
        """The addresses in ``model``."""
        return cls(bravo_sim.ArmIndex.of(model), model.site(bravo_sim.TCP_SITE).id, model.body("link1").id,
                   model.body(bravo_sim.FISH_BODY).id, int(model.joint(bravo_sim.FISH_JOINT).dofadr[0]),
                   tuple(model.body(name).id for name in FINGER_BODIES), model.body(bravo_sim.BASE_BODY).id)


class Physics(mujoco.Physics):
    """Named accessors for the Bravo 7 tank scene (world frame, SI units)."""

    substep: Callable[[], None] | None = None
    """Called before every physics step of :meth:`step` (None: nothing): the joint action
    modes' servo closure (:func:`bravo_sim.controllers.servo_drive.drive`)."""

    @property
    def ids(self) -> SceneIds:
        """The scene's addresses (:class:`SceneIds`), looked up at the first call."""
        ids = self.__dict__.get("_scene_ids")
        if ids is None:
            ids = self.__dict__["_scene_ids"] = SceneIds.of(self.model.ptr)
        return ids

    @classmethod
    def tank(cls, water: bool = True, arm: str = DEFAULT_ARM) -> Physics:
        """The tank scene with ``arm``, with or without water."""
        return cls.from_model(MjModel(bravo_sim.load_model(water=water, arm=arm)))

    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` physics steps, :attr:`substep` before each; a bad state (MuJoCo
        resets the data) is logged, not raised: :meth:`diverged` reports it and the tasks end
        the episode on it.

        As dm_control's legacy step, the derived quantities (site positions, contacts) are
        those of the state reached: the first step finishes with ``mj_step2`` the ``mj_step1``
        of the previous call, the last ``mj_step1`` leaves the data in sync."""
        hook = self.substep
        with self.suppress_physics_errors():
            if hook is None:
                super().step(nstep)
                return
            model, data = self.model.ptr, self.data.ptr
            with self.check_invalid_state():
                if model.opt.integrator != mj.mjtIntegrator.mjINT_RK4:
                    hook()
                    mj.mj_step2(model, data)
                    nstep -= 1
                for _ in range(nstep):
                    hook()
                    mj.mj_step(model, data)
                mj.mj_step1(model, data)

    def diverged(self) -> bool:
        """Whether MuJoCo reported a bad state (non-finite or huge qacc, qpos, qvel, ctrl)
        since the episode began."""
        warnings = self.data.ptr.warning
        return any(warnings[int(w)].number > 0 for w in BAD_STATE_WARNINGS)

    def joint_angles(self) -> np.ndarray:
        """q1..q6 [rad]."""
        return self.data.qpos[self.ids.arm.qpos]

    def joint_velocities(self) -> np.ndarray:
        """[rad/s]"""
        return self.data.qvel[self.ids.arm.dof]

    def jaw_opening(self) -> float:
        """Finger angle [rad] (0 closed, 0.5 open)."""
        return float(self.data.qpos[self.ids.arm.jaw_qpos[0]])

    def tcp_position(self) -> np.ndarray:
        """Tool centre point [m]."""
        return self.data.site_xpos[self.ids.tcp].copy()

    def tool_axis(self) -> np.ndarray:
        """Direction of the jaws (unit vector)."""
        return self.data.site_xmat[self.ids.tcp, 0::3].copy()

    def shoulder_position(self) -> np.ndarray:
        """Origin of link 1 (the first joint's axis at the base) [m]."""
        return self.data.xpos[self.ids.link1].copy()

    def fish_position(self) -> np.ndarray:
        """Centre of the dead fish [m]."""
        return self.data.xpos[self.ids.fish].copy()

    def fish_orientation(self) -> np.ndarray:
        """The fish's rotation matrix, row-major (9,)."""
        return self.data.xmat[self.ids.fish].copy()

    def fish_velocity(self) -> np.ndarray:
        """The fish's linear [m/s] (world frame) and angular [rad/s] (its own frame) velocity (6,)."""
        dof = self.ids.fish_dof
        return self.data.qvel[dof:dof + 6].copy()

    def fish_contacts(self) -> np.ndarray:
        """1.0 where the fish touches the left, the right finger (2,)."""
        model, data, ids = self.model.ptr, self.data.ptr, self.ids
        fish, fingers = ids.fish, ids.fingers
        touching = np.zeros(2)
        for i in range(data.ncon):
            a, b = (int(model.geom_bodyid[g]) for g in (data.contact[i].geom1, data.contact[i].geom2))
            if fish in (a, b):
                other = b if a == fish else a
                for k, finger in enumerate(fingers):
                    touching[k] = max(touching[k], float(other == finger))
        return touching

    def arm_in_contact(self) -> bool:
        """Whether any arm body touches anything (a start pose must not)."""
        model, data, ids = self.model.ptr, self.data.ptr, self.ids
        base, fish = ids.base, ids.fish
        for i in range(data.ncon):
            for g in (data.contact[i].geom1, data.contact[i].geom2):
                body = int(model.geom_bodyid[g])
                if body not in (0, fish) and int(model.body_rootid[body]) == int(model.body_rootid[base]) and body != base:
                    return True
        return False

    def current(self) -> np.ndarray:
        """Water velocity [m/s]."""
        return self.model.opt.wind.copy()

    def set_current(self, velocity) -> None:
        """Set the water velocity [m/s] (takes effect at the next step)."""
        bravo_sim.set_current(self.model.ptr, velocity)

    def use_reward_materials(self) -> None:
        """Give the arm dm_control's reward-coloured materials (``self``, ``effector``)."""
        model = self.model.ptr
        for old, new in ARM_VISUAL_MATERIALS.items():
            model.geom_matid[model.geom_matid == model.material(old).id] = model.material(new).id
