"""``bravo-sim run``: a case study or a thesis replay, planned, simulated, logged and reported.

Every check that needs no MuJoCo comes first (:func:`check_arguments`); the log's path is
reserved before simulating, and what could not be written is said in one line (exit 4).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from bravo_sim import limits
from bravo_sim.errors import DivergenceError, InvalidArgumentError, OutputWriteError
from bravo_sim.names import ARM_NAMES, CURRENT_FIELD_NAMES, DEFAULT_ARM, DEFAULT_CURRENT_FIELD, DEFAULT_DRAG_MODEL, DRAG_MODEL_NAMES
from bravo_sim.runtime import interrupts
from bravo_sim.controllers.catalog import CONTROLLER_MODELS, CONTROLLERS, NOMINAL_DRAG_FACTOR
from bravo_sim.tasks.cli.exit_codes import EXIT_DIVERGED, EXIT_FAILED, EXIT_OK, EXIT_OUTPUT
from bravo_sim.tasks.cli.validators import ARM_HELP, finite_float, non_negative, path, port, positive, seed
from bravo_sim.tasks.outputs import headless
from bravo_sim.tasks.scenarios.catalog import SCENARIOS, validate_scenario


def add_parser(sub) -> None:
    """Register ``run``."""
    run = sub.add_parser("run", help="run a case study or a thesis replay; log it and report")
    run.add_argument("scenario", metavar="SCENARIO", help="one of: " + ", ".join(SCENARIOS))
    run.add_argument("--current", type=finite_float, default=None, metavar="SPEED",
                     help="mean current speed [m/s] (default: 0.3 for the case studies, 1.0 for the thesis replays)")
    run.add_argument("--current-direction", type=finite_float, nargs=3, default=(0.0, 1.0, 0.0), metavar=("X", "Y", "Z"),
                     help="current direction in the world frame (default 0 1 0)")
    run.add_argument("--current-field", choices=CURRENT_FIELD_NAMES, default=DEFAULT_CURRENT_FIELD,
                     help="uniform: the current everywhere (default); ras: the tank's rotational flow, --current its wall speed "
                          "at mid-depth; grid: a measured or computed field from --field-file")
    run.add_argument("--field-file", type=path, default=None, metavar="PATH",
                     help="the grid field's CSV (columns x,y,z,u,v,w) or NPZ (points, velocities) file [m, m/s]")
    run.add_argument("--no-water", action="store_true", help="no water effects at all (the thesis' comparison)")
    run.add_argument("--controller", choices=CONTROLLERS, default="idc",
                     help="idc: inverse dynamics; robust: with a disturbance observer (default idc)")
    run.add_argument("--controller-model", choices=CONTROLLER_MODELS, default=None,
                     help="the controller's model of the arm (default: exact; nominal for the thesis replays)")
    run.add_argument("--drag-factor", type=finite_float, default=None,
                     help=f"the nominal controller model's drag error factor (default {NOMINAL_DRAG_FACTOR}; nominal only)")
    out = run.add_mutually_exclusive_group()
    out.add_argument("--log", type=path, default=None, metavar="PATH",
                     help="MCAP log path; must not exist (default logs/SCENARIO-TIME-pPID-N.mcap, unique per run)")
    out.add_argument("--no-log", action="store_true", help="do not write a log")
    run.add_argument("--plots", type=path, default=None, metavar="DIR", help="write PNG plots to DIR, named after the run")
    run.add_argument("--seed", type=seed, default=0, help="seed of the run's randomness (turbulence, encoder noise; default 0)")
    run.add_argument("--turbulence", type=non_negative, default=0.0, metavar="I",
                     help="turbulence intensity: fluctuation std per axis / mean speed (default 0: steady)")
    run.add_argument("--turbulence-time", type=positive, default=None, metavar="T",
                     help="correlation time of the fluctuation [s] (default 2)")
    run.add_argument("--encoder-noise", type=non_negative, default=0.0, metavar="SIGMA",
                     help="joint-angle reading noise, standard deviation [rad] (default 0)")
    run.add_argument("--encoder-resolution", type=non_negative, default=0.0, metavar="STEP",
                     help="joint-angle quantization step [rad] (default 0: none; a 14-bit encoder is 3.835e-4)")
    run.add_argument("--drag-model", choices=DRAG_MODEL_NAMES, default=DEFAULT_DRAG_MODEL,
                     help="ellipsoid: one proxy per link, exact in cross-flow (default); strip: plates that follow strip theory at every flow angle")
    fish = run.add_mutually_exclusive_group()
    fish.add_argument("--fish", type=finite_float, nargs=3, default=None, metavar=("X", "Y", "YAW"),
                      help="fish_pickup: the fish's pose on the floor, [m, m, rad] (default 0.42 0 1.5708)")
    fish.add_argument("--random-fish", action="store_true", help="fish_pickup: a fish pose in the reachable region, drawn from --seed")
    patch = run.add_mutually_exclusive_group()
    patch.add_argument("--patch", type=finite_float, nargs=2, default=None, metavar=("ANGLE", "HEIGHT"),
                       help="tank_cleaning: the wall patch, angle around the tank [rad] and height [m] (default 0 0)")
    patch.add_argument("--random-patch", action="store_true", help="tank_cleaning: a reachable wall patch, drawn from --seed")
    run.add_argument("--radius", type=positive, default=None, help="tank_cleaning: circle radius [m] (default: the largest that fits)")
    run.add_argument("--arm", choices=ARM_NAMES, default=DEFAULT_ARM, help=ARM_HELP)
    run.add_argument("--live", action="store_true", help="pace to real time and stream to Foxglove over WebSocket")
    run.add_argument("--port", type=port, default=8765, help="live view port on 127.0.0.1 (default 8765)")
    run.add_argument("--speed", type=positive, default=1.0, help="live pace: simulated seconds per wall second (default 1)")
    run.add_argument("--json", action="store_true", help="print one JSON object on the last line")
    run.add_argument("--video", type=path, default=None, metavar="PATH", help="write an MP4 of the run (real time, captioned)")
    run.add_argument("--camera", default="tank_view", help="video camera, name or id (default tank_view)")


def check_arguments(args: argparse.Namespace) -> None:
    """Every check that needs no MuJoCo, before anything heavy is imported."""
    validate_scenario(args.scenario)
    limits.check_run(args.encoder_noise, args.encoder_resolution, args.fish, args.radius)  # the bounds a grid's runs keep too
    settings = SCENARIOS[args.scenario]
    model = args.controller_model or settings.controller_model
    if args.drag_factor is not None:
        if not args.drag_factor > 0:
            raise InvalidArgumentError(f"drag factor must be > 0, got {args.drag_factor!r}")
        if model != "nominal":
            raise InvalidArgumentError(
                f"--drag-factor sets the nominal controller model's drag error; this run's model is {model!r}: "
                "add --controller-model nominal"
            )
    if args.no_water:
        if args.current not in (None, 0.0):
            raise InvalidArgumentError("--current needs water: drop --no-water or the current")
        if args.turbulence:
            raise InvalidArgumentError("--turbulence needs water: drop --no-water or the turbulence")
    if args.current is not None and args.current < 0:
        raise InvalidArgumentError(f"current speed must be a finite number >= 0 m/s, got {args.current!r}")
    check_field_arguments(args)
    if not any(args.current_direction):
        raise InvalidArgumentError(f"current direction must be a non-zero vector, got {list(args.current_direction)!r}")
    if (args.fish is not None or args.random_fish) and args.scenario != "fish_pickup":
        raise InvalidArgumentError(f"--fish and --random-fish apply to fish_pickup only, not {args.scenario}")
    if (args.patch is not None or args.random_patch or args.radius is not None) and args.scenario != "tank_cleaning":
        raise InvalidArgumentError(f"--patch, --random-patch and --radius apply to tank_cleaning only, not {args.scenario}")
    if args.camera != "tank_view" and not args.video:
        raise InvalidArgumentError("--camera chooses the video's camera: add --video PATH")
    if args.speed != 1.0 and not args.live:
        raise InvalidArgumentError("--speed paces the live view: add --live")
    if args.live:
        check_live_port(args.port)


def check_field_arguments(args: argparse.Namespace) -> None:
    """``--current-field`` with its companions, as ``run`` and ``water`` take them."""
    kind, no_water = args.current_field, getattr(args, "no_water", False)
    if (kind == "grid") != (args.field_file is not None):
        raise InvalidArgumentError("--current-field grid takes its velocities from --field-file PATH, and only it takes one")
    if kind != "uniform" and no_water:
        raise InvalidArgumentError(f"--current-field {kind} needs water: drop --no-water or the field")
    if kind == "grid" and args.current not in (None, 0.0):
        raise InvalidArgumentError("--current-field grid takes its velocities from its file: drop --current")
    if kind == "grid" and not os.path.isfile(args.field_file):
        raise InvalidArgumentError(f"--field-file {args.field_file}: no such file")


def check_live_port(port: int) -> None:
    """Raise InvalidArgumentError (one line) if the live view's TCP ``port`` on 127.0.0.1 is in
    use: found before anything is planned or loaded, not after (0: any free port, never checked)."""
    if not port:
        return
    import socket

    with socket.socket() as probe:
        try:
            probe.bind(("127.0.0.1", port))
        except OSError as exc:
            raise InvalidArgumentError(f"--port {port} cannot be used ({exc.strerror}): choose another (0: any free)") from None


def run(args: argparse.Namespace) -> int:
    from bravo_sim.runtime.outputs import PendingFile, check_output_directory, unique_stem

    check_arguments(args)
    if args.video:
        import bravo_sim
        from bravo_sim.tasks.outputs.video import camera_id, check_video_path

        headless.check_backend()
        check_video_path(args.video)
        camera_id(bravo_sim.load_model(), args.camera)
    pending = None
    if not args.no_log:
        pending = PendingFile(args.log or os.path.join("logs", unique_stem(args.scenario) + ".mcap"), "log")
    try:
        plot_dir = check_output_directory(args.plots, "plots", create=False) if args.plots else None
        return _simulate(args, pending, plot_dir)
    finally:
        if pending is not None:
            pending.discard()


def _simulate(args: argparse.Namespace, pending, plot_dir) -> int:
    """Plan, run and report one run; its exit code."""
    from bravo_sim.runtime.mujoco_warnings import route_to_logging

    route_to_logging()  # no MUJOCO_LOG.TXT in the user's folder; divergence is reported by bravo-sim itself
    from bravo_sim.runtime.outputs import unique_stem
    from bravo_sim.tasks.run.request import RunRequest
    from bravo_sim.tasks.scenarios.plan_cache import PlanRequest, cache_directory, cached_plan

    config = RunRequest.resolve(
        args.scenario, water=not args.no_water, current=args.current, current_direction=tuple(args.current_direction),
        controller=args.controller, controller_model=args.controller_model, drag_factor=args.drag_factor,
        turbulence=args.turbulence, turbulence_time=args.turbulence_time, encoder_noise=args.encoder_noise,
        encoder_resolution=args.encoder_resolution, seed=args.seed, drag_model=args.drag_model, arm=args.arm,
        current_field=args.current_field, field_file=args.field_file,
    ).config()
    plan, cached = cached_plan(PlanRequest(
        args.scenario, fish=args.fish, patch=args.patch, radius=args.radius, random_fish=args.random_fish,
        random_patch=args.random_patch, seed=args.seed, water=not args.no_water, arm=args.arm,
    ), cache_directory())
    say_drawn_geometry(args, plan)
    stem = pending.path.stem if pending is not None else unique_stem(args.scenario)
    how = "read from the plan cache" if cached else "planned and checked"
    print(f"bravo-sim: {args.scenario} {how} in {1e3 * (plan.planning_time_s + plan.verification_time_s):.0f} ms; simulating "
          f"{plan.trajectory.duration:.1f} s", file=sys.stderr, flush=True)
    for note in plan.choices().get("notes", []):
        print(f"bravo-sim: note: {note}", file=sys.stderr, flush=True)
    result = _simulated(args, plan, config, pending, plan.trajectory.dt)
    with interrupts.held():  # the run has ended: its outcome is decided, its reporting finished
        try:
            write_plots(result, plot_dir, stem, args.scenario, config.field())
        except OutputWriteError as exc:
            result.metrics["plots"] = []
            result.metrics["output_error"] = "; ".join(filter(None, (result.metrics.get("output_error"), str(exc))))
        report(result.metrics, args)
    return exit_code(result.metrics)


def _simulated(args: argparse.Namespace, plan, config, pending, dt: float):
    """The run's result, with its video and the live view as asked; a run that diverged or
    could not write its log is a result too (its metrics say so)."""
    from bravo_sim.tasks.run.runner import LiveOptions, run as run_plan

    live = None
    if args.live:
        live = LiveOptions(args.port, args.speed, announce=lambda url: print(live_hint(url), file=sys.stderr, flush=True))
    # The log records the run's parameters, not where its outputs went: same run, same bytes.
    parameters = {k: v for k, v in vars(args).items() if k not in ("log", "no_log", "plots", "json", "live", "port", "speed", "video", "camera")}
    video, progress, on_tick = _video(args, plan, config, dt) if args.video else (None, None, None)
    try:
        return run_plan(plan, config, pending, metadata={"config": json.dumps(parameters)}, on_tick=on_tick, live=live)
    except interrupts.Interrupted as exc:
        if exc.result is None or exc.result.metrics["interrupted"]:
            if exc.result is not None:
                with interrupts.held():
                    report(exc.result.metrics, args)
            raise
        # The signal came once the simulation had ended, while its log was written: the run is
        # complete (its log says so), so it is reported whole and ends with its own exit code.
        print(f"bravo-sim: {signal_name(exc.signum)} came after the run had ended; reporting it in full", file=sys.stderr, flush=True)
        return exc.result
    except (DivergenceError, OutputWriteError) as exc:
        if exc.result is None:
            raise
        return exc.result
    finally:
        if progress is not None:
            progress.close()
        if video is not None:
            video.close()


def _video(args: argparse.Namespace, plan, config, dt: float):
    """The run's video recorder, its progress and the tick hook that feeds both."""
    from bravo_sim.tasks.outputs.progress import Progress
    from bravo_sim.tasks.outputs.video import RunVideo
    from bravo_sim.tasks.run.loop import LOG_EVERY

    video = RunVideo(plan, config, args.video, args.camera)
    # Rendering costs ~50 ms a frame: a video run takes about twice its simulated time, so say how far it is.
    tick_time = LOG_EVERY * dt
    progress = Progress(int(plan.trajectory.duration / tick_time), "tick", f"run with video ({1e3 * tick_time:.0f} ms ticks)")

    def on_tick(data, tick: int) -> None:
        video.on_tick(data, tick)
        progress.update()

    return video, progress, on_tick


def exit_code(metrics: dict) -> int:
    """A run's exit code from its metrics: 4 if an output could not be written, else 3 diverged,
    0 ok, 1 failed (an interrupted run exits 130/143, from its signal)."""
    if metrics.get("output_error"):
        return EXIT_OUTPUT
    return {"diverged": EXIT_DIVERGED, "ok": EXIT_OK}.get(metrics["status"], EXIT_FAILED)


def say_drawn_geometry(args, plan) -> None:
    """What --random-fish / --random-patch drew, so that a run can be told apart from its JSON alone."""
    if args.random_fish:
        fish = plan.fish
        print(f"bravo-sim: fish drawn from seed {args.seed}: x {fish.x:.3f} m, y {fish.y:.3f} m, yaw {fish.yaw:.3f} rad",
              file=sys.stderr, flush=True)
    if args.random_patch:
        patch = plan.patch
        how = "as asked" if args.radius is not None else "the largest that fits"
        print(f"bravo-sim: patch drawn from seed {args.seed}: angle {patch.angle:.3f} rad, height {patch.height:.3f} m, "
              f"circle radius {patch.radius:.2f} m ({how})",
              file=sys.stderr, flush=True)


def live_hint(url: str) -> str:
    """What ``run --live`` says once the view listens: where to connect, how to get the layout
    (a command, since a wheel user has no source tree to find the file in)."""
    return (f"bravo-sim: live view at {url} (Foxglove: Open connection -> Foxglove WebSocket; for the layout, "
            "`bravo-sim layout bravo_sim_layout.json` writes it: import it with Layouts -> Import from file)")


def write_plots(result, plot_dir, stem: str, scenario: str, field=None) -> None:
    """The run's plots into ``plot_dir`` named after ``stem``, and a current ``field``'s (not uniform) beside them."""
    if plot_dir is None or result.recording.count < 2:
        return
    from bravo_sim.tasks.outputs.plots import make_plots
    from bravo_sim.tasks.outputs.series import Series

    written = make_plots(Series.from_recording(result.recording, result.metrics), scenario, plot_dir, prefix=stem)
    if field is not None:  # the water it ran in, beside its plots
        from bravo_sim.tasks.outputs.field_plot import write_field_plot

        written.append(write_field_plot(field, Path(plot_dir) / f"{stem}_current_field.png"))
    result.metrics["plots"] = [str(p) for p in written]


def report(metrics: dict, args) -> None:
    from bravo_sim.tasks.run.summary import format_summary

    if metrics.get("output_error"):  # one line for what could not be written (the log, the plots)
        print(f"bravo-sim: error: {metrics['output_error']}", file=sys.stderr, flush=True)
    print(format_summary(metrics))
    if args.json:
        print(json.dumps(metrics, allow_nan=False))


def signal_name(signum: int) -> str:
    """``SIGINT``, ``SIGTERM``, ..."""
    import signal

    return signal.Signals(signum).name
