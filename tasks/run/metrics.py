"""What a run is judged by: its metrics from the recording, the success criteria, and
their JSON-safe form."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np

import bravo_sim

if TYPE_CHECKING:
    from bravo_sim.errors import DivergenceError
    from bravo_sim.tasks.run.config import RunConfig
    from bravo_sim.tasks.run.loop import LoopEnd
    from bravo_sim.tasks.scenarios.plan import Plan

FISH_HELD_DISTANCE = 0.03
"""[m] Fish centre within this of the tcp counts as held."""
FISH_LIFTED_CLEARANCE = 0.05
"""[m] ... and its centre this much above where it lay counts as lifted clear."""
JOINT_LIMIT_TOLERANCE = 1e-3
"""[rad] Joint-range excess the case studies tolerate (MuJoCo's soft limits give a little)."""
CONTACT_TOLERANCE = 1e-3
"""[m] Deepest unintended contact the case studies tolerate."""

WALL_CLOCK_KEYS = (
    "wall_time_s", "loop_wall_time_s", "loop_cpu_time_s", "reconstruction_wall_time_s", "reconstruction_cpu_time_s",
    "log_wall_time_s", "log_cpu_time_s", "real_time_factor", "planning_time_s", "log",
)
"""Metrics that depend on the machine or the output path, not on the simulation: kept out
of the log, so that the same run and seed give the same log bytes."""

STATUSES = ("ok", "failed", "diverged", "interrupted")
"""ok: every success criterion met; failed: some missed; diverged: the simulation blew up;
interrupted: stopped by SIGINT/SIGTERM."""


def json_safe(value):
    """``value`` with every non-finite float replaced by None (JSON has no NaN/Infinity)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def torque_ratio(torque: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """Joint torques [N m] (n, 6) over their motors' limits [N m] (6,), signed: beyond +-1
    the motor saturates (``max_torque_ratio`` is the largest magnitude of the commanded one)."""
    return np.asarray(torque, dtype=float) / np.asarray(limits, dtype=float)


def compute_metrics(plan, config, plant: mujoco.MjModel, rec, data, fish: int, fish_start, limits, sim_time: float) -> dict:
    """Metrics of a finished (or stopped) run; ``success`` judges the scenario's criteria.

    ``missed`` lists each criterion the run missed with the figure that missed it (e.g.
    ``"circle: max path error 21.7 mm > 5 mm"``); ``success`` is true when it is empty.

    Args:
        plan: The :class:`bravo_sim.tasks.scenarios.plan.Plan` followed.
        config: Its :class:`bravo_sim.tasks.run.runner.RunConfig`.
        plant: The simulated model.
        rec: The reconstructed recording (``count`` may be 0 if it stopped at once).
        data: The plant's data at the end.
        fish: Fish body id.
        fish_start: Where the fish lay [m].
        limits: Motor torque limits [N m] (6,).
        sim_time: Simulated time [s].
    """
    result: dict = {"scenario": plan.scenario, "success": False}
    tracking, excess, contact = _tracking(rec, plant, config, limits, sim_time)
    result.update(tracking)
    result.update(
        sim_time_s=sim_time,
        planned_limit_ratio=plan.limit_check.worst if plan.limit_check else None,
        torque_limits_nm=[float(v) for v in limits],
        joint_limit_excess_rad=excess,
        deepest_unintended_contact_mm=1e3 * contact,
    )
    missed = [] if rec.count else ["no control tick was recorded"]
    result["phases"] = _phase_errors(plan, rec, missed)
    if plan.scenario == "fish_pickup":
        result.update(_fish_held(plant, data, fish, fish_start, missed))
    if plan.scenario in ("fish_pickup", "tank_cleaning"):
        if not excess <= JOINT_LIMIT_TOLERANCE:
            missed.append(f"joint-range excess {1e3 * excess:.2f} mrad > {1e3 * JOINT_LIMIT_TOLERANCE:g} mrad")
        if config.contacts and not contact <= CONTACT_TOLERANCE:  # the case studies must be collision-free
            missed.append(f"unintended contact {1e3 * contact:.2f} mm deep > {1e3 * CONTACT_TOLERANCE:g} mm")
    if plan.thesis_reference:
        result["thesis"] = plan.thesis_reference
        missed.extend(_thesis_missed(plan, result["final_tcp_error_mm"], result["max_tcp_error_mm"]))
    result["success"] = not missed
    result["missed"] = missed
    return result


TRACKING_KEYS = ("rms_tcp_error_mm", "max_tcp_error_mm", "final_tcp_error_mm", "rms_joint_error_rad",
                 "max_joint_error_rad", "max_torque_ratio", "time_in_saturation_s")
"""The tracking metrics, None when no tick was recorded."""


def _tracking(rec, plant: mujoco.MjModel, config, limits, sim_time: float) -> tuple[dict, float, float]:
    """Tracking errors and torque use at the ticks; the joint-range excess [rad] and the
    deepest unintended contact [m]."""
    n = rec.count
    if not n:
        return dict.fromkeys(TRACKING_KEYS), 0.0, 0.0
    lower, upper = plant.jnt_range[:6].T
    tcp_err = np.linalg.norm(rec.tcp_pos - rec.tcp_ref_pos, axis=1)
    joint_err = np.abs(rec.q_ref - rec.q)
    ratio = np.abs(torque_ratio(rec.tau_cmd, limits))
    saturated = np.any(ratio >= 1.0, axis=1)
    # Each tick stands for the steps until the next one (the last until the end).
    covered = np.diff(np.append(rec.time, max(sim_time, float(rec.time[-1]))))
    excess = float(np.max(np.maximum(rec.q - upper, lower - rec.q).clip(min=0))) if config.joint_limits else 0.0
    contact = float(rec.unintended_contact.max())
    tracking = dict(
        rms_tcp_error_mm=1e3 * float(np.sqrt(np.mean(tcp_err**2))),
        max_tcp_error_mm=1e3 * float(tcp_err.max()),
        final_tcp_error_mm=1e3 * float(tcp_err[-1]),
        rms_joint_error_rad=float(np.sqrt(np.mean(joint_err**2))),
        max_joint_error_rad=float(joint_err.max()),
        max_torque_ratio=float(ratio.max()),
        time_in_saturation_s=float(covered[saturated].sum()),
    )
    return tracking, excess, contact


def _phase_errors(plan, rec, missed: list[str]) -> dict:
    """Each phase's path error (phases with a path and ticks), noting those beyond tolerance in ``missed``."""
    phases = {}
    for phase in plan.phases:
        mask = (rec.time >= phase.start) & (rec.time <= phase.end) if rec.count else np.zeros(0, bool)
        if phase.curve is None or not mask.any():
            continue
        distance = phase.curve.distance(rec.tcp_pos[mask])
        phases[phase.name] = {"max_path_error_mm": 1e3 * float(distance.max()), "tolerance_mm": 1e3 * phase.tolerance,
                              "path": phase.curve.as_dict()}
        if not distance.max() <= phase.tolerance:
            missed.append(f"{phase.name}: max path error {1e3 * distance.max():.1f} mm > {1e3 * phase.tolerance:g} mm")
    return phases


def _fish_held(plant: mujoco.MjModel, data, fish: int, fish_start, missed: list[str]) -> dict:
    """fish_pickup's criteria: the fish held at the tcp and lifted clear."""
    tcp = bravo_sim.ArmIndex.of(plant).tcp_site
    held = float(np.linalg.norm(data.xpos[fish] - data.site_xpos[tcp]))
    lifted = float(data.xpos[fish][2] - fish_start[2])
    if not held <= FISH_HELD_DISTANCE:
        missed.append(f"fish not held: {1e3 * held:.1f} mm from the tcp > {1e3 * FISH_HELD_DISTANCE:g} mm")
    if not lifted >= FISH_LIFTED_CLEARANCE:
        shown = round(1e3 * lifted, 1) + 0.0  # + 0.0: no "-0.0"
        missed.append(f"fish not lifted: {shown:.1f} mm < {1e3 * FISH_LIFTED_CLEARANCE:g} mm")
    return {"fish_to_tcp_mm": 1e3 * held, "fish_lifted_mm": 1e3 * lifted}


def _thesis_missed(plan, final: float | None, worst: float | None) -> list[str]:
    """The thesis replays' criterion: better than the thesis' own end (pickup) or worst (cleaning) error."""
    reference = plan.thesis_reference
    if plan.scenario == "thesis_pickup" and final is not None and not final < reference["thesis_end_error_mm"]:
        return [f"final tcp error {final:.1f} mm >= the thesis' {reference['thesis_end_error_mm']:g} mm"]
    if plan.scenario == "thesis_cleaning" and worst is not None and not worst < reference["thesis_max_error_mm"]:
        return [f"max tcp error {worst:.1f} mm >= the thesis' {reference['thesis_max_error_mm']:g} mm"]
    return []


def run_metrics(metrics: dict, plan: Plan, config: RunConfig, divergence: DivergenceError | None, end: LoopEnd,
                 holding: float, reconstruction: tuple[float, float], sim_time: float) -> dict:
    """The run's JSON-ready metrics: :func:`compute_metrics`' with the status, the error, the
    timings ([s], (wall, cpu) each) and the run's parameters."""
    interrupted = end.interrupted
    status = "diverged" if divergence else "interrupted" if interrupted is not None else "ok" if metrics["success"] else "failed"
    loop_wall, loop_cpu = end.wall_s, end.cpu_s
    return json_safe({
        "scenario": plan.scenario,
        "status": status,
        "success": status == "ok",
        "error": str(divergence) if divergence else missed_error(metrics) if status == "failed" else None,
        **{k: v for k, v in metrics.items() if k not in ("scenario", "success")},
        "holding_torque_ratio": holding,
        "loop_wall_time_s": loop_wall,
        "loop_cpu_time_s": loop_cpu,
        "reconstruction_wall_time_s": reconstruction[0],
        "reconstruction_cpu_time_s": reconstruction[1],
        "real_time_factor": sim_time / loop_wall if loop_wall > 0 else None,
        "planning_time_s": plan.planning_time_s + plan.verification_time_s,  # with its limit and collision checks
        **plan.geometry(),
        **plan.choices(),
        **parameters(config),
        "interrupted": interrupted is not None,
    })


def parameters(config: RunConfig) -> dict:
    """The run's parameters as its metrics name them (units in the names)."""
    return {
        "water": config.water,
        "current_m_s": list(map(float, config.current)),
        "controller": config.controller,
        "controller_model": config.controller_model,
        "drag_factor": config.drag_factor if config.controller_model == "nominal" else None,
        "seed": config.seed,
        "turbulence": config.turbulence,
        "turbulence_time_s": config.turbulence_time,
        "encoder_noise_rad": config.encoder_noise,
        "encoder_resolution_rad": config.encoder_resolution,
        "drag_model": config.drag_model,
        "arm": config.arm,
        **({"current_field": config.field().describe()} if config.current_field != "uniform" else {}),
    }


def missed_error(metrics: dict) -> str:
    """What a failed run's ``error`` says: each criterion it missed, with the figure."""
    return "missed " + "; ".join(metrics["missed"])
