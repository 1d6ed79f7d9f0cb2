"""Run a plan in the tank: plant, controller, reference, recording, metrics, log.

The loop touches only preallocated arrays: the reference, the turbulent current and the
encoder noise are pre-sampled, the controller writes into its own buffers, and recording
copies a few arrays every log tick. Every tick the loop also reads MuJoCo's bad-state
warnings and the commanded torque: a blow-up stops the run as ``diverged`` instead of
running on through MuJoCo's automatic resets. SIGINT and SIGTERM stop it as
``interrupted``; either way what was simulated is reconstructed and logged with signals
deferred, so the log is finished even under a second Ctrl-C.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

import bravo_sim
from bravo_sim import FISH_BODY, InvalidArgumentError
from bravo_sim.runtime import interrupts
from bravo_sim.errors import DivergenceError, OutputWriteError
from bravo_sim.runtime.outputs import PendingFile
from bravo_sim.recording.recording import Recorder, Recording
from bravo_sim.water.turbulence import turbulent_current
from bravo_sim.controllers.factory import make_controller
from bravo_sim.controllers.models import controller_model, knows_the_field
from bravo_sim.controllers.protocol import Controller
from bravo_sim.tasks.run.metrics import WALL_CLOCK_KEYS, compute_metrics, json_safe
from bravo_sim.tasks.run.config import LiveOptions, RunConfig  # noqa: F401 (re-exported: the runner's API)
from bravo_sim.tasks.run.events import plan_events
from bravo_sim.tasks.run.loop import LOG_EVERY, ClosedLoop, LoopEnd, Ticks
from bravo_sim.tasks.run.metrics import run_metrics
from bravo_sim.tasks.run.stops import holding_torque_ratio, mark_the_stop
from bravo_sim.tasks.scenarios.plan import Plan

if TYPE_CHECKING:
    from bravo_sim.recording.live import LiveView

logger = logging.getLogger(__name__)

LIVE_LINGER = 0.2
"""[s] The live server stays up this long after the last message: stopping it at once drops
what is still queued (the run's /metrics)."""


@dataclass
class RunResult:
    """Metrics and what was recorded.

    Attributes:
        metrics: JSON-ready summary (see :func:`run`); ``status`` is one of
            :data:`bravo_sim.tasks.run.metrics.STATUSES`.
        recording: The recorded ticks.
        model: The plant.
        log_path: Where the MCAP log went, if written.
    """

    metrics: dict
    recording: Recording
    model: mujoco.MjModel
    log_path: Path | None = None


def tool_poses(kinematics: mujoco.MjModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The tool centre point's pose at each row of ``q`` (n, 6) [rad], by MuJoCo's forward
    kinematics of ``kinematics`` (a run's desired tool, a served session's): positions (n, 3)
    [m] and quaternions (n, 4) (w, x, y, z)."""
    data = mujoco.MjData(kinematics)
    tcp = kinematics.site(bravo_sim.TCP_SITE).id
    pos = np.zeros((len(q), 3))
    quat = np.zeros((len(q), 4))
    for i, row in enumerate(q):
        data.qpos[:6] = row
        mujoco.mj_kinematics(kinematics, data)
        pos[i] = data.site_xpos[tcp]
        mujoco.mju_mat2Quat(quat[i], data.site_xmat[tcp])
    return pos, quat


@dataclass
class _Setup:
    """A run made ready: the plant at its start, the controller, the loop and what the end needs."""

    plant: mujoco.MjModel
    data: mujoco.MjData
    ctrl_model: mujoco.MjModel
    limits: np.ndarray
    holding: float
    recorder: Recorder
    fish: int
    fish_start: np.ndarray
    loop: ClosedLoop
    view: LiveView | None


def load_plant(config: RunConfig) -> tuple[mujoco.MjModel, mujoco.MjData, bravo_sim.ArmIndex]:
    """The plant ``config`` asks for (its water, current, joint ranges, contacts, drag model and
    arm), its data at the ``stowed`` keyframe (not yet forwarded) and its :class:`~bravo_sim.ArmIndex`:
    what a run and a served session (:mod:`bravo_sim.tasks.serve`) both start from."""
    field = config.field()
    plant = bravo_sim.load_model(
        water=config.water, current=config.current if field is None else (0.0, 0.0, 0.0), joint_limits=config.joint_limits,
        contacts=config.contacts, drag=config.drag_model, arm=config.arm, current_field=field,
    )
    data = mujoco.MjData(plant)
    index = bravo_sim.ArmIndex.of(plant)
    mujoco.mj_resetDataKeyframe(plant, data, plant.key("stowed").id)
    return plant, data, index


def make_run_controller(config: RunConfig, plant: mujoco.MjModel, index: bravo_sim.ArmIndex,
                        forcing: bravo_sim.FieldForcing | None = None) -> tuple[Controller, mujoco.MjModel, np.ndarray]:
    """The controller ``config`` asks for, on its controller model, stepping at the plant's
    timestep and saturating at the plant's motor limits. In a current field (``forcing``, the
    plant's) the ``exact`` model knows its wind and its local correction.

    Returns:
        The controller, its model of the arm and the motor limits [N m] (6,).
    """
    field = None if forcing is None else forcing.field
    ctrl_model = controller_model(config.controller_model, config.water, config.current, config.drag_factor, drag=config.drag_model,
                                  arm=config.arm, current_field=field)
    limits = plant.actuator_ctrlrange[index.actuators, 1].copy()
    controller = make_controller(config.controller, ctrl_model, plant.opt.timestep, limits)
    if forcing is not None and knows_the_field(config.controller_model):
        controller.know_force(forcing.known[index.dof_slice])
    return controller, ctrl_model, limits


def field_forcing(config: RunConfig, plant: mujoco.MjModel, data: mujoco.MjData, index: bravo_sim.ArmIndex,
                  ticks: int, rng: np.random.Generator) -> bravo_sim.FieldForcing | None:
    """The plant's current-field forcing for ``ticks + 1`` ticks (its turbulence drawn from
    ``rng``), the tcp its first site; None for the uniform current."""
    field = config.field()
    if field is None:
        return None
    from bravo_sim.flow.forcing import relative_fluctuation

    fluctuation = None
    if config.turbulence > 0:
        fluctuation = relative_fluctuation(config.turbulence, config.turbulence_time, LOG_EVERY * plant.opt.timestep, ticks + 1, rng)
    return bravo_sim.FieldForcing(plant, data, field, fluctuation, sites=(index.tcp_site,))


def _plant_at_start(plan: Plan, config: RunConfig) -> tuple[mujoco.MjModel, mujoco.MjData, bravo_sim.ArmIndex]:
    plant, data, index = load_plant(config)
    data.qpos[index.qpos] = plan.start
    data.qpos[index.jaw_qpos] = plan.jaw_commands[0][1]
    plan.place(plant, data)  # the fish where it lies, the wall patch where it is cleaned
    mujoco.mj_forward(plant, data)
    if abs(plan.trajectory.dt - plant.opt.timestep) > 1e-12:
        raise InvalidArgumentError(f"plan sampled every {plan.trajectory.dt} s but the plant steps {plant.opt.timestep} s")
    return plant, data, index


def _prepare(plan: Plan, config: RunConfig, on_tick, live: LiveOptions | None) -> _Setup:
    """The plant at the plan's start, the controller, the pre-sampled reference, current and
    encoder noise, the recorder and the loop over them (and the live view, if asked)."""
    plant, data, index = _plant_at_start(plan, config)
    dt = plant.opt.timestep
    traj = plan.trajectory
    steps = len(traj.q) - 1
    ticks = steps // LOG_EVERY
    turbulence_rng, encoder_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(config.seed).spawn(2))
    forcing = field_forcing(config, plant, data, index, ticks, turbulence_rng)
    if forcing is not None:
        forcing.update(0)  # the start pose's local flow, for the holding check
    controller, ctrl_model, limits = make_run_controller(config, plant, index, forcing)
    applied = None if forcing is None else forcing.generalized[index.dof]
    holding, holding_joint = holding_torque_ratio(plant, plan.start, limits, applied)
    if holding > 1.0:
        logger.warning(
            "the current needs %s joint%d's torque limit (%.1f N m) to hold the start pose: the arm cannot hold it",
            f"{holding:.3g} x" if math.isfinite(holding) else "beyond any multiple of", holding_joint + 1, limits[holding_joint],
        )
    jaw = plan.jaw_command_at(traj.times)
    feedforward = controller.feedforward(traj.q, traj.qd, traj.qdd)
    turbulent = False
    if forcing is None:
        tick_current = turbulent_current(
            np.asarray(config.current, dtype=float), config.turbulence, config.turbulence_time, LOG_EVERY * dt, ticks + 1, turbulence_rng
        )
        turbulent = config.turbulence > 0 and np.any(tick_current != tick_current[0])
    fish = plant.body(FISH_BODY).id
    recorder = Recorder(plant, index, ticks + 2, intended_contact_bodies=(fish,), forcing=forcing)
    recorder.recording.events.extend(plan_events(plan))
    fish_start = data.xpos[fish].copy()
    view = start_live(live, plant, index, fish) if live is not None else None
    if view is not None:
        on_tick = _live_hook(view, recorder.recording, controller.commanded_torque, traj, on_tick)
    views = index.views(data)
    control = _control(controller, views, config, encoder_rng, steps)
    tick_jaw = jaw[: ticks * LOG_EVERY : LOG_EVERY]  # jaw commands take effect on the 50 Hz ticks
    loop = ClosedLoop(plant, data, control, feedforward, controller.commanded_torque, Ticks(
        LOG_EVERY, jaw=tick_jaw, jaw_actuator=index.jaw_actuator, set_jaw=controller.set_jaw, jaw_view=views.jaw,
        wind=list(tick_current) if turbulent else None, field=None if forcing is None else forcing.update,
        record=recorder.record, on_tick=on_tick,
    ))
    return _Setup(plant, data, ctrl_model, limits, holding, recorder, fish, fish_start, loop, view)


def _control(controller, views: bravo_sim.ArmViews, config: RunConfig, rng: np.random.Generator,
             steps: int) -> Callable[[np.ndarray], None]:
    """The controller's step bound to the plant's views (no fancy indexing, no allocation
    in the loop), reading the encoders first if they are not ideal."""
    q_view, qd_view, ctrl_view = views.q, views.qd, views.ctrl
    encoder = config.encoder
    q_read = q_view if encoder.ideal else np.zeros(6)
    control = controller.fast_step(q_read, qd_view, ctrl_view)
    if encoder.ideal:
        return control
    # The controller reads the encoders once per step: the reading of step k is drawn from
    # row k, so the loop stays the same with or without them.
    read, step_index = encoder.reader(q_view, q_read, encoder.sample_noise(rng, steps + 1)), itertools.count()

    def read_then_control(row: np.ndarray) -> None:
        read(next(step_index))
        control(row)

    return read_then_control


def _live_hook(view: LiveView, recording: Recording, commanded: np.ndarray, traj, user_tick):
    """The tick hook that serves the live view, then calls the caller's."""
    traj_q, traj_qd = traj.q, traj.qd
    due = sorted(recording.events)  # sent as they fall due, so a viewer that joins late sees the later ones

    def on_tick(data: mujoco.MjData, tick: int) -> None:
        k = tick * LOG_EVERY
        view.tick(data, commanded, traj_q[k], traj_qd[k])
        while due and due[0][0] <= data.time:
            view.event(*due.pop(0))
        if user_tick is not None:
            user_tick(data, tick)

    return on_tick


def run(
    plan: Plan,
    config: RunConfig,
    log_path: str | Path | PendingFile | None = None,
    metadata: dict | None = None,
    on_tick: Callable[[mujoco.MjData, int], None] | None = None,
    live: LiveOptions | None = None,
) -> RunResult:
    """Simulate ``plan`` under ``config``.

    Metrics (all in the JSON, no NaN; their schema: :class:`bravo_sim.tasks.run.metrics.RunMetrics`):
    scenario, status, success, error, rms/max/final tcp error [mm] (against the desired tool
    pose, at the 50 Hz log ticks), rms/max joint error [rad], max |tau| / tau_limit
    (commanded, before saturation) and time in saturation [s], the holding torque ratio at
    the start (what the current needs vs the motors), duration (simulated) [s], wall time
    [s], real-time factor of the loop, the deepest unintended contact [mm], joint-limit
    excess [rad], per-phase path errors [mm], planning time, the planned reference's limit
    check, and the run's parameters and seed.

    Args:
        plan: What to follow.
        config: Plant, controller, randomness.
        log_path: Where the MCAP log goes (a path or a reserved :class:`PendingFile`), or None.
        metadata: Extra string metadata for the log.
        on_tick: Called with the plant's data and the tick number after each tick is recorded;
            it may pace the loop.
        live: Serve the run to Foxglove as it runs, paced (the log is still written).

    Raises:
        Interrupted: On SIGINT/SIGTERM (as installed by :func:`bravo_sim.runtime.interrupts.install`;
            a plain KeyboardInterrupt otherwise), after the log is written; ``.result``
            holds this run's :class:`RunResult`. A signal that came once the loop had ended
            (while the run was reconstructed and logged) is raised too, after the log; its
            result is the run as it ended (``metrics["interrupted"]`` False, the log says the same).
        OutputWriteError: The log could not be written (no space left...); nothing of it is
            left, ``metrics["log"]`` is None and ``metrics["output_error"]`` says why.
        DivergenceError: The simulation blew up; ``.result`` holds the run up to then.
    """
    pending = log_path if isinstance(log_path, PendingFile) or log_path is None else PendingFile(log_path, "log")
    setup = _prepare(plan, config, on_tick, live)
    started = time.perf_counter()
    end = setup.loop.run()
    dt = setup.plant.opt.timestep
    sim_time = end.steps * dt
    divergence = mark_the_stop(setup.recorder.recording, end, config, setup.holding, sim_time, dt)
    result, write_error, late = _finish(plan, config, setup, end, divergence, pending, metadata, started)
    for stop in (end.interrupted, late, write_error, divergence):
        if stop is not None:
            stop.result = result
            raise stop
    return result


def _finish(plan: Plan, config: RunConfig, setup: _Setup, end: LoopEnd, divergence: DivergenceError | None,
            pending: PendingFile | None, metadata: dict | None, started: float):
    """Reconstruct what was simulated, judge it and write its log, with signals deferred.

    Returns:
        The result, the log's write error (or None) and a signal that came while this ran
        (or None: it is raised by the caller, after the result is complete).
    """
    plant, recorder, view = setup.plant, setup.recorder, setup.view
    dt, steps = plant.opt.timestep, len(plan.trajectory.q) - 1
    sim_time = end.steps * dt
    path = write_error = result = None
    metrics: dict = {"scenario": plan.scenario, "status": "failed", "success": False}
    try:
        # Reconstruction and the write are short and must not be cut: signals wait for their end.
        with interrupts.deferred():
            try:
                began = time.perf_counter(), time.process_time()
                recording = recorder.recording
                tick_steps = np.minimum(np.round(recording.time[: recording.count] / dt).astype(int), steps)
                traj = plan.trajectory
                rec = recorder.finish(tool_poses(setup.ctrl_model, traj.q[tick_steps]), (traj.q[tick_steps], traj.qd[tick_steps]))
                reconstruction = time.perf_counter() - began[0], time.process_time() - began[1]
                metrics = compute_metrics(plan, config, plant, rec, setup.data, setup.fish, setup.fish_start, setup.limits, sim_time)
                metrics = run_metrics(metrics, plan, config, divergence, end, setup.holding, reconstruction, sim_time)
            finally:
                if pending is not None:
                    path, write_error = _write(pending, plant, recorder.recording, metrics, metadata, plan.scenario, config.field())
                metrics["log"] = str(path) if path else None
                if write_error is not None:
                    metrics["output_error"] = str(write_error)
                metrics["wall_time_s"] = time.perf_counter() - started
                if view is not None:
                    view.metrics(sim_time, {k: v for k, v in json_safe(metrics).items() if k not in WALL_CLOCK_KEYS})
                    time.sleep(LIVE_LINGER)
                    view.close()
            result = RunResult(metrics, recorder.recording.view(), plant, path)
    except KeyboardInterrupt as exc:
        if result is None:
            raise
        # A signal while the run's end was recorded: the run ended as it did (its metrics and
        # log say how); the signal is raised with the result, for the caller to report it whole.
        return result, write_error, exc
    return result, write_error, None


def _write(pending: PendingFile, plant: mujoco.MjModel, recording: Recording, metrics: dict, metadata: dict | None,
           scenario: str, field=None) -> tuple[Path | None, OutputWriteError | None]:
    """Write the log (its metrics without the machine's clocks: same run, same bytes), timing it
    into ``metrics``; the path, or the write's error."""
    # Imported here, not with the runner: the log writer and the Foxglove SDK take ~0.06 s to
    # import, which a run without a log (--no-log, a sweep without logs) never needs.
    from bravo_sim.recording.mcap_log import write_log

    logged = {k: v for k, v in json_safe(metrics).items() if k not in WALL_CLOCK_KEYS}
    began = time.perf_counter(), time.process_time()
    path = error = None
    try:
        path = write_log(pending, plant, recording, logged, {**(metadata or {}), "scenario": scenario}, field=field)
    except OutputWriteError as exc:
        error = exc
    finally:
        pending.discard()
    metrics["log_wall_time_s"] = time.perf_counter() - began[0]
    metrics["log_cpu_time_s"] = time.process_time() - began[1]
    return path, error


def start_live(options: LiveOptions, plant: mujoco.MjModel, index, fish: int) -> LiveView:
    """The live view of ``plant`` on 127.0.0.1, announced (``bravo-sim run --live`` and
    ``bravo-sim serve --live`` alike); the fish's contacts with the arm are intended ones.

    Raises:
        InvalidArgumentError: The port cannot be listened on (one line: choose another).
    """
    from bravo_sim.recording.live import LiveView

    try:
        view = LiveView(plant, port=options.port, speed=options.speed, index=index, intended_contact_bodies=(fish,))
    except RuntimeError as exc:  # foxglove-sdk's bind error
        raise InvalidArgumentError(f"live view cannot listen on 127.0.0.1:{options.port} ({exc}): choose another --port (0: any free)") from None
    if options.announce is not None:
        options.announce(view.url)
    return view
