"""The dm_control task API: a policy loop on a bravo task, the scripted expert and a random
policy side by side, with the observations and the success flag.

    python examples/suite_policy_loop.py [--task reach] [--seed 0]
"""

import argparse

import numpy as np

from bravo_sim.tasks import suite
from bravo_sim.tasks.suite.expert import Expert


def episode(task: str, seed: int, make_policy) -> tuple[float, bool]:
    """One episode of ``task`` seeded ``seed``; returns (return, success)."""
    # The expert's actions are torques: both policies act in the torque mode (the suite's default
    # is torque_residual, see bravo_sim.tasks.suite.actuation).
    env = suite.load("bravo", task, task_kwargs={"random": seed, "action_mode": Expert.action_mode})
    act = make_policy(task, env)
    time_step = env.reset()
    total = 0.0
    while not time_step.last():
        time_step = env.step(act(time_step))  # 7 actions in [-1, 1]: six joint torques, the jaw opening
        total += time_step.reward
    return total, bool(env.task.success)


def random_policy(task, env):
    spec, rng = env.action_spec(), np.random.default_rng(0)
    return lambda time_step: rng.uniform(spec.minimum, spec.maximum)


def expert_policy(task, env):
    # Reads the target, fish or wall patch from the first observation and plans it.
    return Expert(task, env.control_timestep(), arm=env.task.arm)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="reach", choices=suite.TASKS)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    env = suite.load("bravo", args.task, task_kwargs={"random": args.seed})
    first = env.reset()
    print("observations:", {name: np.shape(value) for name, value in first.observation.items()})
    print("actions:", env.action_spec().shape, "every", env.control_timestep(), "s")
    results = {name: episode(args.task, args.seed, policy) for name, policy in (("expert", expert_policy), ("random", random_policy))}
    for name, (ret, success) in results.items():
        print(f"{name:>6}: return {ret:7.1f}, success {success}")
    return 0 if results["expert"][1] and results["expert"][0] > results["random"][0] else 1


if __name__ == "__main__":
    raise SystemExit(main())
