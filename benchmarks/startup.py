"""How long a one-off run takes beyond its own work: the wall time of `bravo-sim run SCENARIO
--no-log --json` minus the loop and reconstruction it reports, against `python -c "import
mujoco, numpy"`, the two in turn, median of N pairs (wall time; the machine's load moves both).

    python -m benchmarks.startup [--scenario tank_cleaning fish_pickup] [--pairs 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path


def pairs(scenario: str, n: int) -> list[tuple[float, float]]:
    """(overhead [s], bare import [s]) of ``n`` pairs, measured in turn."""
    script = Path(sys.executable).with_name("bravo-sim")
    out = []
    for _ in range(n):
        began = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import mujoco, numpy"], check=True)
        bare = time.perf_counter() - began
        began = time.perf_counter()
        run = subprocess.run([str(script), "run", scenario, "--no-log", "--json"], capture_output=True, text=True, check=True)
        wall = time.perf_counter() - began
        m = json.loads(run.stdout.splitlines()[-1])
        out.append((wall - m["loop_wall_time_s"] - m["reconstruction_wall_time_s"], bare))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", nargs="+", default=["tank_cleaning", "fish_pickup"])
    parser.add_argument("--pairs", type=int, default=5)
    args = parser.parse_args()
    for scenario in args.scenario:
        measured = pairs(scenario, args.pairs)
        ratios = [over / bare for over, bare in measured]
        print(f"{scenario}: beyond its loop and reconstruction {statistics.median(o for o, _ in measured):.2f} s, "
              f"import mujoco+numpy {statistics.median(b for _, b in measured):.2f} s, ratio median "
              f"{statistics.median(ratios):.2f} (pairs {', '.join(f'{r:.2f}' for r in ratios)}; target <= 2.5)")


if __name__ == "__main__":
    main()
