"""The dm_control tasks: dm_control.suite's own suite_test.py checks, ported; dm_env conformance;
load() as dm_control's."""

import unittest
from unittest import mock

import numpy as np
import pytest
from dm_control.rl import control
from dm_env import test_utils

from bravo_sim.tasks import suite

DOMAINS_AND_TASKS = suite.ALL_TASKS


def uniform_random_policy(action_spec, random=None):
    state = np.random.RandomState(random)
    return lambda time_step: state.uniform(action_spec.minimum, action_spec.maximum)


def step_environment(env, policy, num_episodes=5, max_steps_per_episode=10):
    for _ in range(num_episodes):
        step_count = 0
        time_step = env.reset()
        yield time_step
        while not time_step.last():
            time_step = env.step(policy(time_step))
            step_count += 1
            yield time_step
            if step_count >= max_steps_per_episode:
                break


def make_trajectory(domain, task, seed, **kwargs):
    env = suite.load(domain, task, task_kwargs={"random": seed})
    return step_environment(env, uniform_random_policy(env.action_spec(), random=seed), **kwargs)


def test_constants():
    assert len(suite.ALL_TASKS) == sum(len(t) for t in suite.TASKS_BY_DOMAIN.values()) == 3
    assert set(suite.BENCHMARKING) | set(suite.EXTRA) == set(suite.ALL_TASKS)
    assert suite.TASKS_BY_DOMAIN == {"bravo": ("reach", "fish_pickup", "tank_cleaning")}


@pytest.mark.parametrize("domain, task", DOMAINS_AND_TASKS)
def test_components_have_names(domain, task):
    model = suite.load(domain, task).physics.model
    for kind, size in (("body", "nbody"), ("joint", "njnt"), ("geom", "ngeom"), ("site", "nsite"), ("camera", "ncam"),
                       ("light", "nlight"), ("mesh", "nmesh"), ("texture", "ntex"), ("material", "nmat"),
                       ("equality", "neq"), ("tendon", "ntendon"), ("actuator", "nu"), ("sensor", "nsensor")):
        for i in range(getattr(model, size)):
            assert model.id2name(i, kind) != "", (kind, i)


@pytest.mark.parametrize("domain, task", DOMAINS_AND_TASKS)
def test_model_has_at_least_2_cameras(domain, task):
    assert suite.load(domain, task).physics.model.ncam >= 2


def _validate(time_step, observation_spec, benchmark):
    obs = dict(time_step.observation)
    for name, spec in observation_spec.items():
        array = obs.pop(name)
        assert array.shape == spec.shape and array.dtype == spec.dtype, name
        assert np.all(np.isfinite(array)), name
    assert not obs, f"observation has arrays not in the spec: {list(obs)}"
    if time_step.first():
        assert time_step.reward is None and time_step.discount is None
    else:
        assert isinstance(time_step.discount, float) and 0 <= time_step.discount <= 1
        if benchmark:
            assert isinstance(time_step.reward, float) and 0 <= time_step.reward <= 1


@pytest.mark.parametrize("domain, task", DOMAINS_AND_TASKS)
def test_task_conforms_to_spec(domain, task):
    benchmark = (domain, task) in suite.BENCHMARKING
    env = suite.load(domain, task)
    observation_spec, action_spec = env.observation_spec(), env.action_spec()  # before any reset
    if benchmark:
        assert np.all(action_spec.minimum == -1.0) and np.all(action_spec.maximum == 1.0)
    for time_step in step_environment(env, uniform_random_policy(action_spec)):
        _validate(time_step, observation_spec, benchmark)


@pytest.mark.slow
@pytest.mark.parametrize("domain, task", DOMAINS_AND_TASKS)
def test_environment_is_deterministic(domain, task):
    for a, b in zip(make_trajectory(domain, task, 0), make_trajectory(domain, task, 0)):
        assert (a.step_type, a.reward, a.discount) == (b.step_type, b.reward, b.discount)
        for key in a.observation:
            np.testing.assert_array_equal(a.observation[key], b.observation[key], err_msg=key)


def _assert_colours(physics, reward):
    colours = physics.named.model.mat_rgba
    for name in ("self", "effector", "target"):
        blend = reward**4
        expected = blend * colours[name + "_highlight"] + (1 - blend) * colours[name + "_default"]
        np.testing.assert_array_almost_equal(expected, colours[name], err_msg=name)


@pytest.mark.parametrize("domain, task", suite.REWARD_VIZ)
def test_visualize_reward(domain, task):
    env = suite.load(domain, task, visualize_reward=True)
    action = np.zeros(env.action_spec().shape)
    with mock.patch.object(env.task, "get_reward") as get_reward:
        for value, expected, act in ((-3.0, 0.0, env.reset), (0.5, 0.5, lambda: env.step(action)),
                                     (2.0, 1.0, lambda: env.step(action)), (0.25, 0.25, env.reset)):
            get_reward.reset_mock()
            get_reward.return_value = value
            act()
            get_reward.assert_called_with(env.physics)
            _assert_colours(env.physics, expected)
    # The arm and the target wear the blended materials, so the colours show in a frame.
    model = env.physics.model
    assert model.geom_matid[model.name2id("jaw_left_visual", "geom")] == model.name2id("effector", "material")
    assert model.site_matid[model.name2id("target", "site")] == model.name2id("target", "material")


@pytest.mark.parametrize("domain, task", DOMAINS_AND_TASKS)
def test_task_supports_environment_kwargs(domain, task):
    env = suite.load(domain, task, environment_kwargs=dict(flat_observation=True))
    assert set(env.observation_spec()) == {control.FLAT_OBSERVATION_KEY}


@pytest.mark.parametrize("domain, task", DOMAINS_AND_TASKS)
def test_observation_arrays_dont_share_memory(domain, task):
    env = suite.load(domain, task)
    first = env.reset()
    second = env.step(np.zeros(env.action_spec().shape))
    for name, array in first.observation.items():
        assert not np.may_share_memory(array, second.observation[name]), name


# Random actions seldom close both fingers on the fish; dm_control's own test skips the
# manipulator's touch sensors for the same reason.
SELDOM_CHANGED = {"fish_contacts"}


@pytest.mark.slow
@pytest.mark.parametrize("domain, task", DOMAINS_AND_TASKS)
def test_observations_dont_contain_constant_elements(domain, task):
    env = suite.load(domain, task, task_kwargs={"observe_current": True})
    observations = {name: [] for name in env.observation_spec()}
    policy = uniform_random_policy(env.action_spec(), random=0)
    for time_step in step_environment(env, policy, num_episodes=2, max_steps_per_episode=1000):
        for name, array in time_step.observation.items():
            observations[name].append(array)
    constant = {name: np.all(np.array(arrays) == arrays[0], axis=0) for name, arrays in observations.items()
                if name not in SELDOM_CHANGED}
    assert not [name for name, c in constant.items() if np.any(c)], constant


@pytest.mark.parametrize("domain, task", DOMAINS_AND_TASKS)
def test_initial_state_is_randomized(domain, task):
    env = suite.load(domain, task, task_kwargs={"random": 42})
    first, second = env.reset().observation, env.reset().observation
    assert not all(np.all(first[k] == second[k]) for k in first)
    assert np.all(first["joint_angles"] != second["joint_angles"])  # the arm's start, not only a target


class _Conformance(test_utils.EnvironmentTestMixin):
    task = ""

    def make_object_under_test(self):
        return suite.load("bravo", self.task, task_kwargs={"random": 0})


for _name in suite.TASKS:
    globals()[f"TestDmEnvConformance_{_name}"] = type(f"TestDmEnvConformance_{_name}", (_Conformance, unittest.TestCase), {"task": _name})


def test_load_takes_the_task_name_alone_and_rejects_unknown_names_as_value_errors():
    assert isinstance(suite.load("reach").task, suite.Reach)
    with pytest.raises(ValueError, match="unknown task 'swim'; valid: reach, fish_pickup, tank_cleaning"):
        suite.load("bravo", "swim")
    with pytest.raises(ValueError, match="unknown domain 'cartpole'; valid: bravo"):
        suite.load("cartpole", "swing_up")
    with pytest.raises(suite.UnknownTaskError):
        suite.load("swim")


def test_load_s_docstring_puts_the_pixel_options_under_task_kwargs():
    """``pixels``, ``pixel_size`` and ``pixels_only`` are taken from task_kwargs only (issue 13, 10a)."""
    doc = suite.load.__doc__
    task_part = doc[doc.index("task_kwargs:"): doc.index("environment_kwargs:")]
    environment_part = doc[doc.index("environment_kwargs:"): doc.index("visualize_reward:")]
    assert all(name in task_part for name in ("``pixels``", "``pixel_size``", "``pixels_only``"))
    assert "pixel" not in environment_part
