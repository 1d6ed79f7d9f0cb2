"""The Bravo 7 in its smolt tank as dm_control tasks, in ``dm_control.suite``'s conventions.

    from bravo_sim.tasks import suite
    env = suite.load("bravo", "fish_pickup", task_kwargs={"random": 0})  # or suite.load("fish_pickup")
    time_step = env.reset()
    while not time_step.last():
        time_step = env.step(env.action_spec().generate_value())

One domain, ``bravo``, three benchmarking tasks (``reach``, ``fish_pickup``,
``tank_cleaning``): actions in [-1, 1] in one of the action modes
(:mod:`~bravo_sim.tasks.suite.actuation`, ``task_kwargs={"action_mode": ...}``: ``torque``,
``torque_residual``, ``joint_velocity``, ``joint_position``; default ``torque_residual``), six joints then the
jaws, one action every 10 ms (reach: 20 ms); rewards in [0, 1], 1 exactly on steps that meet the task's
criterion. Episodes run to the time limit (discount 1; a success does not end them) unless
the fish leaves the arm's reach or the simulation blows up (discount 0). Gymnasium:
:mod:`bravo_sim.tasks.gym`. Every episode draws, from the task's ``random``
only, the arm's start near stowed, the current's speed (up to ``max_current``), horizontal
direction and turbulence (up to ``max_turbulence``), the reach target, the fish's pose (x, y
and yaw on the floor, in the arm's reachable region) and the wall patch (angle around the
tank and height, its circle the largest that fits); ``fish=``, ``patch=`` fix them, and
``random_geometry=False`` keeps the model's.

Laid out as ``dm_control.suite``: this package has :func:`load` and the task lists
(:data:`ALL_TASKS`, :data:`BENCHMARKING`, ...); :mod:`~bravo_sim.tasks.suite.domain` the domain's
``SUITE``; each task's module (:mod:`~bravo_sim.tasks.suite.reach`,
:mod:`~bravo_sim.tasks.suite.fish_pickup`, :mod:`~bravo_sim.tasks.suite.tank_cleaning`) its
:class:`~dm_control.suite.base.Task` and the ``@SUITE.add`` constructor beside it, on the common
ground of :mod:`~bravo_sim.tasks.suite.tank_task` and :mod:`~bravo_sim.tasks.suite.physics`.
The scripted expert and the baselines are in :mod:`~bravo_sim.tasks.suite.expert`.
"""

from __future__ import annotations

from bravo_sim.tasks.outputs.headless import choose_gl_backend

choose_gl_backend()  # before dm_control picks its renderer: EGL or OSMesa without a display, not GLFW's error

from dm_control.rl import control  # noqa: E402 (after the backend is chosen)

# Importing a task's module adds its tasks to SUITE; in this order they are listed (keep it).
from bravo_sim.tasks.suite.reach import REACH_CONTROL_TIMESTEP, REACH_TIME_LIMIT, Reach  # noqa: E402,F401 (the suite's API)
from bravo_sim.tasks.suite.fish_pickup import FISH_PICKUP_TIME_LIMIT, FishPickup  # noqa: E402,F401
from bravo_sim.tasks.suite.tank_cleaning import (  # noqa: E402,F401
    APPROACH_TIME, CIRCLE_TIME, TANK_CLEANING_TIME_LIMIT, TankCleaning,
)
from bravo_sim.tasks.suite.domain import CONTROL_TIMESTEP, DOMAIN, SUITE, UnknownTaskError  # noqa: E402,F401
from bravo_sim.tasks.suite.physics import Physics  # noqa: E402,F401
from bravo_sim.tasks.suite.actuation import ACTION_MODES, DEFAULT_ACTION_MODE  # noqa: E402,F401

DEFAULT_TIME_LIMIT = REACH_TIME_LIMIT
TIME_LIMITS = {"reach": REACH_TIME_LIMIT, "fish_pickup": FISH_PICKUP_TIME_LIMIT, "tank_cleaning": TANK_CLEANING_TIME_LIMIT}
"""[s] Each task's default episode length."""
CONTROL_TIMESTEPS = {"reach": REACH_CONTROL_TIMESTEP, "fish_pickup": CONTROL_TIMESTEP, "tank_cleaning": CONTROL_TIMESTEP}
"""[s] Each task's default action period (``environment_kwargs={"control_timestep": ...}`` changes it)."""
PIXEL_SIZE = (240, 320)
"""[pixels] (height, width) of the ``pixels`` observation."""

TASKS = tuple(name for name, _ in SUITE.items())
"""The task names."""
ALL_TASKS = tuple((DOMAIN, name) for name in TASKS)
"""(domain, task) pairs, as ``dm_control.suite.ALL_TASKS``."""
BENCHMARKING = tuple((DOMAIN, name) for name in SUITE.tagged("benchmarking"))
"""(domain, task) pairs of the benchmarking tasks."""
EXTRA = tuple(sorted(set(ALL_TASKS) - set(BENCHMARKING)))
"""(domain, task) pairs of the others (none yet)."""
NO_REWARD_VIZ = ()
REWARD_VIZ = ALL_TASKS
"""Tasks whose rendered colours show the reward (all of them)."""
TASKS_BY_DOMAIN = {DOMAIN: TASKS}
"""Domain -> its task names."""


def load(domain_name: str, task_name: str | None = None, task_kwargs: dict | None = None,
         environment_kwargs: dict | None = None, visualize_reward: bool = False) -> control.Environment:
    """An environment by domain and task name, as ``dm_control.suite.load``.

    ``load("bravo", "reach")``, or the task name alone: ``load("reach")``.

    Args:
        domain_name: ``"bravo"`` (or a task name, with ``task_name`` None).
        task_name: One of :data:`TASKS`.
        task_kwargs: The task's options (``random``, ``time_limit``, ``water``,
            ``max_current`` [m/s], ``max_turbulence``, ``current_field``, ``field_file``, ``observe_current``,
            ``observe_success``, ``action_mode``, ``raw_actions``, ``arm``; fish_pickup: ``fish``, tank_cleaning:
            ``patch``, both: ``random_geometry``). Also ``pixels`` (a camera name or id), which
            adds the ``pixels`` observation through dm_control's pixels wrapper, with
            ``pixel_size`` (height, width) [pixels] (default 240 x 320) and ``pixels_only``
            (default False).
        environment_kwargs: For ``dm_control.rl.control.Environment`` (e.g. ``flat_observation``).
        visualize_reward: Colour the arm and the target by the reward in rendered frames.

    Raises:
        UnknownTaskError: Unknown domain or task (a ValueError), naming the valid ones.
    """
    if task_name is None:
        domain_name, task_name = DOMAIN, domain_name
    if domain_name != DOMAIN:
        raise UnknownTaskError(f"unknown domain {domain_name!r}; valid: {DOMAIN}")
    if task_name not in SUITE:
        raise UnknownTaskError(f"unknown task {task_name!r}; valid: {', '.join(TASKS)}")
    task_kwargs = dict(task_kwargs or {})
    camera = task_kwargs.pop("pixels", None)
    pixels_only = task_kwargs.pop("pixels_only", False)
    size = task_kwargs.pop("pixel_size", PIXEL_SIZE)
    env = SUITE[task_name](**task_kwargs, environment_kwargs=environment_kwargs)
    if visualize_reward:
        env.physics.use_reward_materials()
    env.task.visualize_reward = visualize_reward
    if camera is not None:
        from dm_control.suite.wrappers import pixels

        from bravo_sim.tasks.outputs.video import camera_id

        render_kwargs = {"camera_id": camera_id(env.physics.model.ptr, camera), "height": size[0], "width": size[1]}
        env = pixels.Wrapper(env, pixels_only=pixels_only, render_kwargs=render_kwargs)
    return env


def build_environment(*args, **kwargs) -> control.Environment:
    """The same as :func:`load` (dm_control has both)."""
    return load(*args, **kwargs)

