"""The served arm in its tank: the plant of a run, the scene around it, its servos and the
computed-torque controller they feed.

The plant and the controller are a run's (:func:`bravo_sim.tasks.run.runner.load_plant`,
:func:`~bravo_sim.tasks.run.runner.make_run_controller`: the exact controller model, plain
inverse dynamics, whose outer loop the servos' references drive: the observer of the robust
controller would take a current-mode joint's torque for a disturbance). The arm starts at its
``stowed`` keyframe, every servo in standby holding it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

import bravo_sim
from bravo_sim.arm.arms import arm_parameters
from bravo_sim.controllers.protocol import Controller
from bravo_sim.controllers.servo import ServoBank
from bravo_sim.controllers.servo_drive import drive
from bravo_sim.controllers.servo_limits import SIMULATED_MODES
from bravo_sim.force_torque import ForceTorque
from bravo_sim.mjcf.jaws import has_ft_sensor
from bravo_sim.model import JAW_JOINTS
from bravo_sim.reach.ids import Mode
from bravo_sim.tasks.run.config import RunConfig
from bravo_sim.tasks.run.runner import field_forcing, load_plant, make_run_controller
from bravo_sim.tasks.scenarios.geometry import FishPose, WallPatch, draw_patch, place_fish
from bravo_sim.tasks.serve.options import ServeOptions

OUT_OF_REACH_FISH = FishPose(x=-3.35, y=3.0)
"""[m] Where the ``empty`` scene puts the fish: on the floor at the far side of the tank, 4.5 m
from the arm's base (its reach is 0.9 m)."""


@dataclass
class ServedPlant:
    """Everything the physics thread steps.

    Attributes:
        model: The plant.
        data: Its data.
        index: Its arm index.
        controller: The computed-torque controller.
        bank: The seven servos.
        step: One control step (servos, controller, motors) to call before each ``mj_step``.
        fish: The fish's body id (its contacts with the arm are intended).
        jaw_velocity: The left finger's ``qvel`` (1,) view [rad/s].
        modes: The MODE values the servos act on.
        force_torque: The force/torque sensor (``bravo7_mk2_ft`` only; :mod:`bravo_sim.force_torque`), or None.
        forcing: The current field's forcing (:class:`bravo_sim.FieldForcing`; ``update(tick)``
            every :data:`~bravo_sim.tasks.run.loop.LOG_EVERY` steps), or None: a uniform current.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    index: bravo_sim.ArmIndex
    controller: Controller
    bank: ServoBank
    step: Callable[[], None]
    fish: int
    jaw_velocity: np.ndarray
    modes: tuple[int, ...]
    force_torque: ForceTorque | None = None
    forcing: bravo_sim.FieldForcing | None = None


def place_scene(model: mujoco.MjModel, data: mujoco.MjData, scene: str) -> None:
    """The fish and the wall patch as ``scene`` has them (:data:`~bravo_sim.tasks.serve.options.SCENES`)."""
    if scene == "fish_pickup":
        place_fish(model, data, FishPose())
    elif scene == "tank_cleaning":
        draw_patch(model, WallPatch())
    else:
        place_fish(model, data, OUT_OF_REACH_FISH)


def build_plant(options: ServeOptions) -> ServedPlant:
    """The served plant at its start, every servo in standby."""
    config = RunConfig(current=(0.0, options.current, 0.0), arm=options.arm, current_field=options.current_field,
                       field_file=options.field_file)
    model, data, index = load_plant(config)
    place_scene(model, data, options.scene)
    mujoco.mj_forward(model, data)
    forcing = field_forcing(config, model, data, index, 0, np.random.default_rng(0))  # steady: no turbulence drawn
    if forcing is not None:
        forcing.update(0)
    controller, _, _ = make_run_controller(config, model, index, forcing)
    bank = ServoBank.for_model(model, data, options.arm)
    jaw_dof = int(model.joint(JAW_JOINTS[0]).dofadr[0])
    modes = tuple(int(m) for m in SIMULATED_MODES if bank.limits.torque_mode or m != Mode.TORQUE)
    force_torque = ForceTorque(model, data, options.arm, config.drag_model) if has_ft_sensor(arm_parameters(options.arm)) else None
    return ServedPlant(model, data, index, controller, bank, drive(bank, controller, model, data),
                       model.body(bravo_sim.FISH_BODY).id, data.qvel[jaw_dof : jaw_dof + 1], modes, force_torque, forcing)
