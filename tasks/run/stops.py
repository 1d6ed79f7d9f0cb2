"""How a run stopped short: a blow-up named with its likely cause, a signal, and what is
kept of the recording (the events it reached, its finite ticks)."""

from __future__ import annotations

import math
import signal

import mujoco
import numpy as np

import bravo_sim
from bravo_sim.errors import DivergenceError
from bravo_sim.recording.recording import Recording
from bravo_sim.tasks.run.config import RunConfig
from bravo_sim.tasks.run.loop import LOG_EVERY, LoopEnd


def holding_torque_ratio(model: mujoco.MjModel, q: np.ndarray, limits: np.ndarray,
                         applied: np.ndarray | None = None) -> tuple[float, int]:
    """Largest |torque| / limit needed to hold the arm still at ``q`` in ``model``'s water
    and current (gravity, buoyancy, the current's drag), and the joint index needing it;
    ``applied`` [N m] (6,) is a further force on the arm's joints (a current field's local
    correction at ``q``)."""
    data = mujoco.MjData(model)
    index = bravo_sim.ArmIndex.of(model)
    data.qpos[index.qpos] = q
    mujoco.mj_inverse(model, data)
    needed = data.qfrc_inverse[index.dof] if applied is None else data.qfrc_inverse[index.dof] - applied
    ratio = np.abs(needed) / limits
    if not np.all(np.isfinite(ratio)):
        return math.inf, int(np.argmax(~np.isfinite(ratio)))
    return float(ratio.max()), int(np.argmax(ratio))


def likely_cause(config: RunConfig, holding: float) -> str:
    speed = math.hypot(*config.current)  # no overflow for a current near the largest float
    if config.controller_model == "nominal" and config.drag_factor > 1e3:
        return f"the nominal model's drag factor {config.drag_factor:g} makes the controller's torques blow up"
    if holding > 1.0:
        needs = f"{holding:.3g}x" if math.isfinite(holding) else "beyond any multiple of"
        return (f"the {speed:g} m/s current needs {needs} the motors' torque just to hold the arm: "
                "far beyond what the arm can work in")
    return "forces too large for the 2 ms step (an extreme current, turbulence or model error?)"


def mark_the_stop(recording: Recording, end: LoopEnd, config: RunConfig, holding: float,
                   sim_time: float, dt: float) -> DivergenceError | None:
    """Keep only the events a run reached, add its stop (diverged, interrupted) to them and
    cut the recording to its finite ticks; the divergence, if the run diverged."""
    bad, interrupted = end.bad_state, end.interrupted
    last_tick = float(recording.time[recording.count - 1]) if recording.count else 0.0
    # A run stopped early never reached the plan's later phase changes and jaw commands: the
    # log holds only what happened (half a step's slack for the float sums of the plan's times).
    recording.events[:] = [event for event in recording.events if event[0] <= sim_time + 0.5 * dt]
    divergence = None
    if bad:  # MuJoCo's bad-state warnings, or a commanded torque that is not finite
        quantity, cause = bad[0], likely_cause(config, holding)
        divergence = DivergenceError(
            f"simulation diverged at t = {sim_time:.3f} s: {quantity} non-finite or huge "
            f"(detected within the last {1e3 * LOG_EVERY * dt:.0f} ms); likely cause: {cause}",
            sim_time, quantity, cause,
        )
        recording.events.append((last_tick, f"diverged: {divergence}"))
    if interrupted is not None:
        name = signal.Signals(getattr(interrupted, "signum", signal.SIGINT)).name
        recording.events.append((last_tick, f"interrupted by {name} at t = {sim_time:.3f} s"))
    recording.count = finite_prefix(recording)
    return divergence


def finite_prefix(recording: Recording) -> int:
    """How many leading ticks hold only finite raw values (the log gets no NaN)."""
    n = recording.count
    raw = (recording.qpos, recording.qvel, recording.ctrl, recording.tau_cmd, recording.current)
    good = np.ones(n, bool)
    for array in raw:
        good &= np.all(np.isfinite(array[:n].reshape(n, -1)), axis=1)
    return n if good.all() else int(np.argmin(good))
