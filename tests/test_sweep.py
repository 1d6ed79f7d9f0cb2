"""bravo-sim sweep: grids, backends and worker counts that agree, resume after kill -9,
tables checked against hand counts, and one clear line for bad input."""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import pytest

from bravo_sim.errors import UnknownNameError
from bravo_sim.tasks.run.metrics import WALL_CLOCK_KEYS
from bravo_sim.tasks.sweep.batch import SweepOptions, run_sweep
from bravo_sim.tasks.sweep.grid import GridError, expand
from bravo_sim.tasks.sweep.report import summarize

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WALL = {*WALL_CLOCK_KEYS, "cpu_time_s"}


def _physics(records):
    return {r["run_id"]: {k: v for k, v in r.items() if k not in WALL} for r in records}


def test_grid_is_the_product_with_inapplicable_values_collapsed():
    grid = {"scenario": ["fish_pickup", "tank_cleaning"], "current": [0.0, 0.4], "controller_model": ["exact", "nominal"],
            "drag_factor": [1.0, 2.0], "seed": [0, 1, 2]}
    specs = expand({**grid, "turbulence": 0.1})
    # nominal: 2 drag factors; exact: the drag factor collapses to one run; still water
    # (current 0): its turbulence draws nothing, the seeds collapse.
    assert len(specs) == 2 * (2 + 1) * (1 + 3)
    assert len(expand(grid)) == 2 * 2 * (2 + 1)  # nothing random: the seeds collapse
    assert {s.drag_factor for s in specs if s.controller_model == "exact"} == {None}
    dry = expand({"scenario": "fish_pickup", "water": "both", "current": [0.2, 0.4], "turbulence": 0.1})
    assert len(dry) == 2 + 1 and sum(not s.water for s in dry) == 1  # no water: one run, no current
    assert len({s.run_id for s in specs}) == len(specs)
    assert expand({**grid, "turbulence": 0.1})[0].run_id == specs[0].run_id  # stable
    explicit = expand({"runs": [{"scenario": "thesis_pickup", "controller": "robust"}]})
    assert len(explicit) == 1 and explicit[0].controller_model == "nominal" and explicit[0].current == 1.0


@pytest.mark.parametrize(
    "grid, message",
    [
        ({"scenario": "fish_pickup", "speed": [1]}, "unknown grid key 'speed'; valid: scenario, water"),
        ({"scenario": []}, "empty list"),
        ({}, "the grid is empty"),
        ({"scenario": "swim"}, "unknown scenario 'swim'"),
        ({"scenario": "fish_pickup", "current": [-1]}, "current must be >= 0"),
        ({"scenario": "fish_pickup", "seed": [1.5]}, "seed must be integers"),
        ({"scenario": "fish_pickup", "current_direction": [0, 0, 0]}, "non-zero"),
    ],
)
def test_bad_grids_are_refused(grid, message):
    with pytest.raises((GridError, KeyError), match=message):
        expand(grid)


SMALL = {"scenario": "tank_cleaning", "current": 0.4, "controller": ["idc", "robust"], "turbulence": 0.2, "seed": [0, 1]}


@pytest.mark.slow
def test_worker_count_and_backend_change_nothing_but_time(tmp_path, monkeypatch):
    specs = expand(SMALL)
    one = run_sweep(SMALL, specs, SweepOptions(out=tmp_path / "one", workers=1))
    two = run_sweep(SMALL, specs, SweepOptions(out=tmp_path / "two", workers=2))
    assert one.ran == two.ran == 4 and {r["status"] for r in one.records} == {"ok"}
    assert _physics(one.records) == _physics(two.records)
    if os.environ.get("BRAVO_SIM_REQUIRE_RAY") != "1":
        pytest.importorskip("ray")
    # A new instance of this test's own, not a cluster another session's `ray start` left
    # running (Ray's temp dir short: its socket paths live under it).
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    ray_temp = tempfile.mkdtemp(prefix="bsr", dir="/tmp")
    monkeypatch.setenv("RAY_TMPDIR", ray_temp)
    try:
        on_ray = run_sweep(SMALL, specs, SweepOptions(out=tmp_path / "ray", backend="ray", workers=2))
    finally:
        shutil.rmtree(ray_temp, ignore_errors=True)
    assert _physics(on_ray.records) == _physics(one.records)
    again = run_sweep(SMALL, specs, SweepOptions(out=tmp_path / "one", workers=2))
    assert again.ran == 0 and again.skipped == 4  # resumed: nothing left to do


def test_a_diverging_run_is_recorded_and_the_sweep_goes_on(tmp_path):
    grid = {"scenario": "tank_cleaning", "current": [0.4, 150.0]}
    outcome = run_sweep(grid, expand(grid), SweepOptions(out=tmp_path, workers=1))
    statuses = {r["current"]: r["status"] for r in outcome.records}
    assert statuses == {0.4: "ok", 150.0: "diverged"} and outcome.exit_code == 3
    diverged = next(r for r in outcome.records if r["status"] == "diverged")
    assert "likely cause" in diverged["error"]


def _cli(*argv, cwd=None):
    return subprocess.run([sys.executable, "-m", "bravo_sim.tasks.cli.main", "sweep", *argv], capture_output=True, text=True, cwd=cwd,
                          env={**os.environ, "PYTHONPATH": ROOT})


def test_resume_after_kill_9_loses_no_finished_run_and_leaves_no_half_record(tmp_path):
    argv = [sys.executable, "-m", "bravo_sim.tasks.cli.main", "sweep", "--scenario", "tank_cleaning", "--current", "0.3",
            "--seed", *map(str, range(8)), "--turbulence", "0.1", "--workers", "1", "--out", str(tmp_path)]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env={**os.environ, "PYTHONPATH": ROOT})
    runs = tmp_path / "runs"
    began = time.monotonic()
    while len(list(runs.glob("*.json"))) < 2:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - began < 120
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    kept = {p.stem: json.loads(p.read_text()) for p in runs.glob("*.json")}  # every record parses
    assert 2 <= len(kept) < 8
    result = subprocess.run(argv + ["--json"], capture_output=True, text=True, env={**os.environ, "PYTHONPATH": ROOT})
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["skipped"] >= len(kept) and report["ran"] + report["skipped"] == 8
    with open(tmp_path / "results.csv") as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 8 and {r["status"] for r in rows} == {"ok"}
    for run_id, record in kept.items():  # the records kept are the ones reported
        row = next(r for r in rows if r["run_id"] == run_id)
        assert float(row["max_tcp_error_mm"]) == pytest.approx(record["max_tcp_error_mm"], rel=1e-12)
    assert not list(tmp_path.rglob("*.partial"))


@pytest.mark.parametrize(
    "setup, argv, message",
    [
        (lambda d: (d / "g.toml").write_text("scenario = [fish_pickup"), ["g.toml"], "malformed TOML"),
        (lambda d: (d / "g.toml").write_text('scenario = "fish_pickup"\nspeed = 1\n'), ["g.toml"], "unknown grid key 'speed'"),
        (lambda d: (d / "g.toml").write_text("scenario = []\n"), ["g.toml"], "empty list"),
        (lambda d: (d / "f").write_text("x"), ["--scenario", "fish_pickup", "--out", "f"], "is a file"),
        (lambda d: None, ["--scenario", "fish_pickup", "--out", "/proc/sweep"], "cannot write sweep"),
        (lambda d: None, ["--scenario", "fish_pickup", "--current-direction", "0", "1"], "three numbers per direction"),
        (lambda d: None, ["no-such.toml"], "no grid file"),
    ],
)
def test_bad_sweep_input_gets_one_line_and_exit_2(tmp_path, setup, argv, message):
    setup(tmp_path)
    result = _cli(*argv, cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    assert message in result.stderr and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_a_directory_of_another_grid_is_refused_unless_forced(tmp_path):
    first = {"scenario": "tank_cleaning", "current": 0.0}
    run_sweep(first, expand(first), SweepOptions(out=tmp_path))
    result = _cli("--scenario", "tank_cleaning", "--current", "0.1", "--out", str(tmp_path))
    assert result.returncode == 2 and "different grid" in result.stderr
    forced = _cli("--scenario", "tank_cleaning", "--current", "0.0", "0.1", "--out", str(tmp_path), "--force", "--json")
    assert forced.returncode == 0, forced.stderr
    report = json.loads(forced.stdout.strip().splitlines()[-1])
    assert report["skipped"] == 1 and report["ran"] == 1  # the matching run was kept


def test_dry_run_lists_the_runs_and_their_count():
    result = _cli("--scenario", "fish_pickup", "tank_cleaning", "--seed", "0", "1", "2", "--encoder-noise", "1e-4", "--dry-run")
    assert result.returncode == 0 and result.stdout.strip().splitlines()[-1] == "6 runs"


def test_summary_counts_against_hand_counts():
    records = [
        {"scenario": "s", "water": True, "controller_model": "exact", "controller": "idc", "current": 0.4, "drag_factor": None,
         "turbulence": 0.0, "turbulence_time": 2.0, "encoder_noise": 0.0, "encoder_resolution": 0.0,
         "status": status, "max_tcp_error_mm": error, "max_torque_ratio": ratio}
        for status, error, ratio in (("ok", 1.0, 0.2), ("failed", 7.0, 0.5), ("ok", 3.0, 0.3), ("diverged", None, None))
    ]
    (group,) = summarize(records)
    assert group["runs"] == 4 and group["success_rate"] == 0.5
    assert group["median_max_tcp_error_mm"] == 3.0 and group["worst_max_tcp_error_mm"] == 7.0
    assert group["worst_torque_ratio"] == 0.5 and group["diverged"] == 1


@pytest.mark.slow
@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_sigterm_mid_sweep_keeps_every_finished_run_and_reports_them(tmp_path, signum, code):
    argv = [sys.executable, "-m", "bravo_sim.tasks.cli.main", "sweep", "--scenario", "tank_cleaning", "--current", "0.3",
            "--seed", *map(str, range(8)), "--turbulence", "0.1", "--workers", "1", "--out", str(tmp_path)]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": ROOT})
    began = time.monotonic()
    while len(list((tmp_path / "runs").glob("*.json"))) < 2:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - began < 120
        time.sleep(0.05)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "Traceback" not in err and "sweep interrupted" in err
    kept = len(list((tmp_path / "runs").glob("*.json")))
    with open(tmp_path / "results.csv") as stream:
        assert len(list(csv.DictReader(stream))) == kept >= 2
    progress = [line for line in err.splitlines() if line.startswith("[")]
    assert progress and progress[0].startswith("[1/8] ok")  # plain progress records off a terminal, on stderr
    assert not any(line.startswith("[") for line in out.splitlines())
    assert not list(tmp_path.rglob("*.partial"))


def test_logs_on_request_are_named_by_run_id(tmp_path):
    from bravo_sim.recording.mcap_log import read_metadata

    grid = {"scenario": "tank_cleaning", "current": 0.2}
    (spec,) = expand(grid)
    outcome = run_sweep(grid, [spec], SweepOptions(out=tmp_path, logs=True))
    log = tmp_path / "logs" / f"{spec.run_id}.mcap"
    assert outcome.records[0]["log"] == str(log)
    assert read_metadata(log)["run_id"] == spec.run_id


@pytest.mark.slow
def test_random_geometry_in_a_grid_is_the_run_command_s_draw_for_each_seed():
    from bravo_sim.tasks.scenarios.placement import random_fish, random_patch

    specs = expand({"scenario": ["fish_pickup", "tank_cleaning"], "fish": "random", "patch": "random", "seed": [3, 4]})
    assert len(specs) == 4
    for spec in specs:
        if spec.scenario == "fish_pickup":
            drawn = random_fish(spec.seed)
            assert spec.fish == (drawn.x, drawn.y, drawn.yaw) and spec.patch is None
        else:
            drawn = random_patch(spec.seed)
            assert spec.patch == (drawn.angle, drawn.height, drawn.radius) and spec.fish is None
    assert len({s.plan_key for s in specs}) == 4  # each draw its own plan
    assert expand({"scenario": "fish_pickup", "fish": "random", "seed": 3})[0].run_id == specs[0].run_id  # stable


def test_arm_is_a_grid_key_and_keeps_the_2020_run_ids():
    import hashlib
    import json as json_
    from dataclasses import asdict

    specs = expand({"scenario": "fish_pickup", "arm": ["bravo7_2020", "bravo7_mk2"]})
    assert [s.arm for s in specs] == ["bravo7_2020", "bravo7_mk2"]
    assert specs[0].plan_key != specs[1].plan_key and specs[0].run_id != specs[1].run_id
    # The default arm leaves the id as it was before the key existed.
    later = ("arm", "fish", "patch", "drag_model", "random_geometry", "current_field", "field_file")
    fields = {k: v for k, v in asdict(specs[0]).items() if k not in later}
    assert specs[0].run_id == hashlib.sha256(json_.dumps(fields, sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:16]
    with pytest.raises(UnknownNameError, match="valid: bravo7_2020, bravo7_mk2, bravo7_mk2_ft"):
        expand({"scenario": "fish_pickup", "arm": "bravo5"})


def test_current_field_is_a_grid_key_and_keeps_the_uniform_run_ids():
    before = expand({"scenario": ["fish_pickup", "tank_cleaning"], "current": [0.1, 0.3]})
    specs = expand({"scenario": ["fish_pickup", "tank_cleaning"], "current": [0.1, 0.3], "current_field": ["uniform", "ras"]})
    assert [s.run_id for s in specs if s.current_field == "uniform"] == [s.run_id for s in before]
    assert len({s.run_id for s in specs}) == 8
    grid = expand({"scenario": "fish_pickup", "current_field": "grid", "field_file": "flow.npz", "current": [0.1, 0.3]})
    assert len(grid) == 1 and grid[0].current == 0.0 and grid[0].field_file == "flow.npz"
    assert expand({"scenario": "fish_pickup", "field_file": "flow.npz"})[0].field_file is None
    with pytest.raises(GridError, match="needs field_file"):
        expand({"scenario": "fish_pickup", "current_field": "grid"})
    with pytest.raises(UnknownNameError, match="unknown current field 'river'; valid: uniform, ras, grid"):
        expand({"scenario": "fish_pickup", "current_field": "river"})


def test_a_plan_out_of_an_arm_s_reach_is_each_run_s_error():
    from bravo_sim.tasks.sweep.runs import make_plans, run_one

    from bravo_sim.tasks.scenarios.geometry import WallPatch

    spec = expand({"scenario": "tank_cleaning", "arm": "bravo7_mk2", "patch": [0.0, WallPatch().height, 0.20]})[0]
    plans = make_plans([spec])
    record = run_one(spec, plans[spec.plan_key], None)
    assert record["status"] == "error" and "radius 0.2 m" in record["error"] and record["arm"] == "bravo7_mk2"
