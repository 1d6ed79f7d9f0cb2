"""The tasks' structure: actions, randomness only from the task's seed, rewards at the tasks'
tolerances, termination and success, pixels."""

import numpy as np
import pytest

import bravo_sim
from bravo_sim import scene
from bravo_sim.planning.paths import circular_arc
from bravo_sim.tasks import suite
from bravo_sim.tasks.scenarios import geometry
from bravo_sim.tasks.suite import geometry as suite_geometry
from bravo_sim.tasks.suite import fish_pickup, reach
from bravo_sim.tasks.suite import tank_task as suite_tasks
from tests.ik_helpers import solve_tcp


def _start(name, **kwargs):
    env = suite.load("bravo", name, task_kwargs={"random": 3, **kwargs})
    return env, env.reset()


def test_normalized_actions_span_the_actuators_and_raw_actions_are_newton_metres():
    env, _ = _start("reach", action_mode="torque")
    low, high = env.physics.model.actuator_ctrlrange.T
    for action, expected in ((np.ones(7), high), (-np.ones(7), low), (np.zeros(7), (low + high) / 2)):
        env.step(action)
        np.testing.assert_allclose(env.physics.data.ctrl, expected)
    assert env.physics.data.ctrl[6] == pytest.approx(0.25)  # jaw half open at 0
    raw, _ = _start("reach", raw_actions=True, action_mode="torque")
    spec = raw.action_spec()
    np.testing.assert_allclose(spec.maximum[:6], high[:6]) and np.testing.assert_allclose(spec.maximum[6], 0.5)
    raw.step(np.array([10.0, -5.0, 0, 0, 0, 0, 0.4]))
    np.testing.assert_allclose(raw.physics.data.ctrl[[0, 1, 6]], [10.0, -5.0, 0.4])


def test_randomness_comes_from_the_task_seed_and_covers_start_current_and_turbulence():
    runs = {}
    for seed in (7, 7, 8):
        env, first = _start("reach", random=seed, observe_current=True)
        currents = [first.observation["current"]] + [env.step(np.zeros(7)).observation["current"] for _ in range(300)]
        runs.setdefault(seed, []).append((first.observation, np.array(currents), env.task.target))
    (a, ca, ta), (b, cb, tb) = runs[7]
    c, cc, tc = runs[8][0]
    assert all(np.array_equal(a[k], b[k]) for k in a) and np.array_equal(ca, cb) and np.array_equal(ta, tb)
    assert not np.array_equal(a["joint_angles"], c["joint_angles"]) and not np.array_equal(ta, tc)
    assert not np.allclose(ca[0], cc[0])
    offset = a["joint_angles"] - np.asarray(scene.STOWED_POSE)
    assert 0 < np.max(np.abs(offset)) <= suite_tasks.START_SPREAD
    assert np.std(ca[:, 2]) > 0 or np.std(cc[:, 2]) > 0  # turbulence moves the current, vertically too
    mean = ca.mean(axis=0)
    assert np.linalg.norm(mean[:2]) <= 0.4 * 1.5 and abs(mean[2]) < 0.1


def test_the_current_is_not_observed_by_default_and_no_water_means_none():
    env, first = _start("tank_cleaning")
    assert "current" not in first.observation
    env, first = _start("tank_cleaning", water=False, observe_current=True)
    assert not np.any(first.observation["current"])


def test_the_start_pose_is_clear_of_contact_for_many_seeds():
    env = suite.load("reach", task_kwargs={"random": 0})
    for _ in range(20):
        env.reset()
        assert not env.physics.arm_in_contact()


def test_reach_reward_is_one_within_the_tolerance_and_each_halving_of_the_distance_pays_outside():
    env, _ = _start("reach")
    physics, task = env.physics, env.task
    q, residual = solve_tcp(task.target)
    assert residual < 1e-6
    with physics.reset_context():
        physics.named.data.qpos[list(bravo_sim.ARM_JOINTS)] = q
    assert task.get_reward(physics) == 1.0
    earned = []
    for miss in (0.32, 0.16, 0.08, 0.04, 0.02, 0.0101):  # before: 0.203 at 100 mm, 0.240 at 50 mm, 0.250 at 11 mm
        task.target = physics.tcp_position() + np.array([miss, 0.0, 0.0])
        earned.append(task.get_reward(physics))
    assert 0.0 < earned[0] and earned[-1] < reach.REACH_SHAPING
    assert min(np.diff(earned)) > 0.05  # every halving is worth a clear step


def test_cleaning_target_waits_at_the_circle_start_then_goes_once_round_on_the_planned_circle():
    task = suite.TankCleaning(suite.TANK_CLEANING_TIME_LIMIT, random_geometry=False)
    start = task.target(0.0)
    assert np.allclose(task.target(suite.APPROACH_TIME), start)
    assert np.allclose(task.target(suite.APPROACH_TIME + suite.CIRCLE_TIME), start)
    from bravo_sim.planning.paths import circular_arc
    from bravo_sim.tasks.scenarios.case_studies import WALL_NORMAL

    arc = circular_arc(scene.CLEANING_CENTRE, WALL_NORMAL, scene.CLEANING_RADIUS, (0, 0, -1), 2 * np.pi)
    mid = task.target(suite.APPROACH_TIME + suite.CIRCLE_TIME / 2)
    assert np.allclose(mid, arc.point(np.array([0.5]))[0], atol=1e-9)  # same circle, same direction
    speeds = [np.linalg.norm(task.target(t + 0.01) - task.target(t)) / 0.01 for t in np.arange(14, 34, 0.1)]
    assert max(speeds) < 0.12  # m/s: within the planned circle's


def test_a_fish_knocked_out_of_reach_ends_the_episode_with_discount_zero():
    env, _ = _start("fish_pickup")
    with env.physics.reset_context():
        env.physics.named.data.qpos[bravo_sim.FISH_JOINT][:2] = [1.2, 0.0]
    step = env.step(np.zeros(7))
    assert step.last() and step.discount == 0.0 and not env.task.success


def test_a_blow_up_ends_the_episode_with_discount_zero_instead_of_raising():
    env, _ = _start("reach")
    env.physics.data.qvel[0] = 1e12  # MuJoCo: bad qacc, resets the data
    step = env.step(np.zeros(7))
    assert env.physics.diverged() and step.last() and step.discount == 0.0


def test_time_limit_without_success_ends_with_discount_one():
    env, step = _start("reach", time_limit=0.5)
    while not step.last():
        step = env.step(np.zeros(7))
    assert step.discount == 1.0 and not env.task.success


def test_success_is_observable_when_asked_and_the_episode_goes_on_to_the_time_limit():
    env, first = _start("reach", observe_success=True, time_limit=0.5)
    assert first.observation["success"][0] == 0.0
    env.task.success = True
    step, n = env.step(np.zeros(7)), 1
    assert step.observation["success"][0] == 1.0 and not step.last()
    while not step.last():
        step, n = env.step(np.zeros(7)), n + 1
    assert n == round(0.5 / env.control_timestep()) and step.discount == 1.0


def _geometry(name, seed, global_seed, **kwargs):
    np.random.seed(global_seed)  # the global numpy generator must not matter
    env, first = _start(name, random=seed, **kwargs)
    return env, first.observation


def test_the_fish_is_drawn_from_the_task_random_only_reachable_and_placed_where_observed():
    poses = {}
    for seed, global_seed in ((5, 1), (5, 2), (6, 1), (7, 1)):
        env, obs = _geometry("fish_pickup", seed, global_seed)
        fish = env.task.fish
        poses.setdefault(seed, []).append(fish)
        np.testing.assert_allclose(obs["tcp_position"] + obs["to_fish"], fish.centre, atol=1e-9)
        long_axis = obs["fish_orientation"].reshape(3, 3)[:, 0]
        assert abs(abs(long_axis @ [np.cos(fish.yaw), np.sin(fish.yaw), 0]) - 1) < 1e-9
        seen = suite_geometry.fish_from(obs["tcp_position"] + obs["to_fish"], obs["fish_orientation"])
        assert (seen.x, seen.y, seen.yaw) == pytest.approx((fish.x, fish.y, fish.yaw % np.pi), abs=1e-9)
        np.testing.assert_allclose(env.physics.named.model.site_pos["target"], fish.centre)
        suite_geometry.planner().pick_branch(fish)  # reachable: raises if not
    assert poses[5][0] == poses[5][1]
    assert len({(f.x, f.y, f.yaw) for f in (poses[5][0], poses[6][0], poses[7][0])}) == 3
    assert poses[5][0] != geometry.FishPose()


@pytest.mark.slow
def test_the_patch_is_drawn_from_the_task_random_drawn_on_the_wall_and_the_circle_follows_it():
    patches = {}
    for seed, global_seed in ((5, 1), (5, 2), (6, 1), (7, 1)):
        env, obs = _geometry("tank_cleaning", seed, global_seed)
        task, patch, model = env.task, env.task.patch, env.physics.model.ptr
        patches.setdefault(seed, []).append(patch)
        centre = obs["tcp_position"] + obs["to_circle_centre"]
        np.testing.assert_allclose(centre, patch.centre, atol=1e-9)
        np.testing.assert_allclose(obs["axis_to_normal"] + obs["tool_axis"], patch.normal, atol=1e-12)
        radius = np.linalg.norm(obs["to_circle_start"] - obs["to_circle_centre"])
        seen = suite_geometry.patch_from(centre, radius)
        assert (seen.angle, seen.height, seen.radius) == pytest.approx((patch.angle, patch.height, patch.radius), abs=1e-9)
        arc = circular_arc(patch.centre, patch.normal, patch.radius, (0, 0, -1), 2 * np.pi)
        np.testing.assert_allclose(obs["tcp_position"] + obs["to_circle_start"], arc.point(np.array([0.0]))[0], atol=1e-9)
        for fraction in (0.25, 0.5):
            t = suite.APPROACH_TIME + suite.CIRCLE_TIME * fraction
            u = task.angle(t)[0] / (2 * np.pi)
            np.testing.assert_allclose(task.target(t), arc.point(np.array([u]))[0], atol=1e-9)
        markers = np.array([env.physics.named.model.site_pos[f"cleaning_circle_{i:02d}"] for i in range(24)])
        assert np.max(arc.distance(markers)) < 1e-9
        marked = [i for i in range(scene.WALL_SEGMENTS)
                  if model.geom_matid[model.geom("wall_patch" if i == 0 else f"tank_wall_{i:02d}").id] == model.material("wall_patch").id]
        assert marked == [patch.segment]
        suite_geometry.planner().circle_branch(patch, patch.radius)  # the circle fits: raises if not
    assert patches[5][0] == patches[5][1]
    assert len({(p.angle, p.height) for p in (patches[5][0], patches[6][0], patches[7][0])}) == 3


def test_fixed_geometry_options_and_bad_geometry_name_the_valid_forms():
    env, _ = _start("fish_pickup", fish=(0.35, 0.1, 1.0))
    assert env.task.fish == geometry.FishPose(0.35, 0.1, 1.0)
    np.testing.assert_allclose(env.physics.fish_position()[:2], [0.35, 0.1])
    env, _ = _start("fish_pickup", random_geometry=False)
    assert env.task.fish == geometry.FishPose()
    env, _ = _start("tank_cleaning", random_geometry=False)
    assert env.task.patch == geometry.WallPatch(radius=scene.CLEANING_RADIUS)
    np.testing.assert_allclose(env.task.target(0.0), np.asarray(scene.CLEANING_CENTRE) - [0, 0, scene.CLEANING_RADIUS])
    env, _ = _start("tank_cleaning", patch=(0.0, 0.1, 0.1))
    assert env.task.patch == geometry.WallPatch(0.0, 0.1, 0.1)
    for name, kwargs, message in (
        ("fish_pickup", {"fish": (0.3, 0.1)}, r"fish must be a FishPose or \(x \[m\], y \[m\], yaw \[rad\]\)"),
        ("fish_pickup", {"fish": (0.3, 5.0, 0.0)}, "not on the free tank floor"),
        ("fish_pickup", {"fish": (-0.2, 0.6, 0.0)}, "cannot be planned"),
        ("fish_pickup", {"fish": (0.35, 0.1, 1.0), "random_geometry": True}, "either a fixed fish pose or random_geometry=True"),
        ("fish_pickup", {"random_geometry": "yes"}, "random_geometry must be True, False or None"),
        ("tank_cleaning", {"patch": (0.0,)}, r"patch must be a WallPatch or \(angle \[rad\], height \[m\]\[, radius \[m\]\]\)"),
        ("tank_cleaning", {"patch": (1.0, 0.0)}, "cannot be planned"),
    ):
        with pytest.raises(ValueError, match=message):
            suite.load(name, task_kwargs={"random": 0, **kwargs})


def test_pixels_option_and_the_default_camera_sees_the_arm_inside_the_tank():
    env = suite.load("bravo", "reach", task_kwargs={"random": 0, "pixels": "fish_view", "pixel_size": (120, 160)})
    pixels = env.reset().observation["pixels"]
    assert pixels.shape == (120, 160, 3) and pixels.std() > 10
    assert set(env.observation_spec()) >= {"pixels", "joint_angles"}
    with pytest.raises(ValueError, match="unknown camera 'nope'; valid: tank_view, overview"):
        suite.load("reach", task_kwargs={"pixels": "nope"})
    model = env.physics.model.ptr
    assert model.camera(0).name == "tank_view"
    centre = np.array([scene.WALL_DISTANCE - scene.TANK_RADIUS, scene.WALL_PATCH_Y])
    for i in range(model.ncam):
        if model.cam_bodyid[i] == 0:
            assert np.linalg.norm(model.cam_pos[i][:2] - centre) < scene.TANK_RADIUS, model.camera(i).name
    # Camera 0 sees the arm, the fish and the wall patch: each projects into its image.
    physics = env.physics
    from dm_control.mujoco.engine import Camera

    camera = Camera(physics, height=240, width=320, camera_id=0)
    matrix = camera.matrix
    for point in (physics.tcp_position(), physics.fish_position(), np.asarray(scene.CLEANING_CENTRE)):
        u, v, w = matrix @ np.append(point, 1.0)
        assert w < 0 and 0 <= u / w < 320 and 0 <= v / w < 240, point  # dm_control: w < 0 in front


def test_rendering_is_cheap_one_shadow_and_a_small_map():
    model = bravo_sim.load_model()
    assert model.vis.quality.shadowsize <= 1024  # 4096 cost ~140 ms a 320x240 frame
    assert sum(bool(model.light_castshadow[i]) for i in range(model.nlight)) <= 1


@pytest.mark.slow
def test_the_time_limits_fit_the_plans_of_drawn_fish_and_patches():
    # The pickup's plan must lift the fish (and hold it 0.5 s) and the approach must reach the
    # circle before the target starts round it, for whatever the task draws.
    planner = suite_geometry.planner()
    for seed in range(8):
        fish = suite_geometry.draw_fish(np.random.RandomState(seed))
        plan = planner.plan("fish_pickup", fish=fish)
        lifted = {p.name: p for p in plan.phases}["hold"].start
        assert lifted + fish_pickup.FISH_HOLD + 1.0 < suite.FISH_PICKUP_TIME_LIMIT, (seed, fish, lifted)
    for seed in range(4):
        patch = suite_geometry.draw_patch(np.random.RandomState(seed))
        plan = planner.plan("tank_cleaning", patch=patch)
        assert plan.phases[0].start < suite.APPROACH_TIME - 0.5, (seed, patch, plan.phases[0].start)


def test_in_the_tank_s_flow_each_episode_draws_a_wall_speed_and_observes_the_flow_at_the_tcp():
    observed = {}
    for seed in (5, 5, 6):
        env, first = _start("reach", random=seed, observe_current=True, current_field="ras", max_turbulence=0.0, max_current=0.5)
        task, physics = env.task, env.physics
        field = task.forcing.field
        assert field.kind == "ras" and 0.0 <= field.speed <= 0.5
        steps = [env.step(np.zeros(7)) for _ in range(30)]
        tcp = physics.tcp_position()
        expected = field.velocity(tcp)[0]  # the field itself at where the tcp is now (a tick ago at most)
        np.testing.assert_allclose(steps[-1].observation["current"], expected, atol=2e-3 * max(field.speed, 0.1))
        assert np.linalg.norm(physics.model.opt.wind - field.velocity([[0.0, 0.0, 0.0]])[0]) < 1e-12  # the wind: the base's flow
        if field.speed > 0.05:
            assert np.abs(physics.data.qfrc_applied).max() > 0  # the links' local flow beyond the base's
        observed.setdefault(seed, []).append(np.array([s.observation["current"] for s in steps]))
    np.testing.assert_array_equal(*observed[5])  # from the task's random only
    assert not np.allclose(observed[5][0], observed[6][0])
    with pytest.raises(bravo_sim.UnknownNameError, match="uniform, ras, grid"):
        suite.load("reach", task_kwargs={"current_field": "vortex"})
    with pytest.raises(bravo_sim.InvalidArgumentError, match="field_file"):
        suite.load("reach", task_kwargs={"current_field": "grid"})


def test_a_uniform_current_field_is_the_default_mujoco_wind_alone_no_forcing():
    runs = []
    for kwargs in ({}, {"current_field": "uniform"}):
        env, first = _start("reach", random=11, observe_current=True, **kwargs)
        runs.append(np.array([env.step(np.full(7, 0.1)).observation["current"] for _ in range(20)]))
        assert env.task.forcing is None
    np.testing.assert_array_equal(*runs)
