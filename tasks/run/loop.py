"""The closed loop: the controller and ``mj_step`` in turn, ticking every few steps.

Every driver of the arm in a simulated tank steps through this one loop: a run
(:mod:`bravo_sim.tasks.run.runner`), the water demo and the benchmarks' recording of a run's
controls. Each step the controller computes the arm's torques from its feedforward row and
``mj_step`` advances the plant. Each tick (every ``every`` steps, and once more at the end)
the turbulent current, a current field's local forcing and the jaw command take their next values, the tick is recorded and
the caller's hook is called; after each tick's steps MuJoCo's bad-state warnings and the
commanded torque are read, and a blow-up stops the loop.

The loop touches only preallocated arrays: the rows, currents and jaw commands are made
before it starts, the controller writes into its own buffers, and recording copies a few
arrays each tick. SIGINT and SIGTERM stop it between steps (the caller reconstructs and logs
what was simulated); :func:`reference_loop` is the same loop written plainly, step by step,
which the tests hold this one to bit for bit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from bravo_sim.runtime.mujoco_warnings import BAD_STATE_WARNINGS

LOG_EVERY = 10
"""Record every 10th step: 50 Hz at the 2 ms step, twenty samples per period of the outer
loop's 2.4 Hz bandwidth; metrics are taken at these ticks, and a turbulent current changes
at them (zero-order hold; 100 samples per default correlation time)."""

Hook = Callable[[mujoco.MjData, int], None]
"""Called with the plant's data and the tick number, after the tick is recorded."""


@dataclass(frozen=True)
class Ticks:
    """What changes at the ticks, and what watches them.

    Attributes:
        every: Steps per tick.
        jaw: The jaw actuator's command at each tick (None: the jaws are left alone).
        jaw_actuator: The jaw actuator's index in ``data.ctrl``.
        set_jaw: Tells the controller the jaws' positions before it computes (None: it
            does not need them).
        jaw_view: The jaws' qpos, passed to ``set_jaw``.
        wind: The current [m/s] at each tick, ``ticks + 1`` rows (None: steady).
        field: A current field's forcing, ``field(tick)`` at every tick and at the end
            (:meth:`bravo_sim.FieldForcing.update`: the wind and each link's local flow), or
            None (a uniform current: ``wind`` alone).
        record: Records a tick: ``record(data, commanded)`` (None: nothing is recorded).
        on_tick: The caller's hook (None: none).
    """

    every: int
    jaw: Sequence[float] | None = None
    jaw_actuator: int = 0
    set_jaw: Callable[[np.ndarray], None] | None = None
    jaw_view: np.ndarray | None = None
    wind: Sequence[np.ndarray] | None = None
    field: Callable[[int], None] | None = None
    record: Callable[[mujoco.MjData, np.ndarray], None] | None = None
    on_tick: Hook | None = None


@dataclass(frozen=True)
class LoopEnd:
    """How the loop ended.

    Attributes:
        steps: Steps simulated (the plant's time is ``steps * timestep`` past the start).
        bad_state: Names of MuJoCo's bad-state warnings raised, then ``"commanded torque"`` if
            the controller's last torque is not finite (empty: none).
        interrupted: The SIGINT/SIGTERM that stopped it, or None.
        wall_s: Wall time of the loop [s].
        cpu_s: CPU time of this process in the loop [s].
    """

    steps: int
    bad_state: tuple[str, ...]
    interrupted: KeyboardInterrupt | None
    wall_s: float
    cpu_s: float

    @property
    def complete(self) -> bool:
        """Whether every step was simulated (not stopped by a blow-up or a signal)."""
        return not self.bad_state and self.interrupted is None


def bad_state_warnings(data: mujoco.MjData) -> list[tuple[object, str]]:
    """MuJoCo's bad-state warning counters of ``data`` (live views) with their names."""
    return [(data.warning[int(w)], name) for w, name in BAD_STATE_WARNINGS.items()]


class ClosedLoop:
    """The controller and the plant in turn for a given number of steps.

    Args:
        plant: The simulated model.
        data: Its data, at the start state.
        control: Computes the arm's torques into ``data.ctrl`` from one feedforward row (the
            controller's fast step, bound to the data's views).
        rows: Feedforward rows, one per step and one for the end: ``steps + 1``.
        commanded: The controller's commanded torque buffer (read for divergence).
        ticks: What happens at the ticks.
    """

    def __init__(self, plant: mujoco.MjModel, data: mujoco.MjData, control: Callable[[np.ndarray], None],
                 rows: Sequence[np.ndarray], commanded: np.ndarray, ticks: Ticks):
        self.plant, self.data, self.control = plant, data, control
        self.rows = rows if isinstance(rows, list) else list(rows)  # row views made once: the loop allocates nothing
        self.commanded, self.ticks = commanded, ticks
        self.bad_state = bad_state_warnings(data)

    def run(self) -> LoopEnd:
        """Step to the end, a blow-up or a signal; see :class:`LoopEnd`."""
        plant, data, control, rows, commanded, t = self.plant, self.data, self.control, self.rows, self.commanded, self.ticks
        steps, every = len(rows) - 1, t.every
        n_ticks = steps // every
        step, copy, total, finite = mujoco.mj_step, mujoco.mju_copy, mujoco.mju_sum, math.isfinite
        wind, winds, field = plant.opt.wind, t.wind, t.field
        jaw, jaw_actuator, set_jaw, jaw_view = t.jaw, t.jaw_actuator, t.set_jaw, t.jaw_view
        record, on_tick = t.record, t.on_tick
        bad_acc, bad_pos, bad_vel, bad_ctrl = (w for w, _ in self.bad_state)
        interrupted = None
        k = 0
        started, started_cpu = time.perf_counter(), time.process_time()
        try:
            for tick in range(n_ticks):
                if winds is not None:
                    copy(wind, winds[tick])
                if field is not None:
                    field(tick)
                if jaw is not None:
                    data.ctrl[jaw_actuator] = jaw[tick]
                if set_jaw is not None:
                    set_jaw(jaw_view)
                control(rows[k])
                if record is not None:
                    record(data, commanded)
                if on_tick is not None:
                    on_tick(data, tick)
                step(plant, data)
                k += 1
                for _ in range(every - 1):
                    control(rows[k])
                    step(plant, data)
                    k += 1
                if bad_acc.number or bad_pos.number or bad_vel.number or bad_ctrl.number or not finite(total(commanded)):
                    break
            else:
                for k in range(k, steps):  # what is left after the last whole tick
                    control(rows[k])
                    step(plant, data)
                k = steps
                if winds is not None:
                    copy(wind, winds[n_ticks])
                if field is not None:
                    field(n_ticks)
                control(rows[k])
                if record is not None:
                    record(data, commanded)
        except KeyboardInterrupt as exc:
            interrupted = exc
        wall, cpu = time.perf_counter() - started, time.process_time() - started_cpu
        bad = tuple(name for w, name in self.bad_state if w.number)
        if not finite(total(commanded)):
            bad += ("commanded torque",)
        return LoopEnd(k, bad, interrupted, wall, cpu)


def reference_loop(plant: mujoco.MjModel, data: mujoco.MjData, control: Callable[[np.ndarray], None],
                   rows: Sequence[np.ndarray], commanded: np.ndarray, ticks: Ticks) -> int:
    """:meth:`ClosedLoop.run` written plainly, one step at a time (no signals, no clocks):
    what the tests hold the fast loop to. Returns the steps simulated."""
    steps, every = len(rows) - 1, ticks.every
    n_ticks = steps // every
    bad = bad_state_warnings(data)
    for k in range(steps + 1):
        tick = k // every if k % every == 0 and k < n_ticks * every else None
        end = k == steps
        if tick is not None or end:
            if ticks.wind is not None:
                mujoco.mju_copy(plant.opt.wind, ticks.wind[n_ticks if end and tick is None else tick])
            if ticks.field is not None:
                ticks.field(n_ticks if end and tick is None else tick)
            if tick is not None:
                if ticks.jaw is not None:
                    data.ctrl[ticks.jaw_actuator] = ticks.jaw[tick]
                if ticks.set_jaw is not None:
                    ticks.set_jaw(ticks.jaw_view)
        control(rows[k])
        if (tick is not None or end) and ticks.record is not None:
            ticks.record(data, commanded)
        if tick is not None and ticks.on_tick is not None:
            ticks.on_tick(data, tick)
        if end:
            return steps
        mujoco.mj_step(plant, data)
        if (k + 1) % every == 0 and (k + 1) <= n_ticks * every:
            if any(w.number for w, _ in bad) or not math.isfinite(float(np.sum(commanded))):
                return k + 1
    return steps
