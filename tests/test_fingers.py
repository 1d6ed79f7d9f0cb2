"""The fingers keep to their stops (issue 13, item 7): under random suite actions the arm crushes
a finger into the floor or the wall, and the joint limits must hold, not the contact."""

import numpy as np
import pytest

import bravo_sim
from bravo_sim.tasks import suite

STOP_TOLERANCE = 0.05
"""[rad] How far past 0 or 0.5 rad a finger may go (models: bravo_sim.mjcf.jaws.FINGER_STOP_SOLIMP); with
MuJoCo's default limit softness it went 0.22 rad past. What remains is the stop's two-step time
constant times the finger's speed when the flailing arm slams it into the floor or the wall:
0.026 (reach), 0.030 (fish_pickup) and 0.041 rad (tank_cleaning) at worst over five random-action
episodes each."""


@pytest.mark.slow
@pytest.mark.parametrize("task", ["reach", "fish_pickup", "tank_cleaning"])
def test_random_actions_keep_the_fingers_within_their_range(task):
    low, high = bravo_sim.arm.parameters.JAW_RANGE
    worst = 0.0
    for episode in range(3):
        env = suite.load("bravo", task, task_kwargs={"random": episode, "action_mode": "torque"})  # the flailing arm
        rng, spec = np.random.default_rng(episode), env.action_spec()
        time_step = env.reset()
        while not time_step.last():
            time_step = env.step(rng.uniform(spec.minimum, spec.maximum))
            fingers = env.physics.named.data.qpos[list(bravo_sim.JAW_JOINTS)]
            opening = time_step.observation["jaw_opening"]
            worst = max(worst, float(np.max(np.maximum(low - fingers, fingers - high))),
                        float(np.max(np.maximum(low - opening, opening - high))))
    assert worst <= STOP_TOLERANCE
