"""The README's measured figures, generated from the measurements themselves so that they
cannot drift: each block between ``<!-- generated: NAME (python -m benchmarks.readme) -->``
and ``<!-- end: NAME -->`` is what BLOCKS[NAME] prints. ``tests/test_docs.py`` regenerates
every block and compares (marked slow: a few minutes on 2 cores).

    python -m benchmarks.readme            # rewrite the blocks in README.md
    python -m benchmarks.readme --check    # exit 1 and name the blocks that differ
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def results_block() -> str:
    """The case studies' table and the thesis replays (benchmarks.results_table)."""
    from benchmarks.results_table import case_study_rows, thesis_rows

    return "\n".join([*case_study_rows(), "", *thesis_rows()])


def reach_block() -> str:
    """The reachability map's headline figures (bravo-sim reach) for the default arm."""
    from bravo_sim.tasks import reach

    summary = reach.reach_map().summary()
    fitted = [p for p in summary["patches"] if p["radius"]]
    return (
        f"The arm on its vehicle reaches **{summary['floor_area_m2']:.3f} m^2** of floor at some yaw "
        f"({summary['floor_area_every_yaw_m2']:.3f} m^2 at every yaw tried), and {len(fitted)} of "
        f"{len(summary['patches'])} wall patches fit a circle of at least {reach.RADIUS_RANGE[0]:g} m, "
        f"the largest {summary['largest_radius_m']:.2f} m."
    )


BLOCKS: dict[str, Callable[[], str]] = {"results": results_block, "reach": reach_block}
"""Block name -> what generates it."""


def _pattern(name: str) -> re.Pattern:
    return re.compile(rf"(<!-- generated: {name} \(python -m benchmarks.readme\) -->\n)(.*?)(\n<!-- end: {name} -->)", re.S)


def current(text: str, name: str) -> str:
    """The block ``name`` as ``text`` (the README) has it.

    Raises:
        KeyError: The README has no such block.
    """
    match = _pattern(name).search(text)
    if match is None:
        raise KeyError(f"README has no generated block {name!r}")
    return match.group(2)


def replace(text: str, name: str, block: str) -> str:
    """``text`` with the block ``name`` replaced by ``block``."""
    current(text, name)
    return _pattern(name).sub(lambda m: m.group(1) + block + m.group(3), text)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare only; exit 1 if a block is out of date")
    parser.add_argument("blocks", nargs="*", help=f"blocks to do: {', '.join(BLOCKS)} (default all)")
    args = parser.parse_args()
    unknown = sorted(set(args.blocks) - set(BLOCKS))
    if unknown:
        parser.error(f"unknown block(s) {', '.join(unknown)}; valid: {', '.join(BLOCKS)}")
    text = README.read_text()
    stale = []
    for name in args.blocks or BLOCKS:
        block = BLOCKS[name]()
        if block != current(text, name):
            stale.append(name)
            text = replace(text, name, block)
    if args.check:
        if stale:
            print("out of date: " + ", ".join(stale), file=sys.stderr)
        return 1 if stale else 0
    README.write_text(text)
    print("rewritten: " + (", ".join(stale) or "nothing (all current)"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
