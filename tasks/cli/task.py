"""``bravo-sim task``: run the dm_control tasks with the scripted expert or a baseline policy.

    bravo-sim task TASK --policy expert|random|zero [--episodes N] [--seed S] [--json]
                   [--max-current SPEED] [--fixed-geometry] [--video PATH [--camera NAME]]

Episode i is seeded S + i (the arm's start, the current, the target, the fish's pose, the wall
patch; ``--fixed-geometry`` keeps the model's fish and patch). Returns are the plain sums of
the rewards (episodes run to the time limit); the expert commands torques, the baselines act
in the suite's default action mode. Bad input exits 2 with one line; nothing is run.
"""

from __future__ import annotations

import argparse
import json
import sys

from bravo_sim.errors import InvalidArgumentError
from bravo_sim.tasks.cli.validators import path, seed
from bravo_sim.names import ARM_NAMES, DEFAULT_ARM

TASK_NAMES = ("reach", "fish_pickup", "tank_cleaning")
"""The suite's tasks (``bravo_sim.tasks.suite.TASKS``, spelled out so that ``--help`` and bad
input need no dm_control)."""
POLICIES = ("expert", "random", "zero")


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``task`` on the CLI's subparsers."""
    task = sub.add_parser("task", help="run a dm_control task with the scripted expert or a baseline; report returns")
    task.add_argument("task", metavar="TASK", help="one of: " + ", ".join(TASK_NAMES))
    task.add_argument("--policy", choices=POLICIES, default="expert", help="default expert")
    task.add_argument("--episodes", type=int, default=10, help="episodes, seeded SEED, SEED+1, ... (default 10)")
    task.add_argument("--seed", type=seed, default=0, help="seed of the first episode (default 0)")
    task.add_argument("--max-current", type=float, default=None, metavar="SPEED",
                      help="largest mean current drawn [m/s] (default the task's, 0.4)")
    task.add_argument("--current-field", choices=("uniform", "ras"), default="uniform",
                      help="uniform (default: one current everywhere) or ras (the tank's rotational flow, the drawn speed its wall speed)")
    task.add_argument("--fixed-geometry", action="store_true",
                      help="fish_pickup, tank_cleaning: the model's fish pose or wall patch instead of one drawn each episode")
    task.add_argument("--video", type=path, default=None, metavar="PATH", help="write an MP4 of the episodes")
    task.add_argument("--camera", default="tank_view", help="video camera, name or id (default tank_view)")
    task.add_argument("--arm", choices=ARM_NAMES, default=DEFAULT_ARM, help="the arm simulated (default bravo7_2020)")
    task.add_argument("--json", action="store_true", help="print one JSON object on the last line")
    return task


def _check(args: argparse.Namespace) -> None:
    if args.task not in TASK_NAMES:
        raise InvalidArgumentError(f"unknown task {args.task!r}; valid: {', '.join(TASK_NAMES)}")
    if args.episodes < 1:
        raise InvalidArgumentError(f"--episodes must be >= 1, got {args.episodes}")
    if args.max_current is not None and not 0.0 <= args.max_current <= 2.0:
        raise InvalidArgumentError(f"--max-current must be in [0, 2] m/s, got {args.max_current}")
    if args.fixed_geometry and args.task == "reach":
        raise InvalidArgumentError("--fixed-geometry applies to fish_pickup and tank_cleaning (reach has no fish or patch)")
    if args.video:
        from bravo_sim.tasks.outputs import headless

        headless.check_backend()  # before MuJoCo or dm_control import a backend that cannot render


def main(args: argparse.Namespace) -> int:
    """Run ``bravo-sim task``; returns the exit code (0)."""
    _check(args)
    import bravo_sim
    from bravo_sim.tasks.suite import expert
    from bravo_sim.tasks.outputs import video

    if args.video:
        video.camera_id(bravo_sim.load_model(arm=args.arm), args.camera)  # a bad camera is refused before anything runs
    writer = video.VideoWriter(args.video) if args.video else None
    on_step = None
    from bravo_sim.tasks.outputs.progress import Progress
    from bravo_sim.tasks.suite import CONTROL_TIMESTEPS, TIME_LIMITS

    # On stderr, so that stdout keeps the episodes' lines and the JSON (an episode may end early).
    progress = Progress(args.episodes * int(round(TIME_LIMITS[args.task] / CONTROL_TIMESTEPS[args.task])), "step",
                        f"{args.task} / {args.policy}, {args.episodes} episode(s)" + (" with video" if writer is not None else ""))
    try:
        if writer is not None:
            on_step = _video_steps(writer, args.camera)
        kwargs = {} if args.max_current is None else {"max_current": args.max_current}
        kwargs["arm"] = args.arm
        if args.current_field != "uniform":
            kwargs["current_field"] = args.current_field
        if args.fixed_geometry:
            kwargs["random_geometry"] = False
        report = expert.run_episodes(args.task, args.policy, args.episodes, args.seed, kwargs, _counting(on_step, progress),
                                     _say_episode(args.seed))
    finally:
        progress.close()
        if writer is not None:
            writer.close()
    if writer is not None:
        report["video"] = str(writer.path)
    print(f"{args.task} / {args.policy}: success rate {report['success_rate']:.0%}, mean return {report['mean_return']:.1f} "
          f"over {args.episodes} episodes; {report['steps_per_second']:.0f} env steps/s")
    if args.json:
        print(json.dumps(report, allow_nan=False))
    return 0


def _counting(on_step, progress):
    """``on_step`` (or nothing) with each step counted by ``progress``."""

    def step(env, time_step) -> None:
        if not time_step.first():
            progress.update()
        if on_step is not None:
            on_step(env, time_step)

    return step


def _say_episode(seed: int):
    """Each episode's line as it ends: the progress of a many-episode command."""

    def say(i: int, ret: float, ok: bool, steps: int) -> None:
        print(f"episode {i} (seed {seed + i}): return {ret:8.1f}  {'success' if ok else 'no success'}  {steps} steps", flush=True)

    return say


def _video_steps(writer, camera):
    from bravo_sim.tasks.outputs import video

    state = {}

    def on_step(env, time_step) -> None:
        physics, task = env.physics, env.task
        if "camera" not in state:
            state["camera"] = video.camera_id(physics.model.ptr, camera)
            state["every"] = max(1, int(round(1.0 / (video.FPS * env.control_timestep()))))
        if time_step.first():
            state["step"] = 0
        if state["step"] % state["every"] == 0:
            frame = physics.render(video.SIZE[1], video.SIZE[0], camera_id=state["camera"])
            text = video.caption(physics.data.time, physics.current(), task.phase(physics), task.tool_error(physics))
            writer.add(video.burn_caption(frame, text))
        state["step"] += 1

    return on_step


if __name__ == "__main__":  # pragma: no cover
    sys.exit("run as: bravo-sim task ...")
