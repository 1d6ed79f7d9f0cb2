"""The closed loop (tasks/run/loop.py) against the same loop written plainly, step by step;
a run's metrics against their schema (tasks/run/schema.py)."""

import mujoco
import numpy as np
import pytest

import bravo_sim
from bravo_sim.recording.recording import Recorder
from bravo_sim.flow.forcing import relative_fluctuation
from bravo_sim.water.turbulence import turbulent_current
from bravo_sim.controllers.factory import make_controller
from bravo_sim.controllers.models import controller_model
from bravo_sim.tasks.run.loop import ClosedLoop, Ticks, reference_loop
from bravo_sim.tasks.run.request import RunRequest
from bravo_sim.tasks.run.schema import OPTIONAL_KEYS, REQUIRED_KEYS
from bravo_sim.tasks.scenarios.plans import Planner

EVERY = 10


@pytest.fixture(scope="module")
def plan():
    return Planner().plan("fish_pickup")


def _loop(plan, steps: int, controller_name: str, runner, current=(0.0, 0.3, 0.0), field=None):
    """Run ``steps`` steps of the plan's start with turbulence, jaw commands and the recorder,
    through ``runner`` (ClosedLoop(...).run or reference_loop); the recording and the end state.
    With a current ``field`` the plant has its forcing and the controller is the exact one."""
    plant = bravo_sim.load_model(current=current) if field is None else bravo_sim.load_model(current_field=field)
    data = mujoco.MjData(plant)
    index = bravo_sim.ArmIndex.of(plant)
    mujoco.mj_resetDataKeyframe(plant, data, plant.key("stowed").id)
    data.qpos[index.qpos] = plan.start
    plan.place(plant, data)
    mujoco.mj_forward(plant, data)
    limits = plant.actuator_ctrlrange[index.actuators, 1].copy()
    traj = plan.trajectory
    ticks = steps // EVERY
    forcing = None
    if field is None:
        controller = make_controller(controller_name, controller_model("nominal", True, current), plant.opt.timestep, limits)
        wind = list(turbulent_current(np.asarray(current), 0.2, 0.5, EVERY * plant.opt.timestep, ticks + 1, np.random.default_rng(3)))
    else:
        fluctuation = relative_fluctuation(0.2, 0.5, EVERY * plant.opt.timestep, ticks + 1, np.random.default_rng(3))
        forcing, wind = bravo_sim.FieldForcing(plant, data, field, fluctuation, sites=(index.tcp_site,)), None
        controller = make_controller(controller_name, controller_model("exact", True, current_field=field), plant.opt.timestep, limits)
        controller.know_force(forcing.known[index.dof_slice])
    rows = list(controller.feedforward(traj.q[: steps + 1], traj.qd[: steps + 1], traj.qdd[: steps + 1]))
    jaw = plan.jaw_command_at(traj.times[: steps + 1])[: ticks * EVERY : EVERY]
    recorder = Recorder(plant, index, ticks + 2, forcing=forcing)
    hooked = []
    q = data.qpos[index.qpos[0] : index.qpos[0] + 6]
    qd = data.qvel[index.dof[0] : index.dof[0] + 6]
    ctrl = data.ctrl[index.actuators[0] : index.actuators[0] + 6]
    jaw_view = data.qpos[index.jaw_qpos[0] : index.jaw_qpos[0] + 2]
    settings = Ticks(EVERY, jaw=jaw, jaw_actuator=index.jaw_actuator, set_jaw=controller.set_jaw, jaw_view=jaw_view, wind=wind,
                     field=None if forcing is None else forcing.update, record=recorder.record, on_tick=lambda d, tick: hooked.append((tick, d.time)))
    args = (plant, data, controller.fast_step(q, qd, ctrl), rows, controller.commanded_torque, settings)
    done = runner(*args)
    done = done if isinstance(done, int) else done.steps
    return recorder.recording, data, hooked, done


@pytest.mark.parametrize("controller", ["idc", "robust"])
@pytest.mark.parametrize("steps", [400, 437])  # whole ticks, and a remainder after the last one
def test_the_fast_loop_is_the_plain_loop_bit_for_bit(plan, controller, steps):
    fast = _loop(plan, steps, controller, lambda *a: ClosedLoop(*a).run())
    plain = _loop(plan, steps, controller, reference_loop)
    assert fast[3] == plain[3] == steps
    assert fast[0].count == plain[0].count == steps // EVERY + 1
    for name in ("time", "qpos", "qvel", "ctrl", "tau_cmd", "current"):
        np.testing.assert_array_equal(getattr(fast[0], name)[: fast[0].count], getattr(plain[0], name)[: plain[0].count], err_msg=name)
    np.testing.assert_array_equal(fast[1].qpos, plain[1].qpos)
    np.testing.assert_array_equal(fast[1].qvel, plain[1].qvel)
    assert fast[2] == plain[2] and [t for t, _ in fast[2]] == list(range(steps // EVERY))


@pytest.mark.parametrize("controller", ["idc", "robust"])
def test_the_fast_loop_is_the_plain_loop_bit_for_bit_in_a_current_field(plan, controller):
    field = bravo_sim.current_field("ras", speed=0.3)
    fast = _loop(plan, 437, controller, lambda *a: ClosedLoop(*a).run(), field=field)
    plain = _loop(plan, 437, controller, reference_loop, field=field)
    assert fast[3] == plain[3] == 437
    for name in ("time", "qpos", "qvel", "ctrl", "tau_cmd", "current", "wind", "applied"):
        np.testing.assert_array_equal(getattr(fast[0], name)[: fast[0].count], getattr(plain[0], name)[: plain[0].count], err_msg=name)
    assert np.any(fast[0].applied[: fast[0].count] != 0.0)  # the correction was there to compare
    np.testing.assert_array_equal(fast[1].qvel, plain[1].qvel)


def test_both_loops_stop_at_the_same_tick_on_a_blow_up(plan):
    # A current far beyond any motor: MuJoCo's bad-state warnings fire within a few ticks.
    fast = _loop(plan, 400, "idc", lambda *a: ClosedLoop(*a).run(), current=(0.0, 3e4, 0.0))
    plain = _loop(plan, 400, "idc", reference_loop, current=(0.0, 3e4, 0.0))
    assert fast[3] == plain[3] < 400 and fast[3] % EVERY == 0


def _in_schema(metrics: dict) -> None:
    assert [k for k in metrics if k in REQUIRED_KEYS] == list(REQUIRED_KEYS)
    assert set(metrics) - set(REQUIRED_KEYS) <= set(OPTIONAL_KEYS), set(metrics) - set(REQUIRED_KEYS) - set(OPTIONAL_KEYS)


@pytest.mark.parametrize("scenario", ["fish_pickup", "thesis_cleaning"])
def test_a_runs_metrics_follow_their_schema(scenario, tmp_path):
    from bravo_sim.tasks.run.runner import run

    request = RunRequest.resolve(scenario, seed=1)
    plan = Planner(water=request.water, arm=request.arm).plan(scenario)
    metrics = run(plan, request.config(), tmp_path / "run.mcap").metrics
    _in_schema(metrics)
    assert "log_wall_time_s" in metrics and ("fish_to_tcp_mm" in metrics) == (scenario == "fish_pickup")
    assert ("thesis" in metrics) == (scenario == "thesis_cleaning")


def test_a_request_fills_the_scenarios_defaults_once():
    case, thesis = RunRequest.resolve("tank_cleaning"), RunRequest.resolve("thesis_pickup")
    assert (case.current, case.controller_model, case.drag_factor) == (0.3, "exact", None)
    assert (thesis.current, thesis.controller_model, thesis.drag_factor) == (1.0, "nominal", 1.25)
    dry = RunRequest.resolve("fish_pickup", water=False, current=0.4, turbulence=0.2, fish=(0.4, 0.0, 0.0), patch=(0, 0, 0))
    assert (dry.current, dry.turbulence, dry.fish, dry.patch) == (0.0, 0.0, (0.4, 0.0, 0.0), None)
    config = RunRequest.resolve("thesis_cleaning", current_direction=(1.0, 0.0, 0.0)).config()
    assert config.current == (1.0, 0.0, 0.0) and not config.joint_limits and not config.contacts
    # Ids of runs that sweeps made before requests had a class of their own: they still hold.
    assert RunRequest.resolve("tank_cleaning", current=0.3, turbulence=0.1, seed=1).run_id == "97f891010df6cd2f"
