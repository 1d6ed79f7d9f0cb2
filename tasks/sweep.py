"""Headless batch simulation: run a grid of :class:`bravo_sim.tasks.sweep_grid.RunSpec` on a local
process pool or on Ray, resumable and crash-safe.

* Plans depend only on the scenario and its planning model, so each distinct plan is made
  once, in this process, and shipped to the workers (pool initializer, or ``ray.put``).
* Every finished run is one JSON file ``runs/<run id>.json``, written by this process as
  the result arrives (temporary file, fsync, atomic rename): Ctrl-C, SIGTERM or kill -9 at
  any moment loses only runs still in flight, and leaves no half-written record. A re-run
  into the same directory skips the runs it finds there.
* ``sweep.json`` records the bravo-sim version, the model files' hashes and the grid; a
  directory made by another grid or model is refused (or, with ``force``, reused for the
  runs whose ids and model still match).
* Runs are deterministic given their parameters and seed, so the backend and the worker
  count change nothing but the wall time.
"""

from __future__ import annotations

import functools
import hashlib
import json
import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from bravo_sim.errors import BravoSimError, DivergenceError, OutputPathError
from bravo_sim.outputs import check_output_directory, write_text_atomically
from bravo_sim.tasks.sweep_grid import RunSpec

MANIFEST = "sweep.json"
RUNS = "runs"
LOGS = "logs"
BACKENDS = ("local", "ray")


class SweepDirectoryError(OutputPathError):
    """The output directory belongs to another sweep (grid or model)."""


def usable_cores() -> int:
    """Cores this process may run on (its affinity mask), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class SweepOptions:
    """How to run a sweep.

    Attributes:
        out: Output directory.
        backend: ``local`` (process pool) or ``ray``.
        workers: Parallel runs (local: processes; ray: a new local instance's CPUs, or the
            runs in flight on a running cluster). None: the usable cores (ray: a new
            instance's; every CPU of a running cluster).
        address: Ray cluster address (``ray``): ``auto``, ``local``, ``HOST:PORT`` or
            ``ray://HOST:PORT``; None: Ray's own resolution (see
            :mod:`bravo_sim.tasks.sweep_ray`).
        logs: Write each run's MCAP log to ``out/logs/<run id>.mcap``.
        force: Reuse a directory made by another grid or model.
    """

    out: Path
    backend: str = "local"
    workers: int | None = 1
    address: str | None = None
    logs: bool = False
    force: bool = False


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("bravo-sim")
    except PackageNotFoundError:
        return "source"


def model_hashes() -> dict[str, str]:
    """SHA-256 of each model file the runs load."""
    from bravo_sim.model import MODEL_FILES, model_path

    return {
        files[drag][scene]: hashlib.sha256(model_path(scene, drag, arm).read_bytes()).hexdigest()
        for arm, files in MODEL_FILES.items()
        for drag in files
        for scene in files[drag]
    }


def manifest(grid: dict, specs: list[RunSpec]) -> dict:
    """What identifies a sweep directory."""
    return {"bravo_sim_version": _version(), "models": model_hashes(), "grid": grid, "runs": [s.run_id for s in specs]}


def prepare(out: Path, record: dict, force: bool) -> dict[str, dict]:
    """Make or check the sweep directory; returns the completed runs' records by id.

    Raises:
        OutputPathError: The directory cannot be written.
        SweepDirectoryError: It holds another grid's or model's sweep and ``force`` is off.
    """
    out = check_output_directory(out, "sweep")
    runs = out / RUNS
    path = out / MANIFEST
    if path.exists():
        try:
            previous = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            previous = {}
        same_model = previous.get("models") == record["models"]
        same_grid = previous.get("grid") == record["grid"]
        if not (same_model and same_grid):
            what = "a different grid" if same_model else "different model files"
            if not force:
                raise SweepDirectoryError(
                    f"{out} holds a sweep made by {what}; choose another --out, or --force to reuse it "
                    "(runs of changed models are discarded)"
                )
            if not same_model:
                for old in runs.glob("*.json"):
                    old.unlink()
    runs.mkdir(exist_ok=True)  # only now: a refused directory is left as it was
    for stale in runs.glob(".*.partial"):  # left by a kill -9 mid-write
        stale.unlink()
    write_text_atomically(path, json.dumps(record, indent=1, sort_keys=True))
    completed = {}
    wanted = set(record["runs"])
    for file in runs.glob("*.json"):
        if file.stem not in wanted:
            continue
        try:
            completed[file.stem] = json.loads(file.read_text())
        except (OSError, json.JSONDecodeError):
            file.unlink()  # cannot happen with atomic writes; be safe anyway
    return completed


def make_plans(specs: Iterable[RunSpec]) -> dict:
    """One plan per distinct (scenario, water, arm): what every run sharing it follows. A plan
    that cannot be made (a target out of an arm's reach) is kept as its error, which each of
    its runs then records."""
    from bravo_sim.tasks.scenarios import Planner

    plans = {}
    for spec in specs:
        if spec.plan_key not in plans:
            scenario, water, fish, patch, arm = spec.plan_key
            try:
                plans[spec.plan_key] = Planner(water=water, arm=arm).plan(scenario, **_geometry(fish, patch))
            except BravoSimError as exc:
                plans[spec.plan_key] = exc
    return plans


def _geometry(fish, patch) -> dict:
    """A spec's fish and patch as the planner takes them (a patch radius 0: the largest)."""
    from bravo_sim.tasks.geometry import FishPose, WallPatch

    out = {}
    if fish is not None:
        out["fish"] = FishPose(*fish)
    if patch is not None:
        out["patch"] = WallPatch(patch[0], patch[1], patch[2] or None)
    return out


def run_one(spec: RunSpec, plan, log_dir: str | None) -> dict:
    """Run one spec; never raises for what the run itself does (its status says it).

    Returns:
        The record: run id, parameters, whether its fish or patch was drawn at random,
        status (ok/failed/diverged/error), error, every metric of ``bravo-sim run --json``
        (its ``fish`` and ``patch``: where they were), wall and CPU time [s], log path.
    """
    import bravo_sim
    from bravo_sim.tasks.runner import RunConfig, run

    began, cpu = time.perf_counter(), time.process_time()
    record = {"run_id": spec.run_id, **spec.parameters(), "random_geometry": spec.random_geometry}
    metrics: dict = {}
    try:
        if isinstance(plan, BaseException):
            raise plan  # planning failed for this (scenario, water, arm)
        current = bravo_sim.current_velocity(spec.current, spec.current_direction) if spec.water else (0.0, 0.0, 0.0)
        config = RunConfig(
            water=spec.water,
            current=tuple(float(v) for v in current),
            controller=spec.controller,
            controller_model=spec.controller_model,
            **({"drag_factor": spec.drag_factor} if spec.drag_factor is not None else {}),
            joint_limits=plan.settings.joint_limits,
            contacts=plan.settings.contacts,
            seed=spec.seed,
            turbulence=spec.turbulence,
            turbulence_time=spec.turbulence_time,
            encoder_noise=spec.encoder_noise,
            encoder_resolution=spec.encoder_resolution,
            drag_model=spec.drag_model,
            arm=spec.arm,
        )
        log = os.path.join(log_dir, f"{spec.run_id}.mcap") if log_dir else None
        if log and os.path.exists(log):
            os.unlink(log)  # a previous attempt of this very run, cut before it was recorded
        metrics = run(plan, config, log, metadata={"run_id": spec.run_id, "config": json.dumps(spec.parameters())}).metrics
        status, error = metrics["status"], metrics.get("error")
    except DivergenceError as exc:
        metrics = exc.result.metrics if getattr(exc, "result", None) else {}
        status, error = "diverged", str(exc)
    except BravoSimError as exc:
        status, error = "error", str(exc)
    except Exception as exc:  # a sweep records a crashing run and goes on
        status, error = "error", f"{type(exc).__name__}: {exc}"
    record.update({k: v for k, v in metrics.items() if k not in ("scenario", "controller", "controller_model", "water", "seed", "turbulence", "drag_model")})
    record.update(status=status, error=error, wall_time_s=time.perf_counter() - began, cpu_time_s=time.process_time() - cpu)
    record.setdefault("log", None)
    return record


# Worker side of the local pool: the plans arrive once, through the initializer.
_PLANS: dict = {}


def _init_worker(plans: dict) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides; it terminates the pool
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:  # die with the parent, even after its kill -9 (Linux)
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    _PLANS.update(plans)


def _pool_task(task: tuple[RunSpec, str | None]) -> dict:
    spec, log_dir = task
    return run_one(spec, _PLANS[spec.plan_key], log_dir)


def _local(specs, plans, log_dir, on_done: Callable[[dict], None], options: SweepOptions) -> None:
    # fork: no re-import per worker (1-2 s each, which would be most of a small sweep's
    # overhead); this process has started no threads by now. The initializer resets the
    # signal handlers it inherits. Elsewhere, spawn.
    method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    context = multiprocessing.get_context(method)
    pool = context.Pool(options.workers or usable_cores(), initializer=_init_worker, initargs=(plans,), maxtasksperchild=None)
    try:
        for record in pool.imap_unordered(_pool_task, [(s, log_dir) for s in specs], chunksize=1):
            on_done(record)
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()


@dataclass
class SweepOutcome:
    """What a sweep did.

    Attributes:
        records: Every completed run's record (earlier ones included), in grid order.
        ran: How many runs this invocation simulated.
        skipped: How many it found done already.
        wall_time_s: This invocation's wall time [s].
    """

    records: list[dict]
    ran: int
    skipped: int
    wall_time_s: float

    @property
    def exit_code(self) -> int:
        """0 all ok, 1 some missed criteria, 3 some diverged or errored."""
        statuses = {r["status"] for r in self.records}
        if statuses & {"diverged", "error"}:
            return 3
        return 1 if statuses - {"ok"} else 0


def run_sweep(
    grid: dict,
    specs: list[RunSpec],
    options: SweepOptions,
    progress: Callable[[dict, int, int], None] | None = None,
    announce: Callable[[str], None] | None = None,
) -> SweepOutcome:
    """Run every spec not yet done in ``options.out``; write the records as they finish.

    The backend is checked first (Ray: the cluster answers), then the directory: bad input
    of either kind writes nothing.

    Args:
        grid: The grid as given (recorded in ``sweep.json``).
        specs: Its runs (:func:`bravo_sim.tasks.sweep_grid.expand`).
        options: Backend, workers, output.
        progress: Called with (record, done, total) after each run.
        announce: Called once both are accepted, before any run, with where the runs go
            (e.g. ``local, 2 workers``).

    Raises:
        RayUnavailableError, RayAddressError: Before anything is written.
        OutputPathError, SweepDirectoryError: Before anything runs.
        Interrupted: On SIGINT/SIGTERM, after every finished run is on disk.
    """
    if options.backend not in BACKENDS:
        from bravo_sim.errors import UnknownNameError

        raise UnknownNameError("backend", options.backend, BACKENDS)
    began = time.perf_counter()
    if options.backend == "ray":
        from bravo_sim.tasks.sweep_ray import connect

        session = connect(options.address, options.workers, usable_cores())
        where, backend = session.description, functools.partial(session.run, run_one)
    else:
        session, where = None, f"local, {options.workers or usable_cores()} workers"
        backend = functools.partial(_local, options=options)

    def start() -> None:
        if announce is not None:
            announce(where)

    try:
        return _sweep(grid, specs, options, backend, began, progress, start)
    finally:
        if session is not None:
            session.close()


def _sweep(grid, specs, options: SweepOptions, backend: Callable, began: float, progress, start: Callable[[], None]) -> SweepOutcome:
    """:func:`run_sweep` once its backend is ready: ``start`` is called once the directory is."""
    out = Path(options.out)
    done = prepare(out, manifest(grid, specs), options.force)
    todo = [s for s in specs if s.run_id not in done]
    log_dir = None
    if options.logs:
        log_dir = str(check_output_directory(out / LOGS, "logs"))
    runs_dir = out / RUNS
    count = {"n": len(done)}

    def on_done(record: dict) -> None:
        write_text_atomically(runs_dir / f"{record['run_id']}.json", json.dumps(record, sort_keys=True, allow_nan=False))
        done[record["run_id"]] = record
        count["n"] += 1
        if progress is not None:
            progress(record, count["n"], len(specs))

    start()
    if todo:
        backend(todo, make_plans(todo), log_dir=log_dir, on_done=on_done)
    records = [done[s.run_id] for s in specs if s.run_id in done]
    return SweepOutcome(records, ran=len(todo), skipped=len(specs) - len(todo), wall_time_s=time.perf_counter() - began)


def progress_printer(stream=None) -> tuple[Callable[[dict, int, int], None], Callable[[], None]]:
    """A progress callback and its closer: a tqdm bar with ETA and failure count on a
    terminal, one plain line per run otherwise."""
    stream = stream or sys.stdout
    failures = {"n": 0}
    began = time.perf_counter()
    if stream.isatty():
        from tqdm import tqdm

        bar = {"bar": None}

        def update(record, done, total):
            if bar["bar"] is None:
                bar["bar"] = tqdm(total=total, initial=done - 1, unit="run", file=stream, dynamic_ncols=True)
            failures["n"] += record["status"] != "ok"
            bar["bar"].set_postfix(failed=failures["n"], refresh=False)
            bar["bar"].update(1)

        def close():
            if bar["bar"] is not None:
                bar["bar"].close()

        return update, close

    first = {"done": None}

    def line(record, done, total):
        if first["done"] is None:
            first["done"] = done - 1
        failures["n"] += record["status"] != "ok"
        elapsed = time.perf_counter() - began
        rate = (done - first["done"]) / elapsed if elapsed > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else float("nan")
        print(f"[{done}/{total}] {record['status']:<8} {record['run_id']} {record['scenario']} {record['controller_model']}/"
              f"{record['controller']} {record['current']:g} m/s seed {record['seed']}  failed {failures['n']}  eta {eta:.0f} s",
              file=stream, flush=True)

    return line, lambda: None
