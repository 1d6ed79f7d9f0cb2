"""The smaller ``bravo-sim`` subcommands: ``plots``, ``layout``, ``bench``, ``reach`` and ``water``.
Each imports what it needs when it runs, so that ``--help`` stays light."""

from __future__ import annotations

import argparse
import json
import sys

from bravo_sim.errors import DivergenceError, InvalidArgumentError
from bravo_sim.names import ARM_NAMES, CURRENT_FIELD_NAMES, DEFAULT_ARM, DEFAULT_CURRENT_FIELD
from bravo_sim.tasks.cli.exit_codes import EXIT_DIVERGED, EXIT_OK
from bravo_sim.tasks.cli.validators import ARM_HELP, finite_float, path
from bravo_sim.tasks.scenarios.catalog import SCENARIOS

"""0 success, 1 missed success criteria, 2 bad input, 3 diverged, 4 an output could not be
written (no space left on the device, an I/O error; nothing partial left) (130/143: interrupted)."""


def plots(args: argparse.Namespace) -> int:
    from pathlib import Path

    from bravo_sim.runtime.outputs import check_output_directory

    directory = check_output_directory(args.plots, "plots", create=False)  # made once there is something to plot
    from bravo_sim.tasks.outputs.plots import make_plots
    from bravo_sim.tasks.outputs.series import Series
    from bravo_sim.tasks.outputs.series import log_scenario

    path = Path(args.log)
    scenario = args.scenario or log_scenario(path)
    series = Series.from_log(path)
    for written in make_plots(series, scenario, directory, prefix=path.stem):
        print(written)
    return EXIT_OK


LAYOUT_RESOURCE = ("bravo_sim.tasks.outputs", "foxglove/bravo_sim_layout.json")
"""(package, path) of the Foxglove layout shipped with bravo-sim (package data: in the wheel too)."""


def layout_bytes() -> bytes:
    """The Foxglove layout (3D view and the key plots of a log's topics), as shipped."""
    from importlib import resources

    package, name = LAYOUT_RESOURCE
    return resources.files(package).joinpath(name).read_bytes()


def layout(args: argparse.Namespace) -> int:
    """Write the Foxglove layout to ``args.path``, never over an existing file."""
    from bravo_sim.runtime.outputs import PendingFile

    pending = PendingFile(args.path, "layout")
    try:
        with pending.open() as stream:
            stream.write(layout_bytes())
        print(pending.publish())
    finally:
        pending.discard()
    return EXIT_OK


def bench(args: argparse.Namespace) -> int:
    if args.workers is not None and args.workers < 1:
        raise InvalidArgumentError(f"--workers must be >= 1, got {args.workers}")
    from bravo_sim.tasks.studies.bench import STAGES, bench, format_bench
    from bravo_sim.tasks.outputs.progress import Progress

    with Progress(STAGES, "stage", "bench (each case study, then the sweeps)", interval=0.0) as progress:
        figures = bench(args.workers, args.arm, progress.update)
    print(format_bench(figures))
    if args.json:
        print(json.dumps(figures, allow_nan=False))
    return EXIT_OK


def reach(args: argparse.Namespace) -> int:
    from bravo_sim.runtime.outputs import check_output_directory

    directory = check_output_directory(args.plots, "plots") if args.plots else None
    from bravo_sim.tasks.studies import reach

    from bravo_sim.tasks.outputs.progress import Progress

    with Progress(reach.work_count(), "item", "reach map (floor cells, then wall patches)") as progress:
        result = reach.reach_map(arm=args.arm, progress=progress.update)
    summary = reach.summary_with_plots(result, directory)
    print(reach.format_summary(summary))
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    return EXIT_OK


def water(args: argparse.Namespace) -> int:
    if not any(args.current_direction):
        raise InvalidArgumentError(f"current direction must be a non-zero vector, got {list(args.current_direction)!r}")
    from bravo_sim.runtime.mujoco_warnings import route_to_logging
    from bravo_sim.tasks.studies.water_demo import format_report, report_dict, run_water_demo

    route_to_logging()

    from bravo_sim.tasks.cli.run import check_field_arguments

    args.no_water = False
    check_field_arguments(args)
    import bravo_sim

    field = None
    if args.current_field != "uniform":
        field = (bravo_sim.current_field("grid", path=args.field_file) if args.current_field == "grid"
                 else bravo_sim.current_field("ras", speed=args.current))
    if args.plots:
        from bravo_sim.runtime.outputs import check_output_directory
        from bravo_sim.tasks.outputs.field_plot import write_field_plot

        directory = check_output_directory(args.plots, "plots", create=True)
        shown = field if field is not None else bravo_sim.current_field("uniform", speed=args.current, direction=args.current_direction)
        print(f"  plot              {write_field_plot(shown, directory / 'current_field.png')}")
    try:
        report = run_water_demo(args.current, args.current_direction, args.duration, arm=args.arm, field=field)
    except DivergenceError as exc:
        print(f"bravo-sim: diverged: {exc}", file=sys.stderr)
        if args.json:
            print(json.dumps({"status": "diverged", "error": str(exc), "time_s": exc.time, "quantity": exc.quantity}, allow_nan=False))
        return EXIT_DIVERGED
    print(format_report(report))
    if args.json:
        print(json.dumps({"status": "ok", **report_dict(report)}, allow_nan=False))
    return EXIT_OK


def add_water_parser(sub) -> None:
    """Register ``water``."""
    water = sub.add_parser("water", help="hold the arm in the tank's current and report what the water does")
    water.add_argument("--current", type=finite_float, default=0.3, metavar="SPEED", help="current speed [m/s] (default 0.3)")
    water.add_argument(
        "--current-direction", type=finite_float, nargs=3, default=(0.0, 1.0, 0.0), metavar=("X", "Y", "Z"),
        help="current direction in the world frame (default 0 1 0, the tank's flow past the arm)",
    )
    water.add_argument("--current-field", choices=CURRENT_FIELD_NAMES, default=DEFAULT_CURRENT_FIELD,
                       help="uniform (default), ras (the tank's rotational flow, --current its wall speed), grid (--field-file)")
    water.add_argument("--field-file", type=path, default=None, metavar="PATH", help="the grid field's CSV or NPZ file")
    water.add_argument("--plots", type=path, default=None, metavar="DIR",
                       help="write current_field.png (the field's speed against radius and height) to DIR")
    water.add_argument("--duration", type=finite_float, default=5.0, help="simulated time [s] (default 5)")
    water.add_argument("--arm", choices=ARM_NAMES, default=DEFAULT_ARM, help=ARM_HELP)
    water.add_argument("--json", action="store_true", help="print one JSON object on the last line")


def add_parsers(sub) -> None:
    """Register ``bench``, ``reach``, ``plots`` and ``layout``."""
    bench = sub.add_parser("bench", help="measure step rates, loop and whole-run ratios, planning and sweep throughput")
    bench.add_argument("--workers", type=int, default=None, help="sweep workers to compare with one (default: usable cores)")
    bench.add_argument("--arm", choices=ARM_NAMES, default=DEFAULT_ARM, help=ARM_HELP)
    bench.add_argument("--json", action="store_true", help="print one JSON object on the last line")

    reach = sub.add_parser("reach", help="map where a fish can be picked up and which wall patches can be cleaned")
    reach.add_argument("--plots", type=path, default=None, metavar="DIR", help="write reach_floor.png and reach_wall.png to DIR")
    reach.add_argument("--arm", choices=ARM_NAMES, default=DEFAULT_ARM, help=ARM_HELP)
    reach.add_argument("--json", action="store_true", help="print one JSON object on the last line")

    plots = sub.add_parser("plots", help="plot a run from its MCAP log")
    plots.add_argument("log", metavar="LOG", type=path)
    plots.add_argument("--plots", type=path, default="logs", metavar="DIR", help="where the PNGs go (default logs)")
    plots.add_argument("--scenario", default=None, choices=SCENARIOS,
                       help="scenario whose task plane to draw (default: the one recorded in the log)")

    layout = sub.add_parser("layout", help="write the Foxglove layout (3D view and the key plots) for logs and the live view")
    layout.add_argument("path", metavar="PATH", type=path, help="where to write it (a .json file; must not exist)")
