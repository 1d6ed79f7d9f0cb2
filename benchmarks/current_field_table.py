"""The README's table of the tank's own water: both case studies, both controllers, the
uniform current against the ras field at the same wall speed (0.1, 0.3, 0.5 m/s), with the
exact controller model (which knows the field) and the nominal one (which knows no current),
run through the sweep (its grid, its runs, its records).

    nice python -m benchmarks.current_field_table [--out DIR] [--model exact nominal]

Prints a Markdown table: per case study, controller, speed and controller model, the status,
the largest tool error [mm] and the largest torque over its limit [-], uniform beside ras.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bravo_sim.tasks.sweep.grid import expand
from bravo_sim.tasks.sweep.runs import make_plans, run_one

SPEEDS = (0.1, 0.3, 0.5)
"""[m/s] The uniform current's speed and the ras field's wall speed at mid-depth."""


def grid(models: list[str]) -> dict:
    """The sweep grid of the table."""
    return {
        "scenario": ["fish_pickup", "tank_cleaning"], "controller": ["idc", "robust"], "current": list(SPEEDS),
        "current_field": ["uniform", "ras"], "controller_model": models,
    }


def table(records: list[dict]) -> str:
    """The Markdown table of the records (one row per case, uniform beside ras)."""
    def kind(r: dict) -> str:  # the run's metrics describe a field as a dict of its parameters
        field = r["current_field"]
        return field["kind"] if isinstance(field, dict) else field

    by = {(r["scenario"], r["controller"], r["controller_model"], r["current"], kind(r)): r for r in records}
    lines = [
        "| case study | controller | model | speed [m/s] | uniform: status, max tcp error [mm], max torque ratio | "
        "ras: status, max tcp error [mm], max torque ratio |",
        "|---|---|---|---|---|---|",
    ]
    for scenario, controller, model, speed in sorted({k[:4] for k in by}):
        cells = []
        for kind in ("uniform", "ras"):
            r = by.get((scenario, controller, model, speed, kind))
            if r is None:
                cells.append("-")
                continue
            error, ratio = r.get("max_tcp_error_mm"), r.get("max_torque_ratio")
            shown = lambda v, f: "-" if v is None else format(v, f)  # noqa: E731
            cells.append(f"{r['status']}, {shown(error, '.2f')}, {shown(ratio, '.2f')}")
        lines.append(f"| {scenario} | {controller} | {model} | {speed:g} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="also write the records as JSON lines to DIR/records.jsonl")
    parser.add_argument("--model", nargs="+", default=["exact", "nominal"], choices=("exact", "nominal"))
    parser.add_argument("--records", default=None, help="tabulate these JSON-lines records (an earlier --out) instead of running")
    args = parser.parse_args()
    if args.records:
        records = [json.loads(line) for line in Path(args.records).read_text().splitlines() if line.strip()]
        print(f"{len(records)} runs")
        print(table(records))
        return
    specs = expand(grid(args.model))
    plans = make_plans(specs)
    records = [run_one(spec, plans[spec.plan_key], None) for spec in specs]
    if args.out:
        Path(args.out).mkdir(parents=True, exist_ok=True)
        with open(Path(args.out) / "records.jsonl", "w") as stream:
            for record in records:
                stream.write(json.dumps(record, allow_nan=False, default=str) + "\n")
    print(f"{len(records)} runs")
    print(table(records))


if __name__ == "__main__":
    main()
