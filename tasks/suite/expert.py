"""A scripted expert for the suite's tasks, and the baselines beside it.

The expert is the case studies' machinery driven through the environment's public API only:
it reads the observation (joint angles and velocities, jaw opening, where the target or the
fish is), plans with :class:`bravo_sim.tasks.scenarios.plans.Planner` (IK branch search, OMPL
collision-free motions, TOPP-RA timing), tracks the plan with inverse dynamics plus the disturbance observer
on the *nominal* controller model (10 g per link off, drag x1.25, current unknown), and
answers with the normalized torque: it drives the tasks in ``action_mode="torque"``
(:attr:`Expert.action_mode`). It keeps its own clock from the episode's first step.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
from scipy.interpolate import CubicSpline

import bravo_sim
from bravo_sim.arm.arms import arm_parameters
from bravo_sim.controllers.factory import make_controller
from bravo_sim.controllers.models import controller_model
from bravo_sim.controllers.protocol import Controller
from bravo_sim.controllers.servo_limits import ServoLimits
from bravo_sim.errors import BravoSimError
from bravo_sim import scene
from bravo_sim.names import DEFAULT_ARM
from bravo_sim.planning.ik import ToolTarget
from bravo_sim.planning.paths import joint_path
from bravo_sim.planning.timing import Trajectory, concatenate, dwell, time_path
from bravo_sim.tasks import suite
from bravo_sim.tasks.scenarios.case_studies import CIRCLE_SEED, PICK_SEED
from bravo_sim.tasks.scenarios.plan import Plan
from bravo_sim.tasks.scenarios.geometry import FishPose, WallPatch, circle_basis
import bravo_sim.tasks.suite.geometry as suite_geometry

JAW_RANGE = (0.0, 0.5)
"""[rad] The jaw servo's command range (its ctrlrange)."""
REACH_SEEDS = (PICK_SEED, CIRCLE_SEED)
"""[rad] IK seeds tried in turn for a reach target."""

Policy = Callable[[object], np.ndarray]
"""``policy(time_step) -> action``."""

_planner = suite_geometry.planner


@functools.lru_cache(maxsize=16)
def _plan(name: str, fish: FishPose | None = None, patch: WallPatch | None = None, arm: str = DEFAULT_ARM) -> Plan:
    """The planner's plan (a pure function of its arguments: cached)."""
    return _planner(arm).plan(name, fish=fish, patch=patch)


def _until(trajectory: Trajectory, end: float) -> Trajectory:
    n = int(round(end / trajectory.dt)) + 1
    return Trajectory(trajectory.dt, trajectory.q[:n], trajectory.qd[:n], trajectory.qdd[:n])


def cleaning_reference(dt: float, patch: WallPatch | None = None, arm: str = DEFAULT_ARM) -> Trajectory:
    """The planned approach to ``patch``'s circle (default: the model's patch), a wait at the
    circle's start, then the circle on the task's schedule: the planned circle's joint path as a
    function of the tool's angle round it, q(theta), followed at theta(t) (qd = q' theta',
    qdd = q'' theta'^2 + q' theta'').

    Raises:
        BravoSimError: The patch cannot be planned, or its approach takes longer than the
            task's approach time.
    """
    patch = WallPatch(radius=scene.CLEANING_RADIUS) if patch is None else patch
    plan = _plan("tank_cleaning", patch=patch, arm=arm)
    circle = plan.phases[0]
    approach = _until(plan.trajectory, circle.start)
    if approach.duration > suite.APPROACH_TIME:
        raise BravoSimError(f"the planned approach to {patch} takes {approach.duration:.2f} s, longer than the "
                            f"task's {suite.APPROACH_TIME:g} s approach time")
    waiting = dwell(approach.q[-1], suite.APPROACH_TIME - approach.duration, dt)
    start, end = (int(round(t / dt)) for t in (circle.start, circle.end))
    q_circle = plan.trajectory.q[start : end + 1]
    e1, e2 = circle_basis(plan.patch)
    tcp = _planner(arm).ik.tcp_positions(q_circle) - plan.patch.centre
    theta = np.unwrap(np.arctan2(tcp @ e2, tcp @ e1))
    theta[0], theta[-1] = 0.0, 2 * np.pi
    keep = [0]  # knots 5 mrad (1 mm of circle) apart at least, strictly increasing
    for i in range(1, len(theta) - 1):
        if theta[i] > theta[keep[-1]] + 5e-3 and theta[i] < 2 * np.pi - 5e-3:
            keep.append(i)
    keep.append(len(theta) - 1)
    path = CubicSpline(theta[keep], q_circle[keep], axis=0)
    times = suite.APPROACH_TIME + dt * np.arange(int(round(suite.CIRCLE_TIME / dt)) + 1)
    task = suite.TankCleaning(suite.TANK_CLEANING_TIME_LIMIT, random_geometry=False)
    angles = np.array([task.angle(t) for t in times])
    th, thd, thdd = angles.T
    q, dq, ddq = path(th), path(th, 1), path(th, 2)
    circling = Trajectory(dt, q, dq * thd[:, None], ddq * thd[:, None] ** 2 + dq * thdd[:, None])
    circling.q[0] = waiting.q[-1]
    return concatenate([approach, waiting, circling])


def reach_reference(target: np.ndarray, dt: float, arm: str = DEFAULT_ARM) -> Trajectory:
    """From the stowed pose (the arm starts near it) to an IK solution at ``target`` [m]:
    the planner's collision-free motion (straight if free, else OMPL's RRT-Connect, seeded),
    timed by TOPP-RA, for the first IK seed that gives one; raises if none does."""
    planner = _planner(arm)
    stowed = np.asarray(arm_parameters(arm).stowed_pose)
    last: Exception | None = None
    seeds = [planner.pose(seed) for seed in REACH_SEEDS] + [stowed]  # the 2020 branches carried over, then the nearest
    for seed in seeds:
        try:
            q_goal = planner.ik.solve(ToolTarget(target), seed)
            waypoints = planner.motion.plan(stowed, q_goal, seed=0).waypoints
            legs = [time_path(joint_path([a, b]), dt, planner.limits, planner.dynamics)
                    for a, b in zip(waypoints[:-1], waypoints[1:])]
            reference = concatenate([dwell(stowed, 0.3, dt), *legs])
            planner.collisions.check_path(reference.q, 0.0, every=10)
            return reference
        except BravoSimError as exc:
            last = exc
    raise last


class Expert:
    """The scripted expert for one task (call it with each time step).

    Args:
        task: One of :data:`bravo_sim.tasks.suite.TASKS`.
        control_timestep: The environment's action period [s] (None: the task's default,
            :data:`bravo_sim.tasks.suite.CONTROL_TIMESTEPS`).
        model: The controller's model of the arm (``nominal``; ``dry``, a land-arm
            controller, with ``observer=False`` is a weaker baseline).
        observer: Add the disturbance observer (False: plain inverse dynamics).
        arm: The arm it drives (``bravo_sim.ARMS``): its planner and controller model.
    """

    action_mode = "torque"
    """The action mode its actions are in (``task_kwargs={"action_mode": Expert.action_mode}``)."""

    def __init__(self, task: str, control_timestep: float | None = None, model: str = "nominal",
                 observer: bool = True, arm: str = DEFAULT_ARM):
        if task not in suite.TASKS:
            raise suite.UnknownTaskError(f"unknown task {task!r}; valid: {', '.join(suite.TASKS)}")
        self.task, self.arm = task, arm
        self.dt = suite.CONTROL_TIMESTEPS[task] if control_timestep is None else control_timestep
        model = controller_model(model, arm=arm)
        index = bravo_sim.ArmIndex.of(model)
        self.limits = model.actuator_ctrlrange[index.actuators, 1].copy()
        self.controller: Controller = make_controller("robust" if observer else "idc", model, self.dt, self.limits)
        self._q, self._qd, self._torque = np.zeros(6), np.zeros(6), np.zeros(6)
        self._speed_limits = np.array([hi for _, hi in ServoLimits.for_arm(arm).velocity[:6]])  # the observation's scale
        self._step = self.controller.fast_step(self._q, self._qd, self._torque)
        self._rows = np.zeros((1, 6))
        self._jaw = np.zeros(1)
        self._k = 0

    def _begin(self, observation) -> None:
        every = int(round(self.dt / scene.TIMESTEP))
        tcp = observation["tcp_position"]
        if self.task == "fish_pickup":
            fish = suite_geometry.fish_from(tcp + observation["to_fish"], observation["fish_orientation"])
            plan = _plan("fish_pickup", fish=fish, arm=self.arm)
            reference, jaw = plan.trajectory, plan.jaw_command_at(plan.trajectory.times)
        elif self.task == "tank_cleaning":
            radius = float(np.linalg.norm(observation["to_circle_start"] - observation["to_circle_centre"]))
            patch = suite_geometry.patch_from(tcp + observation["to_circle_centre"], radius)
            reference = cleaning_reference(scene.TIMESTEP, patch, self.arm)
            jaw = np.zeros(len(reference.q))
        else:
            target = observation["tcp_position"] + observation["to_target"]
            reference = reach_reference(target, scene.TIMESTEP, self.arm)
            jaw = np.zeros(len(reference.q))
        q, qd, qdd = reference.q[::every], reference.qd[::every], reference.qdd[::every]
        self._rows = self.controller.feedforward(q, qd, qdd)
        self._jaw = jaw[::every]
        self.controller.reset()
        self._k = 0

    def __call__(self, time_step) -> np.ndarray:
        observation = time_step.observation
        if time_step.first():
            self._begin(observation)
        k = min(self._k, len(self._rows) - 1)
        self._q[:] = observation["joint_angles"]
        np.multiply(observation["joint_velocities"], self._speed_limits, self._qd)
        opening = float(observation["jaw_opening"][0])
        self.controller.set_jaw(np.array([opening, opening]))
        self._step(self._rows[k])
        self._k += 1
        jaw = 2.0 * (self._jaw[k] - JAW_RANGE[0]) / (JAW_RANGE[1] - JAW_RANGE[0]) - 1.0
        return np.concatenate([np.clip(self._torque / self.limits, -1.0, 1.0), [jaw]])


def random_policy(env, seed: int = 0) -> Policy:
    """Uniform actions in the action spec."""
    spec, state = env.action_spec(), np.random.RandomState(seed)
    return lambda time_step: state.uniform(spec.minimum, spec.maximum)


def zero_policy(env) -> Policy:
    """The zero action (no joint torque; jaws half open with normalized actions)."""
    zeros = np.zeros(env.action_spec().shape)
    return lambda time_step: zeros


def make_policy(name: str, task: str, env, seed: int = 0) -> Policy:
    """``expert``, ``random`` or ``zero`` for ``task``'s environment ``env``."""
    if name == "expert":
        return Expert(task, env.control_timestep(), arm=env.task.arm)
    if name == "random":
        return random_policy(env, seed)
    if name == "zero":
        return zero_policy(env)
    raise bravo_sim.InvalidArgumentError(f"unknown policy {name!r}; valid: expert, random, zero")


def _geometry(task) -> list[float] | None:
    fish, patch = getattr(task, "fish", None), getattr(task, "patch", None)
    if fish is not None:
        return [fish.x, fish.y, fish.yaw]
    return None if patch is None else [patch.angle, patch.height, patch.radius]


def run_episodes(task: str, policy: str, episodes: int = 10, seed: int = 0, task_kwargs: dict | None = None,
                 on_step: Callable[[object, object], None] | None = None,
                 on_episode: Callable[[int, float, bool, int], None] | None = None) -> dict:
    """Run ``episodes`` episodes of ``policy`` on ``task``, episode i seeded ``seed + i``.

    ``on_step(env, time_step)`` is called at every step, ``on_episode(i, return, success,
    steps)`` as each episode ends (progress for the caller). The expert runs in its
    :attr:`Expert.action_mode`, ``random`` and ``zero`` in ``task_kwargs``' (default the suite's).

    Returns:
        JSON-ready: task, policy, action_mode, episodes, seed, success_rate, mean_return,
        returns (the plain sums of the rewards: episodes run to the time limit), successes, steps, geometry (per episode: the fish's [x m, y m, yaw rad] or the patch's
        [angle rad, height m, radius m], None for reach), and the stepping rate with the policy
        acting (its planning included) [steps/s].
    """
    import time

    returns, successes, steps, geometry = [], [], [], []
    elapsed = 0.0
    expert = None
    task_kwargs = dict(task_kwargs or {})
    if policy == "expert":
        task_kwargs["action_mode"] = Expert.action_mode
    for i in range(episodes):
        env = suite.load("bravo", task, task_kwargs={**task_kwargs, "random": seed + i})
        if policy == "expert":
            expert = expert or Expert(task, env.control_timestep(), arm=env.task.arm)
            act = expert
        else:
            act = make_policy(policy, task, env, seed + i)
        time_step = env.reset()
        total, n = 0.0, 0
        started = time.perf_counter()
        if on_step is not None:
            on_step(env, time_step)
        while not time_step.last():
            time_step = env.step(act(time_step))
            total += time_step.reward
            n += 1
            if on_step is not None:
                on_step(env, time_step)
        elapsed += time.perf_counter() - started
        success = bool(env.task.success)
        returns.append(total)
        successes.append(success)
        steps.append(n)
        geometry.append(_geometry(env.task))
        if on_episode is not None:
            on_episode(i, returns[-1], success, n)
    return {
        "task": task,
        "policy": policy,
        "action_mode": env.task.action_mode if episodes else task_kwargs.get("action_mode", suite.DEFAULT_ACTION_MODE),
        "episodes": episodes,
        "seed": seed,
        "success_rate": float(np.mean(successes)) if episodes else 0.0,
        "mean_return": float(np.mean(returns)) if episodes else 0.0,
        "returns": [float(r) for r in returns],
        "successes": successes,
        "steps": steps,
        "geometry": geometry,
        "steps_per_second": sum(steps) / elapsed if elapsed > 0 else None,
    }
