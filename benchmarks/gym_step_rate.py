"""Env steps per second of the Gymnasium environments, beside bare ``mj_step`` of the same model.

    python -m benchmarks.gym_step_rate [--steps 3000] [--modes torque joint_position]

Per action mode, side by side in this process: the bare physics of one control step (reach's
20 ms: 10 ``mj_step`` of the tank scene), the dm_control task's step, ``gymnasium.make("bravo_sim/Reach-v0")``'s
step (1 env), and ``gymnasium.make_vec(..., num_envs=2, vectorization_mode="async")``: 2 envs in
subprocesses (env steps counted per env: a vector step is 2). Wall and CPU time; the vector's CPU
time is this process's only (the workers' is not counted), so its wall rate is the one to read.
Random actions, episodes reset as they end.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np


def _rate(step, n: int) -> tuple[float, float]:
    """(steps/s wall, steps/s CPU) of ``n`` calls of ``step``."""
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(n):
        step()
    return n / (time.perf_counter() - wall), n / max(time.process_time() - cpu, 1e-9)


def measure(mode: str, steps: int) -> dict[str, tuple[float, float]]:
    """The four rates for ``mode`` [steps/s] (wall, CPU)."""
    import gymnasium

    import bravo_sim.tasks.gym  # noqa: F401 (registers the ids)
    from bravo_sim.tasks import suite

    kwargs = {"action_mode": mode}
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, 7)).astype(np.float32)
    dm = suite.load("reach", task_kwargs={**kwargs, "random": 0})
    dm.reset()
    model, data = dm.physics.model.ptr, dm.physics.data.ptr
    nstep = int(round(dm.control_timestep() / model.opt.timestep))
    out = {f"bare mj_step x{nstep}": _rate(lambda: mujoco.mj_step(model, data, nstep), steps)}
    dm.reset()
    k = iter(range(10**9))

    def dm_step():
        if dm.step(actions[next(k) % steps]).last():
            dm.reset()

    out["dm_control task"] = _rate(dm_step, steps)
    env = gymnasium.make("bravo_sim/Reach-v0", task_kwargs=kwargs)
    env.reset(seed=0)

    def gym_step():
        _, _, terminated, truncated, _ = env.step(actions[next(k) % steps])
        if terminated or truncated:
            env.reset()

    out["gymnasium, 1 env"] = _rate(gym_step, steps)
    envs = gymnasium.make_vec("bravo_sim/Reach-v0", num_envs=2, vectorization_mode="async", task_kwargs=kwargs)
    envs.reset(seed=0)
    pair = np.stack([actions[0], actions[1]])
    wall, cpu = _rate(lambda: envs.step(pair), steps // 2)  # autoreset: the vector resets its own envs
    out["gymnasium.vector async, 2 envs"] = (2 * wall, 2 * cpu)
    envs.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--modes", nargs="+", default=["torque", "joint_position"])
    args = parser.parse_args()
    print("| action mode | what | env steps/s (wall) | (CPU of this process) | of bare mj_step (wall) |")
    print("|---|---|---:|---:|---:|")
    for mode in args.modes:
        rates = measure(mode, args.steps)
        bare = next(iter(rates.values()))[0]
        for what, (wall, cpu) in rates.items():
            print(f"| {mode} | {what} | {wall:.0f} | {cpu:.0f} | {wall / bare:.2f} |", flush=True)


if __name__ == "__main__":
    main()
