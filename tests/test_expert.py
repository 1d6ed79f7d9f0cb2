"""The scripted expert solves every task and out-earns what misses the tasks' criteria; the
``bravo-sim task`` command; video."""

import json
import subprocess
import sys
from unittest import mock

import mujoco
import numpy as np
import pytest

from bravo_sim.errors import BravoSimError
from bravo_sim.tasks import suite
from bravo_sim.tasks.suite import expert
from bravo_sim.tasks.cli import task as task_cli
from bravo_sim.tasks.outputs import video
from bravo_sim.tasks.scenarios.geometry import FishPose, WallPatch
from bravo_sim.tasks.run.config import RunConfig


def _episode(task, policy, seed, **kwargs):
    """(plain return, success, last discount): the expert's actions are torques."""
    env = suite.load("bravo", task, task_kwargs={"random": seed, "action_mode": expert.Expert.action_mode, **kwargs})
    step, total = env.reset(), 0.0
    while not step.last():
        step = env.step(policy(step))
        total += step.reward
    return total, env.task.success, step.discount


@pytest.mark.slow
@pytest.mark.parametrize("task", suite.TASKS)
def test_the_expert_solves_each_task_through_observations_and_actions_only(task):
    policy = expert.Expert(task)
    geometries = set()
    for seed in (0, 1, 2):  # random fish pose, patch, start and current up to 0.4 m/s
        ret, success, discount = _episode(task, policy, seed)
        assert success and discount == 1.0, (task, seed)
        env = suite.load(task, task_kwargs={"random": seed})
        env.reset()
        geometries.add(repr(getattr(env.task, {"fish_pickup": "fish", "tank_cleaning": "patch"}.get(task, "target"))))
    assert len(geometries) == 3
    env = suite.load(task, task_kwargs={"random": 0})
    zero_return, zero_success, _ = _episode(task, expert.zero_policy(env), 0)
    assert not zero_success and zero_return < ret / 3


@pytest.mark.slow
def test_a_dry_controller_that_misses_the_5_mm_earns_far_less_than_the_expert():
    # Before: a dry controller never within 5 mm scored 98 % of the expert's return.
    expert_return, ok, _ = _episode("tank_cleaning", expert.Expert("tank_cleaning"), 4)
    dry_return, dry_ok, _ = _episode("tank_cleaning", expert.Expert("tank_cleaning", model="dry", observer=False), 4)
    assert ok and not dry_ok and dry_return < 0.4 * expert_return


@pytest.mark.slow
def test_hovering_over_the_fish_without_closing_earns_far_less_than_the_pickup():
    # Before: hovering without a grasp earned 71 % of the expert's return.
    pickup = expert.Expert("fish_pickup")

    def hover(step):
        action = pickup(step)
        action[6] = 1.0  # jaws stay open
        return action

    expert_return, ok, _ = _episode("fish_pickup", expert.Expert("fish_pickup"), 2)
    hover_return, hover_ok, _ = _episode("fish_pickup", hover, 2)
    assert ok and not hover_ok and hover_return < 0.3 * expert_return


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "bravo_sim.tasks.cli.main", *args], capture_output=True, text=True)


@pytest.mark.slow
def test_task_command_reports_returns_and_success_as_json():
    out = _cli("task", "reach", "--policy", "expert", "--episodes", "2", "--seed", "5", "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout.splitlines()[-1])
    assert {"task", "policy", "episodes", "success_rate", "mean_return", "returns"} <= set(report)
    assert report["task"] == "reach" and report["episodes"] == 2 and len(report["returns"]) == 2
    assert report["success_rate"] == 1.0 and report["mean_return"] == pytest.approx(np.mean(report["returns"]))


@pytest.mark.parametrize("args, message", [
    (("task", "swim"), "unknown task 'swim'; valid: reach, fish_pickup, tank_cleaning"),
    (("task", "reach", "--policy", "smart"), "invalid choice: 'smart'"),
    (("task", "reach", "--episodes", "0"), "--episodes must be >= 1"),
    (("task", "reach", "--video", "x.avi"), "video path must end in .mp4"),
    (("task", "reach", "--fixed-geometry"), "--fixed-geometry applies to fish_pickup and tank_cleaning"),
    (("task", "reach", "--video", "/tmp/v.mp4", "--camera", "moon"), "unknown camera 'moon'; valid: tank_view"),
    (("run", "fish_pickup", "--camera", "side"), "--camera chooses the video's camera: add --video PATH"),
])
@pytest.mark.slow
def test_task_and_video_bad_input_exits_2_with_one_line(args, message):
    out = _cli(*args)
    assert out.returncode == 2 and message in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert out.stdout == ""


@pytest.mark.slow
def test_task_command_reports_each_episodes_geometry_and_fixes_it_on_request():
    out = _cli("task", "fish_pickup", "--policy", "zero", "--episodes", "1", "--fixed-geometry", "--json")
    assert out.returncode == 0, out.stderr
    default = FishPose()
    assert json.loads(out.stdout.splitlines()[-1])["geometry"] == [[default.x, default.y, default.yaw]]
    report = expert.run_episodes("tank_cleaning", "zero", 2, 3, {"time_limit": 0.05})
    drawn = [suite.load("tank_cleaning", task_kwargs={"random": seed}).task for seed in (3, 4)]
    for task in drawn:
        task.draw_scene()
    assert report["geometry"] == [[t.patch.angle, t.patch.height, t.patch.radius] for t in drawn]
    assert report["geometry"][0] != report["geometry"][1]


def test_task_names_spelled_out_for_the_cli_match_the_suite():
    assert task_cli.TASK_NAMES == suite.TASKS


@pytest.mark.slow
def test_an_episode_video_is_h264_at_real_time_with_frames_that_are_not_blank(tmp_path):
    path = tmp_path / "reach.mp4"
    env = suite.load("reach", task_kwargs={"random": 0, "action_mode": "torque"})
    policy = expert.Expert("reach")
    with video.VideoWriter(path) as writer:
        on_step = task_cli._video_steps(writer, "tank_view")
        step = env.reset()
        on_step(env, step)
        for _ in range(round(0.4 / env.control_timestep())):  # 0.4 s: 10 frames at 25 fps
            step = env.step(policy(step))
            on_step(env, step)
    assert writer.frames == 11
    import imageio_ffmpeg

    meta = imageio_ffmpeg.read_frames(str(path)).__next__()
    assert meta["codec"] == "h264" and meta["fps"] == video.FPS and tuple(meta["size"]) == video.SIZE
    frames = video.read_frames(path)
    assert len(frames) == 11
    for frame in frames:
        assert frame.std() > 20  # a scene, not a blank frame
        assert frame[:12].mean() < frame[20:].mean()  # the caption band


def test_run_video_renders_the_runners_ticks(tmp_path):
    plan = expert._plan("fish_pickup")
    config = RunConfig(current=(0.0, 0.3, 0.0))
    recorder = video.RunVideo(plan, config, tmp_path / "run.mp4", "fish_view")
    data = mujoco.MjData(recorder.model)
    mujoco.mj_resetDataKeyframe(recorder.model, data, recorder.model.key("stowed").id)
    for tick in range(6):
        mujoco.mj_forward(recorder.model, data)
        recorder.on_tick(data, tick)
        data.time += 0.02
    recorder.close()
    frames = video.read_frames(tmp_path / "run.mp4")
    assert len(frames) == 3 and all(f.std() > 20 for f in frames)  # every 2nd 50 Hz tick: 25 fps
    assert "current 0.30 m/s" in video.caption(0.0, np.array([0, 0.3, 0]), "descend", 1e-3)


@pytest.mark.slow
def test_bravo_sim_run_video_goes_through_the_runners_on_tick(tmp_path, monkeypatch, capsys):
    from bravo_sim.tasks.cli import main as cli
    from bravo_sim.tasks.outputs import progress

    monkeypatch.setattr(video, "FPS", 2)  # two frames a simulated second keep the test short
    monkeypatch.setattr(progress, "PLAIN_INTERVAL", 0.0)
    path = tmp_path / "run.mp4"
    code = cli.main(["run", "thesis_pickup", "--controller", "robust", "--no-log", "--video", str(path), "--camera", "side"])
    assert code == 0
    captured = capsys.readouterr()
    told = [line for line in captured.err.splitlines() if line.startswith("bravo-sim: run with video")]
    assert len(told) > 10 and "(100%)" in told[-1]  # it says how far it is, all the way
    assert "loop 0x real time" not in captured.out
    frames = video.read_frames(path)
    assert 10 <= len(frames) <= 2 * 30 and all(f.std() > 20 for f in frames)
    assert not np.array_equal(frames[0], frames[len(frames) // 2])  # the arm moved


@pytest.mark.slow
def test_the_expert_plans_a_fixed_fish_or_patch_it_reads_from_the_observation():
    ret, success, _ = _episode("fish_pickup", expert.Expert("fish_pickup"), 0, fish=(0.35, 0.1, 1.0), max_current=0.0)
    assert success
    ret, success, _ = _episode("tank_cleaning", expert.Expert("tank_cleaning"), 0, patch=(0.0, 0.1, 0.1), max_current=0.0)
    assert success


def test_the_cleaning_expert_refuses_an_approach_longer_than_the_tasks():
    with pytest.raises(BravoSimError, match="longer than the task's 5 s approach time"):
        with mock.patch.object(suite, "APPROACH_TIME", 5.0):
            expert.cleaning_reference(0.002, WallPatch(0.0, 0.1, 0.1))
