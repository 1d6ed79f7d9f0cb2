"""What the tank's current field costs a step, side by side in one process: bare mj_step, the
uniform current (MuJoCo's wind alone) and the ras field (the wind plus the per-tick forcing,
bravo_sim.FieldForcing, every LOG_EVERY steps), for both drag models, CPU time beside wall
time; then the same for the run's closed loop (the exact controller, which subtracts the
field's correction), where the budget is a step of at most 1.3x the uniform current's.

    python -m benchmarks.current_field_cost [--steps N] [--repeats R]

The three variants are interleaved repeat by repeat and the best of each is kept, so a
neighbour's load on the machine hits them alike.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

import bravo_sim
from bravo_sim.controllers.factory import make_controller
from bravo_sim.controllers.models import controller_model
from bravo_sim.tasks.run.loop import LOG_EVERY, ClosedLoop, Ticks

SPEED = 0.3
"""[m/s] The wall speed of the ras field and the uniform current's speed."""


def _plant(drag: str, variant: str):
    field = bravo_sim.current_field("ras", speed=SPEED) if variant == "ras" else None
    if variant == "bare":
        model = bravo_sim.load_model(drag=drag)
    elif variant == "uniform":
        model = bravo_sim.load_model(drag=drag, current=bravo_sim.current_velocity(SPEED))
    else:
        model = bravo_sim.load_model(drag=drag, current_field=field)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stowed").id)
    mujoco.mj_forward(model, data)
    forcing = None if field is None else bravo_sim.FieldForcing(model, data, field, sites=(model.site("tcp").id,))
    return model, data, field, forcing


def plant_steps(drag: str, variant: str, steps: int) -> tuple[float, float]:
    """[us] per step (wall, CPU) of mj_step, with the forcing's update every LOG_EVERY steps."""
    model, data, _, forcing = _plant(drag, variant)
    step = mujoco.mj_step
    wall, cpu = time.perf_counter(), time.process_time()
    if forcing is None:
        for _ in range(steps):
            step(model, data)
    else:
        update = forcing.update
        for tick in range(steps // LOG_EVERY):
            update(tick)
            for _ in range(LOG_EVERY):
                step(model, data)
    return 1e6 * (time.perf_counter() - wall) / steps, 1e6 * (time.process_time() - cpu) / steps


def loop_steps(drag: str, variant: str, steps: int) -> tuple[float, float]:
    """[us] per step (wall, CPU) of the closed loop holding the stowed pose with the exact
    controller (idc), as a run steps."""
    model, data, field, forcing = _plant(drag, variant)
    index = bravo_sim.ArmIndex.of(model)
    current = model.opt.wind.copy() if field is None else (0.0, 0.0, 0.0)
    ctrl = controller_model("exact", variant != "bare", current, drag=drag, current_field=field)
    limits = model.actuator_ctrlrange[index.actuators, 1].copy()
    controller = make_controller("idc", ctrl, model.opt.timestep, limits)
    if forcing is not None:
        controller.know_force(forcing.known[index.dof_slice])
    views = index.views(data)
    q = views.q.copy()
    rows = [controller.feedforward(q, np.zeros(6), np.zeros(6))] * (steps + 1)
    ticks = Ticks(LOG_EVERY, field=None if forcing is None else forcing.update)
    end = ClosedLoop(model, data, controller.fast_step(views.q, views.qd, views.ctrl), rows, controller.commanded_torque, ticks).run()
    return 1e6 * end.wall_s / steps, 1e6 * end.cpu_s / steps


def measure(function, drag: str, steps: int, repeats: int) -> dict[str, tuple[float, float]]:
    """Best (wall, CPU) of each variant over ``repeats`` interleaved rounds [us/step]."""
    best = {v: (np.inf, np.inf) for v in ("bare", "uniform", "ras")}
    for _ in range(repeats):
        for variant in best:
            wall, cpu = function(drag, variant, steps)
            best[variant] = (min(best[variant][0], wall), min(best[variant][1], cpu))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"{'what':<12} {'drag':<10} {'variant':<8} {'us/step':>8} {'(CPU)':>8} {'x bare':>7} {'x uniform':>10} {'(CPU)':>7}")
    for name, function in (("mj_step", plant_steps), ("closed loop", loop_steps)):
        for drag in bravo_sim.DRAG_MODEL_NAMES:
            best = measure(function, drag, args.steps, args.repeats)
            for variant, (wall, cpu) in best.items():
                print(f"{name:<12} {drag:<10} {variant:<8} {wall:8.1f} {cpu:8.1f} {wall / best['bare'][0]:7.2f} "
                      f"{wall / best['uniform'][0]:10.2f} {cpu / best['uniform'][1]:7.2f}")


if __name__ == "__main__":
    main()
