"""The suite's tasks as Gymnasium environments: ``bravo_sim/Reach-v0``, ``bravo_sim/FishPickup-v0``,
``bravo_sim/TankCleaning-v0``.

    import gymnasium
    import bravo_sim.tasks.gym  # registers them (or make "bravo_sim.tasks.gym:bravo_sim/Reach-v0")
    env = gymnasium.make("bravo_sim/Reach-v0", task_kwargs={"action_mode": "joint_position"})
    obs, info = env.reset(seed=0)

:class:`BravoEnv` wraps the dm_control task (:mod:`bravo_sim.tasks.suite`) directly, without
Shimmy: the observation is the task's, flattened in its order into one float32 vector
(:attr:`BravoEnv.observation_keys`), the action the task's [-1, 1] vector; ``terminated`` when
the task ends an episode with discount 0 (the fish out of reach, a blow-up), ``truncated`` at the
time limit; ``info["is_success"]`` every step (whether the episode has met the task's criterion),
``info["distance"]`` the tcp's distance from where the task wants it [m]. ``reset(seed=)`` reseeds
the task's own random (its only source of randomness); ``render_mode="rgb_array"`` renders
``camera`` (default ``tank_view``) at ``render_size`` (height, width) [pixels].

Gymnasium 1.x no longer reads the ``gymnasium.envs`` entry point (its plugin system went in
1.0), so the ids are registered by importing this module, or by the ``module:id`` form above,
which Gymnasium's ``make`` imports itself.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces

import bravo_sim
from bravo_sim.tasks import suite
from bravo_sim.tasks.outputs.video import camera_id

ENV_IDS = {"reach": "bravo_sim/Reach-v0", "fish_pickup": "bravo_sim/FishPickup-v0", "tank_cleaning": "bravo_sim/TankCleaning-v0"}
"""Task name -> Gymnasium id."""


class BravoEnv(gymnasium.Env):
    """One of the suite's tasks as a Gymnasium environment.

    Args:
        task: One of :data:`bravo_sim.tasks.suite.TASKS`.
        task_kwargs: The task's options (:func:`bravo_sim.tasks.suite.load`: ``action_mode``,
            ``max_current``, ...; not ``random``: seed through ``reset(seed=)``).
        environment_kwargs: For dm_control's ``Environment`` (``control_timestep`` [s]).
        render_mode: None or ``"rgb_array"``.
        camera: The camera :meth:`render` shows (name or id).
        render_size: (height, width) [pixels] of a rendered frame.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": round(1.0 / suite.CONTROL_TIMESTEP)}

    def __init__(self, task: str = "reach", task_kwargs: dict | None = None, render_mode: str | None = None,
                 camera: str | int = "tank_view", render_size: tuple[int, int] = suite.PIXEL_SIZE,
                 environment_kwargs: dict | None = None):
        task_kwargs = dict(task_kwargs or {})
        if "random" in task_kwargs:
            raise bravo_sim.InvalidArgumentError("task_kwargs 'random' is not an option here: seed with reset(seed=...)")
        if render_mode not in (None, "rgb_array"):
            raise bravo_sim.InvalidArgumentError(f"unknown render_mode {render_mode!r}; valid: None, 'rgb_array'")
        self.env = suite.load(task, task_kwargs=task_kwargs, environment_kwargs=environment_kwargs)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.env.control_timestep())}
        self.render_mode, self._size = render_mode, tuple(render_size)
        self._camera = camera_id(self.env.physics.model.ptr, camera) if render_mode else -1
        spec = self.env.observation_spec()
        self.observation_keys = tuple(spec)
        """The observation's parts in the flat vector's order."""
        size = sum(int(np.prod(s.shape)) for s in spec.values())
        self.observation_space = spaces.Box(-np.inf, np.inf, (size,), np.float32)
        action = self.env.action_spec()
        self.action_space = spaces.Box(action.minimum.astype(np.float32), action.maximum.astype(np.float32), action.shape, np.float32)

    def _flat(self, observation) -> np.ndarray:
        return np.concatenate([np.ravel(v) for v in observation.values()], dtype=np.float32)

    def _info(self) -> dict:
        task = self.env.task
        return {"is_success": bool(task.success), "distance": task.tool_error(self.env.physics)}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.env.task.random.seed(seed)
        time_step = self.env.reset()
        return self._flat(time_step.observation), self._info()

    def step(self, action):
        time_step = self.env.step(action)
        last = time_step.last()
        terminated = bool(last and time_step.discount == 0.0)
        return self._flat(time_step.observation), float(time_step.reward), terminated, bool(last and not terminated), self._info()

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self.env.physics.render(self._size[0], self._size[1], camera_id=self._camera)

    def close(self) -> None:
        self.env.close()


def register_envs() -> None:
    """Register :data:`ENV_IDS` with Gymnasium (again: nothing changes)."""
    for task, env_id in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="bravo_sim.tasks.gym:BravoEnv", kwargs={"task": task})


register_envs()
