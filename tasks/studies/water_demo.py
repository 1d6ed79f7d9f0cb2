"""What the water does to the arm: a short simulation in the tank with the current on.

Holds the arm at its ``ready`` pose with inverse-dynamics control whose model knows the
still water (buoyancy, added mass) but not the current, and reports the buoyancy relief,
the drag the current puts on each joint (MuJoCo beside the strip-theory reference), the
added inertia, and how far the unmodelled current pushes the tool.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mujoco
import numpy as np

import bravo_sim
from bravo_sim import limits
from bravo_sim.errors import DivergenceError
from bravo_sim.water.strip_theory import strip_drag_generalized_forces
from bravo_sim.controllers.factory import make_controller
from bravo_sim.tasks.run.loop import ClosedLoop, Ticks
from bravo_sim.names import DEFAULT_ARM

HOLD_BANDWIDTH = 10.0
"""[rad/s] Natural frequency of the holding controller's error dynamics."""


@dataclass(frozen=True)
class WaterReport:
    """Figures of one water demonstration; torques per joint q1..q6 [N m].

    Attributes:
        current: Water velocity [m/s].
        holding_torque_dry: Static torque to hold the pose in air.
        holding_torque_wet: Same in still water (buoyancy relief).
        drag_torque: Generalized drag of the current on the arm at rest (MuJoCo).
        drag_torque_strip_theory: The strip-theory reference for the same.
        inertia_dry: Diagonal of the joint-space inertia in air [kg m^2] (incl. armature).
        inertia_wet: Same with the added mass.
        tcp_deflection_max_mm: Largest tool displacement from the held pose [mm].
        tcp_deflection_final_mm: At the end [mm].
        joint_error_final: q_ref - q at the end [rad].
        sim_time_s: Simulated time [s].
        wall_time_s: [s].
        current_field: A non-uniform field's parameters (then ``current`` is its flow at the
            arm's base and the drag each link's own), or None.
    """

    current: list[float]
    holding_torque_dry: list[float]
    holding_torque_wet: list[float]
    drag_torque: list[float]
    drag_torque_strip_theory: list[float]
    inertia_dry: list[float]
    inertia_wet: list[float]
    tcp_deflection_max_mm: float
    tcp_deflection_final_mm: float
    joint_error_final: list[float]
    sim_time_s: float
    wall_time_s: float
    current_field: dict | None = None


def _mass_diagonal(model: mujoco.MjModel, data: mujoco.MjData, dof: np.ndarray) -> np.ndarray:
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_forward(model, data)
    mujoco.mj_fullM(model, data, full)
    return np.diag(full)[dof]


def _plant(speed: float, direction, arm: str, field) -> tuple[mujoco.MjModel, np.ndarray]:
    """The tank in the current (or the field) and the wind it was given [m/s]."""
    if field is None:
        current = bravo_sim.current_velocity(speed, direction)
        return bravo_sim.load_model(current=current, arm=arm), current
    plant = bravo_sim.load_model(current_field=field, arm=arm)
    return plant, plant.opt.wind.copy()


def _statics(dry: mujoco.MjModel, still: mujoco.MjModel, index, q_hold: np.ndarray) -> tuple[dict, dict]:
    """The torques holding ``q_hold`` [N m] and the joint-space inertia's diagonal [kg m^2],
    in air (``dry``) and in still water (``still``), keyed "dry" and "wet"."""
    statics, inertia = {}, {}
    for name, model in (("dry", dry), ("wet", still)):
        d = mujoco.MjData(model)
        d.qpos[index.qpos] = q_hold
        mujoco.mj_inverse(model, d)
        statics[name] = d.qfrc_inverse[index.dof].copy()
        d = mujoco.MjData(model)
        d.qpos[index.qpos] = q_hold
        inertia[name] = _mass_diagonal(model, d, index.dof)
    return statics, inertia


def run_water_demo(speed: float = 0.3, direction=(0.0, 1.0, 0.0), duration: float = 5.0, arm: str = DEFAULT_ARM,
                   field=None) -> WaterReport:
    """Run the demonstration.

    Args:
        speed: Current speed [m/s].
        direction: Current direction, world frame.
        duration: Simulated time [s], within (0, limits.WATER_DURATION_MAX_S].
        arm: ``bravo_sim.ARMS``.
        field: A non-uniform current field (:func:`bravo_sim.current_field`) instead of the
            speed and direction: each link in its local flow.

    Raises:
        InvalidArgumentError: A duration out of bounds.
    """
    limits.water_duration(duration)
    plant, current = _plant(speed, direction, arm, field)
    dry = bravo_sim.load_model(water=False, contacts=False, arm=arm)
    still = bravo_sim.load_model(contacts=False, joint_limits=False, arm=arm)
    index = bravo_sim.ArmIndex.of(plant)
    ready = plant.key("ready").id
    data = mujoco.MjData(plant)
    mujoco.mj_resetDataKeyframe(plant, data, ready)
    q_hold = data.qpos[index.qpos].copy()
    forcing = None if field is None else bravo_sim.FieldForcing(plant, data, field)

    statics, inertia = _statics(dry, still, index, q_hold)
    mujoco.mj_forward(plant, data)
    drag = data.qfrc_fluid[index.dof].copy()
    if forcing is not None:
        forcing.update()
        drag += data.qfrc_applied[index.dof]  # the local flow's correction is drag too
    if not np.all(np.isfinite(drag)):
        raise DivergenceError(
            f"the current of {speed:.3g} m/s gives non-finite drag at t = 0 s: "
            "far beyond anything the arm could meet", 0.0, "qfrc_fluid", "current too strong",
        )

    controller = make_controller("idc", still, plant.opt.timestep, bandwidth=HOLD_BANDWIDTH)
    zeros = np.zeros(6)
    # Holding still: one feedforward row serves every step; the plant's ctrlrange saturates.
    hold = controller.feedforward(q_hold, zeros, zeros)
    views = index.views(data)
    control = controller.fast_step(views.q, views.qd, views.ctrl)
    tcp_start = data.site_xpos[index.tcp_site].copy()
    deflection = [0.0]

    def measure(data: mujoco.MjData, step: int) -> None:
        deflection[0] = max(deflection[0], float(np.linalg.norm(data.site_xpos[index.tcp_site] - tcp_start)))

    steps = int(round(duration / plant.opt.timestep))
    ticks = Ticks(1, on_tick=measure, field=None if forcing is None else forcing.update)
    end = ClosedLoop(plant, data, control, [hold] * (steps + 1), controller.commanded_torque, ticks).run()
    if end.interrupted is not None:
        raise end.interrupted
    if not end.complete:
        raise DivergenceError(
            f"the simulation diverged at t = {end.steps * plant.opt.timestep:.3f} s (MuJoCo reset a non-finite state): "
            f"the current of {speed:.3g} m/s is far beyond what the arm can hold",
            end.steps * plant.opt.timestep, "qacc", "current too strong",
        )
    wall = end.wall_s
    deflection_final = float(np.linalg.norm(data.site_xpos[index.tcp_site] - tcp_start))
    return WaterReport(
        current=current.tolist(),
        holding_torque_dry=statics["dry"].tolist(),
        holding_torque_wet=statics["wet"].tolist(),
        drag_torque=drag.tolist(),
        drag_torque_strip_theory=strip_drag_generalized_forces(q_hold, zeros, current if field is None else field.velocity, arm=arm).tolist(),
        inertia_dry=inertia["dry"].tolist(),
        inertia_wet=inertia["wet"].tolist(),
        tcp_deflection_max_mm=1e3 * max(deflection[0], deflection_final),
        tcp_deflection_final_mm=1e3 * deflection_final,
        joint_error_final=(q_hold - data.qpos[index.qpos]).tolist(),
        sim_time_s=steps * plant.opt.timestep,
        wall_time_s=wall,
        current_field=None if field is None else field.describe(),
    )


def format_report(report: WaterReport) -> str:
    """A readable table of the report."""
    speed = float(np.linalg.norm(report.current))
    where = "" if report.current_field is None else f" at the arm's base, in the {report.current_field['kind']} field (each link in its own flow)"
    lines = [
        f"Bravo 7 in the smolt tank, held at its ready pose; current {speed:.2f} m/s, velocity {np.round(report.current, 3).tolist()} m/s (world){where}",
        "",
        f"{'joint':>6} {'hold dry':>10} {'hold wet':>10} {'drag':>9} {'drag strip':>11} {'I dry':>8} {'I wet':>8}",
        f"{'':>6} {'[N m]':>10} {'[N m]':>10} {'[N m]':>9} {'[N m]':>11} {'[kg m2]':>8} {'[kg m2]':>8}",
    ]
    for k in range(6):
        lines.append(
            f"{'q' + str(k + 1):>6} {report.holding_torque_dry[k]:10.3f} {report.holding_torque_wet[k]:10.3f} "
            f"{report.drag_torque[k]:9.3f} {report.drag_torque_strip_theory[k]:11.3f} "
            f"{report.inertia_dry[k]:8.4f} {report.inertia_wet[k]:8.4f}"
        )
    dry, wet = np.abs(report.holding_torque_dry), np.abs(report.holding_torque_wet)
    lines += [
        "",
        f"buoyancy relief of the largest holding torque: {100 * (1 - wet.max() / dry.max()):.1f} %",
        f"controller knows still water, not the current: tool pushed {report.tcp_deflection_max_mm:.2f} mm at most, "
        f"{report.tcp_deflection_final_mm:.2f} mm at the end of {report.sim_time_s:.1f} s",
        f"simulated {report.sim_time_s:.1f} s in {report.wall_time_s:.2f} s wall ({report.sim_time_s / report.wall_time_s:.0f}x real time)",
    ]
    return "\n".join(lines)


def report_dict(report: WaterReport) -> dict:
    """JSON-ready dict."""
    return asdict(report)
