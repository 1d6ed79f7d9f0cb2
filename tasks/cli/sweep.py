"""``bravo-sim sweep``: the grid from flags or a TOML file, checked before anything heavy
loads, then run, reported and summarised (see :mod:`bravo_sim.tasks.sweep.batch`)."""

from __future__ import annotations

import argparse
import hashlib
import json
import sys

from bravo_sim.errors import InvalidArgumentError
from bravo_sim.tasks.cli.validators import finite_float, non_negative, path, positive, seed
from bravo_sim.controllers.catalog import CONTROLLER_MODELS, CONTROLLERS
from bravo_sim.names import ARM_NAMES, CURRENT_FIELD_NAMES, DRAG_MODEL_NAMES
from bravo_sim.tasks.scenarios.catalog import SCENARIOS
from bravo_sim.tasks.sweep.batch import MAX_WORKERS_PER_CORE, check_workers
from bravo_sim.tasks.sweep.grid import MAX_RUNS
from bravo_sim.tasks.sweep.ray_backend import ADDRESS_FORMS, CONNECT_TIMEOUT_S

FLAG_KEYS = ("scenario", "current", "controller", "controller_model", "drag_factor", "turbulence", "turbulence_time",
             "encoder_noise", "encoder_resolution", "seed", "drag_model", "arm", "current_field", "field_file")


def add_parser(sub) -> None:
    """Register ``sweep``."""
    sweep = sub.add_parser("sweep", help="run a grid of runs on a process pool or Ray; resumable; tables and plots",
                           description="Every list flag takes several values; the grid is their product. "
                                       "Flags override the same keys of GRID.toml.")
    sweep.add_argument("grid", nargs="?", metavar="GRID.toml", help="TOML grid (keys as the flags, plus [[runs]])")
    sweep.add_argument("--scenario", nargs="+", choices=SCENARIOS)
    sweep.add_argument("--current", nargs="+", type=non_negative, metavar="SPEED", help="mean current speeds [m/s]")
    sweep.add_argument("--current-direction", nargs="+", type=finite_float, metavar="X Y Z",
                       help="directions, three numbers each (e.g. 0 1 0 1 0 0)")
    sweep.add_argument("--controller", nargs="+", choices=CONTROLLERS)
    sweep.add_argument("--controller-model", nargs="+", choices=CONTROLLER_MODELS)
    sweep.add_argument("--drag-factor", nargs="+", type=positive, help="nominal model's drag factors")
    sweep.add_argument("--turbulence", nargs="+", type=non_negative, metavar="I")
    sweep.add_argument("--turbulence-time", nargs="+", type=positive, metavar="T", help="[s]")
    sweep.add_argument("--encoder-noise", nargs="+", type=non_negative, metavar="SIGMA", help="[rad]")
    sweep.add_argument("--encoder-resolution", nargs="+", type=non_negative, metavar="STEP", help="[rad]")
    sweep.add_argument("--seed", nargs="+", type=seed)
    sweep.add_argument("--drag-model", nargs="+", choices=DRAG_MODEL_NAMES, help="ellipsoid (default) and/or strip")
    sweep.add_argument("--fish", nargs="+", metavar="X Y YAW",
                       help="fish_pickup's fish poses [m, m, rad], three numbers each, or 'random' (drawn from each seed)")
    sweep.add_argument("--patch", nargs="+", metavar="ANGLE HEIGHT RADIUS",
                       help="tank_cleaning's patches [rad, m, m; radius 0: the largest], three numbers each, or 'random'")
    sweep.add_argument("--arm", nargs="+", choices=ARM_NAMES, help="bravo7_2020 (default), bravo7_mk2, bravo7_mk2_ft")
    sweep.add_argument("--current-field", nargs="+", choices=CURRENT_FIELD_NAMES,
                       help="uniform (default: the current everywhere), ras (the tank's flow, --current its wall speed), grid (--field-file)")
    sweep.add_argument("--field-file", nargs="+", type=path, metavar="PATH", help="the grid field's CSV or NPZ files")
    water = sweep.add_mutually_exclusive_group()
    water.add_argument("--water", choices=("on", "off", "both"), default=None, help="water effects (default on)")
    water.add_argument("--no-water", action="store_true", help="same as --water off")
    sweep.add_argument("--out", type=path, default=None, metavar="DIR",
                       help="output directory (default sweeps/GRIDHASH: the same grid resumes in the same place)")
    sweep.add_argument("--backend", choices=("local", "ray"), default="local")
    sweep.add_argument("--address", default=None,
                       help=f"Ray cluster (ray backend): {ADDRESS_FORMS} (default: RAY_ADDRESS, else the cluster "
                            f"`ray start` started on this machine, else a new local instance); it must answer within "
                            f"{CONNECT_TIMEOUT_S:g} s, checked before anything is written")
    sweep.add_argument("--workers", type=int, default=None,
                       help="parallel runs (default: the usable cores; never more than the runs to do, nor than "
                            f"{MAX_WORKERS_PER_CORE} per usable core; on a running Ray cluster: every CPU it has, "
                            "a number caps the runs in flight)")
    sweep.add_argument("--max-runs", type=int, default=MAX_RUNS, metavar="N",
                       help=f"refuse a grid of more than N combinations, counted before expanding (default {MAX_RUNS})")
    sweep.add_argument("--logs", action="store_true", help="write each run's MCAP log to DIR/logs/RUNID.mcap")
    sweep.add_argument("--force", action="store_true", help="reuse a directory made by another grid or model")
    sweep.add_argument("--dry-run", action="store_true", help="print the runs and their count, run nothing")
    sweep.add_argument("--json", action="store_true", help="print one JSON object on the last line")


def grid_from(args: argparse.Namespace) -> dict:
    """The grid: the TOML file's keys, overridden by the flags given."""
    from bravo_sim.tasks.sweep.grid import load_grid

    grid = load_grid(args.grid) if args.grid else {}
    for key in FLAG_KEYS:
        value = getattr(args, key)
        if value is not None:
            grid[key] = value
    if args.current_direction is not None:
        values = args.current_direction
        if len(values) % 3:
            raise InvalidArgumentError(f"--current-direction takes three numbers per direction, got {len(values)}")
        grid["current_direction"] = [values[i : i + 3] for i in range(0, len(values), 3)]
    for key in ("fish", "patch"):
        values = getattr(args, key)
        if values is not None:
            grid[key] = _triples_from_flags(key, values)
    if args.no_water or args.water is not None:
        grid["water"] = {"on": True, "off": False, "both": "both", None: False}[args.water if not args.no_water else "off"]
    return grid


def _triples_from_flags(key: str, values: list[str]) -> list:
    """``--fish 0.4 0 1.57 random`` -> [[0.4, 0.0, 1.57], "random"]."""
    out, numbers = [], []
    for text in values:
        if text == "random":
            out.append("random")
            continue
        try:
            numbers.append(float(text))
        except ValueError:
            raise InvalidArgumentError(f"--{key} takes three numbers per pose or 'random', got {text!r}") from None
        if len(numbers) == 3:
            out.append(numbers)
            numbers = []
    if numbers:
        raise InvalidArgumentError(f"--{key} takes three numbers per pose, got {len(numbers)} left over")
    return out


def default_out(grid: dict) -> str:
    digest = hashlib.sha256(json.dumps(grid, sort_keys=True).encode()).hexdigest()[:12]
    return f"sweeps/{digest}"


def main(args: argparse.Namespace) -> int:
    """Run the sweep; returns the exit code (0 all ok, 1 some missed criteria, 3 some
    diverged or errored)."""
    from pathlib import Path

    from bravo_sim.tasks.sweep.grid import expand

    if args.max_runs < 1:
        raise InvalidArgumentError(f"--max-runs must be >= 1, got {args.max_runs}")
    check_workers(args.workers, local=args.backend == "local" or args.address == "local")
    grid = grid_from(args)
    specs = expand(grid, max_runs=args.max_runs)
    if args.address is not None and args.backend != "ray":
        raise InvalidArgumentError("--address is for the ray backend: add --backend ray")
    if args.address is not None and not args.address.strip():
        raise InvalidArgumentError(f"--address must not be empty; it takes {ADDRESS_FORMS}")
    if args.dry_run:
        for spec in specs:
            print(spec.run_id, json.dumps(spec.parameters(), sort_keys=True))
        print(f"{len(specs)} runs")
        return 0
    from bravo_sim.runtime import interrupts
    from bravo_sim.runtime.mujoco_warnings import route_to_logging
    from bravo_sim.tasks.sweep.batch import SweepOptions, progress_printer, run_sweep
    from bravo_sim.tasks.sweep.report import summarize, summary_markdown, write_reports

    # Checked by run_sweep, backend first: a bad address or directory writes nothing.
    out = Path(args.out or default_out(grid))
    options = SweepOptions(out=out, backend=args.backend, workers=args.workers, address=args.address, logs=args.logs,
                           force=args.force)
    route_to_logging()  # the pool's workers inherit it
    update, close = progress_printer()

    def announce(where: str) -> None:
        print(f"bravo-sim: sweep of {len(specs)} runs into {out} ({where})", file=sys.stderr, flush=True)

    try:
        outcome = run_sweep(grid, specs, options, progress=update, announce=announce)
    except interrupts.Interrupted:
        close()
        _report_partial(out, specs)
        raise
    finally:
        close()
    write_reports(out, outcome.records)
    print(summary_markdown(summarize(outcome.records), sum(r["wall_time_s"] for r in outcome.records)))
    print(f"{outcome.ran} runs simulated now in {outcome.wall_time_s:.1f} s wall, {outcome.skipped} found done; "
          f"results in {out / 'results.csv'}")
    if outcome.to_retry:
        print(f"bravo-sim: {outcome.to_retry} runs failed for a cause outside them (a lost worker, the disk, the OS; "
              "their error says which): the same command runs them again", file=sys.stderr)
    if args.json:
        counts = {s: sum(r["status"] == s for r in outcome.records) for s in ("ok", "failed", "diverged", "error")}
        print(json.dumps({"out": str(out), "runs": len(specs), "ran": outcome.ran, "skipped": outcome.skipped,
                          "wall_time_s": outcome.wall_time_s, **counts, "to_retry": outcome.to_retry,
                          "exit_code": outcome.exit_code}, allow_nan=False))
    return outcome.exit_code


def _report_partial(out, specs) -> None:
    """After an interrupt: the tables of what is done (signals wait until they are written)."""
    import json as _json

    from bravo_sim.runtime import interrupts
    from bravo_sim.tasks.sweep.store import RUNS
    from bravo_sim.tasks.sweep.report import write_reports

    if not (out / RUNS).is_dir():
        return  # interrupted before the directory was made: nothing to report
    with interrupts.deferred():
        records = []
        for spec in specs:
            path = out / RUNS / f"{spec.run_id}.json"
            if path.exists():
                records.append(_json.loads(path.read_text()))
        write_reports(out, records)
        print(f"bravo-sim: sweep interrupted; {len(records)} of {len(specs)} runs done and kept in {out}", file=sys.stderr)
