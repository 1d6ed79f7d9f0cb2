"""Long commands say how far they are: plain lines off a terminal, counts that add up."""

import io

import numpy as np
import pytest

from bravo_sim.tasks.studies import reach
from bravo_sim.tasks.outputs.progress import Progress


def test_plain_progress_lines_count_up_and_end_with_the_total():
    stream = io.StringIO()
    with Progress(4, "cell", "reach map", stream=stream, interval=0.0) as progress:
        for _ in range(4):
            progress.update()
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("bravo-sim: reach map: 1/4 cells (25%)") and "left" in lines[0]
    assert lines[-1].startswith("bravo-sim: reach map: 4/4 cells (100%)") and "left" not in lines[-1]
    assert len(lines) == 4  # three on the way (the last update is the closing line's), one at the end


def test_plain_progress_lines_are_rate_limited():
    stream = io.StringIO()
    with Progress(1000, "run", "sweep", stream=stream, interval=3600.0) as progress:
        for _ in range(1000):
            progress.update()
    assert stream.getvalue().splitlines() == [stream.getvalue().splitlines()[-1]]  # only the closing line
    assert "1000/1000 runs" in stream.getvalue()


@pytest.mark.slow
def test_reach_map_progress_adds_up_and_chunking_changes_nothing(monkeypatch):
    monkeypatch.setattr(reach, "FLOOR_BOX", ((0.25, 0.45), (-0.1, 0.1)))
    monkeypatch.setattr(reach, "FLOOR_SPACING", 0.1)
    monkeypatch.setattr(reach, "PATCH_ANGLES", (0.0,))
    monkeypatch.setattr(reach, "PATCH_HEIGHTS", (0.0,))
    told = []
    one = reach.reach_map(workers=1, progress=told.append)
    assert sum(told) == reach.work_count() == 3 * 3 + 1 and len(told) > 2  # seen in steps, not at the end only
    two = reach.reach_map(workers=2)
    assert np.array_equal(one.margin, two.margin, equal_nan=True) and np.array_equal(one.cause, two.cause)
    assert np.array_equal(one.yaw_ok, two.yaw_ok) and one.patches == two.patches


def test_task_episodes_are_told_as_each_ends():
    from bravo_sim.tasks.suite import expert

    steps_seen, told = [], []
    report = expert.run_episodes("reach", "zero", 2, 5, {"max_current": 0.0}, on_step=lambda env, ts: steps_seen.append(1),
                                 on_episode=lambda i, ret, ok, n: told.append((i, ret, ok, n, len(steps_seen))))
    assert [(i, ret, ok, n) for i, ret, ok, n, _ in told] == list(zip(range(2), report["returns"], report["successes"], report["steps"]))
    assert told[0][4] == report["steps"][0] + 1  # told before the second episode took a step


def test_bench_marks_each_missed_target():
    from bravo_sim.tasks.studies.bench import TARGETS, check_targets, format_bench

    figures = {"closed_loop_ratio": 0.7, "robust_loop_ratio": 0.5, "whole_run_ratio": 0.45, "real_time_factor": 30.0,
               "plan_ms": 300.0, "sweep_speedup": 1.8, "sweep_overhead": 0.05, "sweep_workers": 2, "cases": [], "sweeps": {}}
    checked = {t["key"]: t["met"] for t in check_targets(figures)}
    assert checked == {"closed_loop_ratio": True, "robust_loop_ratio": False, "whole_run_ratio": True, "real_time_factor": True,
                       "plan_ms": False, "sweep_speedup": True, "sweep_overhead": True}
    text = format_bench(figures)
    missed = [line for line in text.splitlines() if "MISSED" in line]
    assert len(missed) == 2 and "(robust)" in missed[0] and "planning" in missed[1]
    assert len([line for line in text.splitlines() if line.strip().startswith("ok")]) == len(TARGETS) - 2
    assert "sweep_speedup" not in {t["key"] for t in check_targets({**figures, "sweep_workers": 1})}  # one worker: no speed-up to judge


def test_the_task_command_says_how_far_it_is_on_stderr(capsys, monkeypatch):
    from bravo_sim.tasks.cli import main as cli
    from bravo_sim.tasks.outputs import progress

    monkeypatch.setattr(progress, "PLAIN_INTERVAL", 0.0)
    assert cli.main(["task", "reach", "--policy", "zero", "--episodes", "1", "--max-current", "0"]) == 0
    captured = capsys.readouterr()
    told = [line for line in captured.err.splitlines() if line.startswith("bravo-sim: reach / zero, 1 episode(s):")]
    from bravo_sim.tasks.suite import CONTROL_TIMESTEPS, TIME_LIMITS

    steps = round(TIME_LIMITS["reach"] / CONTROL_TIMESTEPS["reach"])  # 15 s at reach's 20 ms
    assert len(told) > 100 and told[-1].split(": ")[-1].startswith(f"{steps}/{steps} steps (100%)")
    assert not any("steps (" in line for line in captured.out.splitlines())  # stdout: the episodes and the summary only
