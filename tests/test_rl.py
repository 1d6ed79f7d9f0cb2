"""What an off-the-shelf agent meets: the Gymnasium environments, the action modes, the reach
shaping's table, returns that rank the expert above the baselines."""

import pathlib
import warnings

import gymnasium
import mujoco
import numpy as np
import pytest

import bravo_sim
from gymnasium.utils.env_checker import check_env

import bravo_sim.tasks.gym as bravo_gym
from bravo_sim.arm.arms import arm_parameters
from bravo_sim.controllers.servo_limits import ServoLimits
from bravo_sim.tasks import suite
from bravo_sim.tasks.suite import expert, reach, shaping

README = pathlib.Path(__file__).resolve().parent.parent / "README.md"


def _check(task, mode):
    env = gymnasium.make(bravo_gym.ENV_IDS[task], task_kwargs={"action_mode": mode}, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")  # the observation is unbounded, as dm_control's
        check_env(env.unwrapped)
    env.close()


def test_check_env_passes_on_reach_in_the_default_mode():
    _check("reach", suite.DEFAULT_ACTION_MODE)


@pytest.mark.slow
@pytest.mark.parametrize("mode", suite.ACTION_MODES)
@pytest.mark.parametrize("task", suite.TASKS)
def test_check_env_passes_for_every_task_and_action_mode(task, mode):
    _check(task, mode)


def test_the_ids_reseed_report_success_and_render():
    env = gymnasium.make("bravo_sim/Reach-v0", render_mode="rgb_array", render_size=(48, 64))
    first, info = env.reset(seed=4)
    again, _ = env.reset(seed=4)
    other, _ = env.reset(seed=5)
    assert np.array_equal(first, again) and not np.array_equal(first, other)
    assert info["is_success"] is False and info["distance"] == pytest.approx(np.linalg.norm(first[-3:]), rel=1e-5)
    _, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert 0.0 <= reward <= 1.0 and not terminated and not truncated and "is_success" in info
    assert env.render().shape == (48, 64, 3)
    assert env.unwrapped.observation_keys[-1] == "to_target"
    with pytest.raises(ValueError, match="seed with reset"):
        bravo_gym.BravoEnv("reach", {"random": 1})


@pytest.mark.slow
def test_a_vector_of_two_in_subprocesses_steps():
    envs = gymnasium.make_vec("bravo_sim/Reach-v0", num_envs=2, vectorization_mode="async")
    obs, info = envs.reset(seed=0)
    assert obs.shape == (2, 22) and not np.array_equal(obs[0], obs[1])
    obs, rewards, terminated, truncated, info = envs.step(np.zeros((2, 7), np.float32))
    assert rewards.shape == (2,) and info["is_success"].shape == (2,)
    envs.close()


def test_the_readme_tabulates_the_reach_reward_as_it_is_and_it_keeps_paying_all_the_way_in():
    table = shaping.reward_table(reach.reach_reward)
    assert table in README.read_text()
    earned = [reach.reach_reward(d) for d in shaping.TABLE_DISTANCES]
    assert all(0.0 < r < reach.REACH_SHAPING for r in earned[:-1]) and min(np.diff(earned)) > 0.1  # 10 mm: inside, 1
    assert reach.reach_reward(reach.REACH_TOLERANCE) == 1.0
    distances = np.geomspace(0.0101, 1.0, 50)
    assert np.all(np.diff([reach.reach_reward(d) for d in distances]) < 0)


def _run(mode, actions, seconds, **kwargs):
    env = suite.load("reach", task_kwargs={"random": 2, "action_mode": mode, "max_current": 0.0, **kwargs})
    env.reset()
    for _ in range(int(round(seconds / env.control_timestep()))):
        env.step(actions)
    return env


def test_zero_residual_torque_holds_the_arm_in_still_water():
    env = _run("torque_residual", np.zeros(7), 0.0)
    start = env.physics.joint_angles()
    for _ in range(100):
        env.step(np.zeros(7))
    assert np.max(np.abs(env.physics.joint_angles() - start)) < 1e-3
    # The holding torque, from the controller's still-water model, leaves the plant (another
    # model, contacts and limits on) at rest: its own forward dynamics find no acceleration.
    physics = env.physics
    m, d = physics.model.ptr, physics.data.ptr
    d.qvel[:] = 0.0
    d.ctrl[:6] = env.task.actuation.holding_torque(physics)
    mujoco.mj_forward(m, d)
    assert np.max(np.abs(d.qacc[:6])) < 1e-3
    zero_torque = _run("torque", np.array([0, 0, 0, 0, 0, 0, 0.0]), 1.0)
    assert np.max(np.abs(zero_torque.physics.joint_angles() - start)) > 0.05  # without it the arm sags


def test_joint_position_actions_reach_their_setpoints_within_the_limits():
    limits = ServoLimits.for_arm()
    low, high = np.array(limits.position[:6]).T
    action = np.array([0.1, 0.3, -0.2, 0.1, 0.2, -0.3, 0.0])
    env = _run("joint_position", action, 6.0)
    stowed = np.array(arm_parameters(env.task.arm).stowed_pose)
    setpoint = np.where(action[:6] > 0, stowed + action[:6] * (high - stowed), stowed + action[:6] * (stowed - low))
    q = env.physics.joint_angles()
    assert np.all((low <= setpoint) & (setpoint <= high))
    np.testing.assert_allclose(q, setpoint, atol=0.01)  # the servo's profiled move, tracked by the controller
    np.testing.assert_allclose(env.task.actuation.bank.setpoints[0, :6], setpoint)


def test_joint_velocity_actions_run_the_joints_at_a_fraction_of_their_limit():
    action = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0])
    env = _run("joint_velocity", action, 4.0)  # 0.785 rad/s reached in 1 s at 0.785 rad/s^2
    observed = env.task.get_observation(env.physics)["joint_velocities"]
    np.testing.assert_allclose(observed, action[:6], atol=0.02)  # the observation is that fraction
    np.testing.assert_allclose(env.physics.joint_velocities()[5], 0.5 * 1.57, atol=0.02)


def test_a_bad_action_mode_names_the_valid_ones():
    with pytest.raises(bravo_sim.BravoSimError, match="joint_position"):
        suite.load("reach", task_kwargs={"action_mode": "pwm"})
    with pytest.raises(bravo_sim.BravoSimError, match="raw_actions needs"):
        suite.load("reach", task_kwargs={"action_mode": "joint_velocity", "raw_actions": True})


@pytest.mark.slow
@pytest.mark.parametrize("task", suite.TASKS)
def test_the_expert_plain_return_is_over_three_times_the_random_and_zero_policies(task):
    returns = {policy: expert.run_episodes(task, policy, episodes=1, seed=0)["mean_return"] for policy in ("expert", "random", "zero")}
    assert returns["expert"] > 3 * max(returns["random"], returns["zero"]), returns
