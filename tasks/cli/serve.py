"""``bravo-sim serve``: the simulated Bravo 7 speaking Reach Robotics' serial protocol over UDP
(and, with ``--serial``, a pseudo-terminal), until ``--duration`` or a signal.

Bad input (an address that does not parse or cannot be bound, an unknown arm or scene) is one
line and exit 2, found before MuJoCo is loaded; SIGINT and SIGTERM end the session cleanly
(130 / 143), ``--duration`` with 0, a simulation that blows up with 3.
"""

from __future__ import annotations

import argparse

from bravo_sim.errors import InvalidArgumentError
from bravo_sim.names import ARM_NAMES, CURRENT_FIELD_NAMES, DEFAULT_ARM, DEFAULT_CURRENT_FIELD
from bravo_sim.tasks.cli.exit_codes import EXIT_DIVERGED, EXIT_OK, EXIT_OUTPUT
from bravo_sim.tasks.cli.validators import ARM_HELP, non_negative, path, port, positive
from bravo_sim.tasks.serve.options import (DEFAULT_CURRENT, DEFAULT_HOST, DEFAULT_LIVE_PORT, DEFAULT_PORT, DEFAULT_SCENE, MAX_LOGGED_DURATION, MAX_SPEED, SCENES,
                                           ServeOptions, parse_udp_address)


def udp_address(text: str) -> tuple[str, int]:
    try:
        return parse_udp_address(text)
    except InvalidArgumentError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_parser(sub) -> None:
    """Register ``serve``."""
    serve = sub.add_parser("serve", help="serve the simulated arm over Reach's serial protocol (UDP, a pseudo-terminal)")
    serve.add_argument("--udp", type=udp_address, default=(DEFAULT_HOST, DEFAULT_PORT), metavar="HOST:PORT",
                       help=f"where to listen for the protocol's datagrams (default {DEFAULT_HOST}:{DEFAULT_PORT}, the real arm's port; "
                            "0.0.0.0:6789 for every interface, port 0 for any free one)")
    serve.add_argument("--serial", action="store_true", help="also open a pseudo-terminal speaking the protocol (its path is printed)")
    serve.add_argument("--arm", choices=ARM_NAMES, default=DEFAULT_ARM, help=ARM_HELP)
    serve.add_argument("--scenario", choices=SCENES, default=DEFAULT_SCENE,
                       help="the tank around the arm: the fish to pick up, the wall patch to clean, or neither within reach "
                            f"(default {DEFAULT_SCENE})")
    serve.add_argument("--current", type=non_negative, default=None, metavar="SPEED",
                       help=f"water current along world +y [m/s] (default {DEFAULT_CURRENT}; 0: still water); "
                            "with --current-field ras the tank flow's speed at the wall at mid-depth")
    serve.add_argument("--current-field", choices=CURRENT_FIELD_NAMES, default=DEFAULT_CURRENT_FIELD,
                       help="uniform (default: the current everywhere), ras (the tank's rotational flow), grid (--field-file)")
    serve.add_argument("--field-file", type=path, default=None, metavar="PATH", help="the grid field's CSV or NPZ file")
    serve.add_argument("--speed", type=positive, default=1.0, metavar="X",
                       help=f"pace: simulated seconds per wall second (default 1: real time; at most {MAX_SPEED:g})")
    out = serve.add_mutually_exclusive_group()
    out.add_argument("--log", type=path, default=None, metavar="PATH",
                     help="write the session to this MCAP log when it ends: the arm as a run's log has it, and /protocol "
                          f"(must not exist; the first {MAX_LOGGED_DURATION / 60:g} simulated minutes at most)")
    out.add_argument("--no-log", action="store_true", help="write no log (the default)")
    serve.add_argument("--live", action="store_true", help="also stream the session to Foxglove over WebSocket (127.0.0.1)")
    serve.add_argument("--port", type=port, default=DEFAULT_LIVE_PORT,
                       help=f"live view port on 127.0.0.1 (default {DEFAULT_LIVE_PORT}; 0: any free one, printed)")
    serve.add_argument("--duration", type=positive, default=None, metavar="S",
                       help="end the session after S wall seconds, exit 0 (default: run until SIGINT or SIGTERM)")


def options(args: argparse.Namespace) -> ServeOptions:
    """The session the arguments ask for (checked: bad input raises InvalidArgumentError)."""
    from bravo_sim.tasks.cli.run import check_field_arguments

    check_field_arguments(args)
    host, port = args.udp
    current = 0.0 if args.current_field == "grid" else DEFAULT_CURRENT if args.current is None else args.current
    return ServeOptions(host=host, port=port, serial=args.serial, arm=args.arm, scene=args.scenario, current=current,
                        current_field=args.current_field, field_file=args.field_file,
                        speed=args.speed, log=None if args.no_log else args.log, duration=args.duration,
                        live=args.live, live_port=args.port)


def main(args: argparse.Namespace) -> int:
    """Serve until the session ends; its exit code: 0 at the end of ``--duration``, 128 + the
    signal's number when interrupted, 3 when the simulation blew up, 4 when the log could not
    be written."""
    from bravo_sim.tasks.cli.run import check_live_port

    served = options(args)
    if served.live:
        check_live_port(served.live_port)  # before MuJoCo is loaded
    from bravo_sim.tasks.serve.session import serve

    outcome = serve(served)
    if outcome.status == "interrupted":
        return 128 + outcome.signum
    if outcome.output_error:
        return EXIT_OUTPUT
    return EXIT_OK if outcome.status == "ended" else EXIT_DIVERGED
