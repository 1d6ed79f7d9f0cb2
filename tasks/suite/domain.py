"""The suite's one domain, ``bravo``: its name, its task registry and how each of its tasks'
constructors builds an environment (the tank scene's :class:`~bravo_sim.tasks.suite.physics.Physics`,
one action every 10 ms)."""

from __future__ import annotations

from dm_control.rl import control
from dm_control.utils import containers

from bravo_sim.errors import BravoSimError
from bravo_sim.tasks.suite.physics import Physics

DOMAIN = "bravo"
"""The suite's one domain name."""
CONTROL_TIMESTEP = 0.01
"""[s] Five physics steps of 2 ms per action."""

SUITE = containers.TaggedTasks()
"""The domain's task constructors by name, tagged (``benchmarking``), as a dm_control domain's
``SUITE``: each task's module adds its own with ``@SUITE.add``."""


class UnknownTaskError(BravoSimError, ValueError):
    """A domain or task the suite does not have (a ValueError, as dm_control raises)."""


def environment(task_class: type, time_limit: float, random, water: bool, environment_kwargs: dict | None,
                task_kwargs: dict) -> control.Environment:
    """The environment of a new ``task_class(time_limit, random=random, **task_kwargs)`` in the
    tank, with or without water (no water: no current either), one action every
    :data:`CONTROL_TIMESTEP` unless ``environment_kwargs`` has a ``control_timestep`` [s] (a
    whole number of physics steps), as dm_control's suite takes it.

    Args:
        task_class: A :class:`~bravo_sim.tasks.suite.tank_task.TankTask`.
        time_limit: Episode length [s].
        random: The task's seed or ``numpy.random.RandomState``.
        water: Whether the tank holds water.
        environment_kwargs: For ``dm_control.rl.control.Environment``.
        task_kwargs: The task's other options.
    """
    if not water:
        task_kwargs = {**task_kwargs, "max_current": 0.0}
    task = task_class(time_limit, random=random, **task_kwargs)
    physics = Physics.tank(water=water, arm=task.arm)
    return control.Environment(physics, task, time_limit=time_limit, **{"control_timestep": CONTROL_TIMESTEP, **(environment_kwargs or {})})
