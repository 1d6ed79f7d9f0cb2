"""PPO baselines on the suite's tasks: Stable-Baselines3's defaults with VecNormalize, several seeds.

    OMP_NUM_THREADS=1 nice -n 5 python -m benchmarks.train_baselines train --task reach --seeds 0 1 --steps 500000
    python -m benchmarks.train_baselines report          # docs/baselines_*.png and the README table

``train`` runs each seed in turn (run one process per core for parallel seeds), evaluating the
policy every ``--eval-every`` env steps on ``--eval-episodes`` episodes (deterministic actions,
seeds 10000.. so never a training episode's, observations normalized with the training
statistics frozen), and appends one row per evaluation to ``docs/baselines.csv``: task, action
mode, seed, env steps, wall and CPU time since the run began [s], success rate, mean plain
return, median final distance [m]. ``report`` draws the learning curves (success rate and return
against env steps, one line per seed) into ``docs/<csv name>_<task>.png`` and prints the
markdown table of each run's last evaluation. Needs the ``rl`` extra (``pip install torch`` from the CPU
index first, then ``pip install -e .[rl]``).
"""

from __future__ import annotations

import argparse
import csv
import os
import pathlib
import time

import numpy as np

DOCS = pathlib.Path(__file__).resolve().parent.parent / "docs"
CSV = DOCS / "baselines.csv"
FIELDS = ("task", "action_mode", "control_timestep_s", "seed", "env_steps", "wall_s", "cpu_s", "success_rate", "mean_return", "median_distance_m")
EVAL_SEED = 10000
"""Evaluation episodes are seeded from here: the training episodes' seeds come from SB3's seed."""


def _make(task: str, mode: str | None, control_timestep: float | None = None):
    import gymnasium

    import bravo_sim.tasks.gym  # noqa: F401 (registers the ids)

    kwargs = {} if mode is None else {"task_kwargs": {"action_mode": mode}}
    if control_timestep is not None:
        kwargs["environment_kwargs"] = {"control_timestep": control_timestep}
    return gymnasium.make(bravo_sim.tasks.gym.ENV_IDS[task], **kwargs)


def evaluate(model, normalizer, env, episodes: int) -> tuple[float, float, float]:
    """(success rate, mean plain return, median final distance [m]) of deterministic episodes."""
    successes, returns, distances = [], [], []
    for k in range(episodes):
        obs, info = env.reset(seed=EVAL_SEED + k)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(normalizer.normalize_obs(obs), deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            done = terminated or truncated
        successes.append(info["is_success"])
        returns.append(total)
        distances.append(info["distance"])
    return float(np.mean(successes)), float(np.mean(returns)), float(np.median(distances))


def train(task: str, mode: str | None, seed: int, steps: int, eval_every: int, eval_episodes: int,
          out: pathlib.Path = CSV, control_timestep: float | None = None) -> None:
    """One PPO run, its evaluations appended to ``out`` (CSV) as they come."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    torch.set_num_threads(1)
    venv = VecNormalize(DummyVecEnv([lambda: Monitor(_make(task, mode, control_timestep))]))
    model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0)
    eval_env = _make(task, mode, control_timestep)
    action_mode, period = eval_env.unwrapped.env.task.action_mode, eval_env.unwrapped.env.control_timestep()
    wall, cpu = time.perf_counter(), time.process_time()
    done = 0
    while done < steps:
        chunk = min(eval_every, steps - done)
        model.learn(chunk, reset_num_timesteps=False)
        done += chunk
        success, ret, distance = evaluate(model, venv, eval_env, eval_episodes)
        row = dict(zip(FIELDS, (task, action_mode, period, seed, model.num_timesteps, round(time.perf_counter() - wall, 1),
                                round(time.process_time() - cpu, 1), success, round(ret, 2), round(distance, 4))))
        print(row, flush=True)
        new = not out.exists()
        with out.open("a", newline="") as f:
            writer = csv.DictWriter(f, FIELDS)
            if new:
                writer.writeheader()
            writer.writerow(row)


def _rows(path: pathlib.Path) -> list[dict]:
    with path.open() as f:
        return list(csv.DictReader(f))


def _first(run: list[dict], rate: float) -> str:
    """When an evaluation of ``run`` first reached success ``rate``: env steps and wall time."""
    for row in run:
        if float(row["success_rate"]) >= rate:
            return f"{int(row['env_steps']):,} steps, {float(row['wall_s']) / 60:.0f} min"
    return "not yet"


def report(path: pathlib.Path = CSV) -> str:
    """The learning curves' PNGs and the markdown table of each run's last evaluation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = _rows(path)
    runs: dict[tuple[str, str, str], list[dict]] = {}
    for row in rows:  # a control_timestep_s column (the mode trials') tells the runs apart by it too
        mode = row["action_mode"] + (f" @ {1000 * float(row['control_timestep_s']):g} ms" if "control_timestep_s" in row else "")
        runs.setdefault((row["task"], mode, row["seed"]), []).append(row)
    for rows_of_run in runs.values():
        rows_of_run.sort(key=lambda r: int(r["env_steps"]))
    for task in sorted({key[0] for key in runs}):
        fig, (left, right, far) = plt.subplots(1, 3, figsize=(14, 3.8))
        for (t, mode, seed), run in sorted(runs.items()):
            if t != task:
                continue
            x = [int(r["env_steps"]) / 1000 for r in run]
            label = f"{mode}, seed {seed}"
            left.plot(x, [100 * float(r["success_rate"]) for r in run], marker=".", label=label)
            right.plot(x, [float(r["mean_return"]) for r in run], marker=".", label=label)
            far.plot(x, [1000 * float(r["median_distance_m"]) for r in run], marker=".", label=label)
        left.set(xlabel="env steps [thousands]", ylabel="success [%] (deterministic)", ylim=(-5, 105), title=f"{task}: success")
        right.set(xlabel="env steps [thousands]", ylabel="plain return", title=f"{task}: return")
        far.set(xlabel="env steps [thousands]", ylabel="median final distance [mm]", yscale="log", title=f"{task}: where episodes end")
        left.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(DOCS / f"{path.stem}_{task}.png", dpi=90)
        plt.close(fig)
    lines = ["| task | action mode | seed | env steps | wall (CPU) time | success | mean return | median final distance | first >= 80 % |",
             "|---|---|---|---:|---:|---:|---:|---:|---|"]
    for (task, mode, seed), run in sorted(runs.items()):
        best = max(run, key=lambda r: float(r["success_rate"]))
        last = run[-1]
        lines.append(f"| {task} | {mode} | {seed} | {int(last['env_steps']):,} | {float(last['wall_s']) / 60:.0f} ({float(last['cpu_s']) / 60:.0f}) min | "
                     f"{float(last['success_rate']):.0%}"
                     + (f" (best {float(best['success_rate']):.0%} at {int(best['env_steps']):,})" if float(best["success_rate"]) > float(last["success_rate"]) else "")
                     + " | "
                     f"{float(last['mean_return']):.0f} | {1000 * float(last['median_distance_m']):.0f} mm | {_first(run, 0.8)} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("train")
    run.add_argument("--task", default="reach", choices=("reach", "fish_pickup", "tank_cleaning"))
    run.add_argument("--action-mode", default=None, help="default: the suite's")
    run.add_argument("--seeds", type=int, nargs="+", default=[0])
    run.add_argument("--steps", type=int, default=500_000)
    run.add_argument("--eval-every", type=int, default=50_000)
    run.add_argument("--eval-episodes", type=int, default=10)
    run.add_argument("--csv", type=pathlib.Path, default=CSV)
    run.add_argument("--control-timestep", type=float, default=None, help="[s] default: the suite's")
    shown = sub.add_parser("report")
    shown.add_argument("--csv", type=pathlib.Path, default=CSV)
    args = parser.parse_args()
    if args.command == "report":
        print(report(args.csv))
        return
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    for seed in args.seeds:
        train(args.task, args.action_mode, seed, args.steps, args.eval_every, args.eval_episodes, args.csv, args.control_timestep)


if __name__ == "__main__":
    main()
