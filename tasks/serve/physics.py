"""The physics thread: the served arm stepped at the plant's timestep, paced to the wall clock.

Each step: the commands the protocol queued are applied to the servos (in order, at once), the
servos, the computed-torque controller and the motors run (:func:`bravo_sim.controllers.servo_drive.drive`),
``mj_step`` advances the plant, and the state is published in the protocol's units and order
(:data:`bravo_sim.tasks.serve.protocol.LAYOUT`; a few ufuncs into preallocated arrays). Every
tick (:data:`~bravo_sim.tasks.run.loop.LOG_EVERY` steps) it is recorded for the log and
checked for a blow-up (MuJoCo's bad-state warnings, a non-finite torque), which ends the
session. The pace: step ``k`` is done ``k * dt / speed`` wall seconds after the start; the
thread sleeps when ahead by more than :data:`MIN_SLEEP`, and when it falls behind by more than
:data:`MAX_LAG` it does not try to catch up (the lag is counted and the clock re-based).
"""

from __future__ import annotations

import math
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from bravo_sim.errors import BravoSimError
from bravo_sim.reach.ids import HardwareFlag
from bravo_sim.tasks.run.loop import LOG_EVERY, bad_state_warnings
from bravo_sim.tasks.serve.shared import Command, CommandQueue, Snapshot
from bravo_sim.tasks.serve.kinematic import EndVelocity
from bravo_sim.tasks.serve.plant import ServedPlant
from bravo_sim.tasks.serve.session_log import ProtocolLog
from bravo_sim.tasks.serve.units import DEVICES, DeviceUnits, servo_index

MIN_SLEEP = 0.0005
"""[s] Ahead of the wall clock by less than this, the thread steps on (a sleep is that coarse)."""
MAX_LAG = 0.1
"""[s] Behind the wall clock by more than this, the pace is re-based rather than caught up."""
OVER_CURRENT = float(int(HardwareFlag.MOTOR_OVER_CURRENT))
"""The HARDWARE_STATUS bit a device reports while its current is at a limit."""


@dataclass
class PhysicsReport:
    """How the physics went (written by its thread; read once it has ended).

    Attributes:
        steps: Steps simulated.
        busy_s: Wall time spent computing them (not sleeping) [s].
        wall_s: Wall time of the loop [s].
        lags: Times the pace was re-based (the loop fell behind by > :data:`MAX_LAG`).
        applied: Commands applied.
        refused: Commands the servos refused, by kind.
        ignored: Commands a disabled device ignored.
        last_refusal: The servos' message for the last refusal.
        bad_state: What blew up (empty: nothing).
        error: An unexpected error that ended the thread.
    """

    steps: int = 0
    busy_s: float = 0.0
    wall_s: float = 0.0
    lags: int = 0
    applied: int = 0
    refused: Counter = field(default_factory=Counter)
    ignored: int = 0
    last_refusal: str = ""
    bad_state: tuple[str, ...] = ()
    error: BaseException | None = None


class Physics:
    """Steps a :class:`~bravo_sim.tasks.serve.plant.ServedPlant` until stopped.

    Args:
        plant: What to step.
        units: The devices' units.
        speed: Simulated seconds per wall second.
        snapshot: Where the state is published.
        commands: Where the protocol's commands wait.
        record: Records a tick for the log, ``record(data, commanded torque)`` (None: no log).
        log: Where the servos' refusals are noted (the log's ``/protocol``), or None.
        events: Where mode changes go as (time [s], text) (the log's ``/events``), or None.
    """

    def __init__(self, plant: ServedPlant, units: DeviceUnits, speed: float, snapshot: Snapshot, commands: CommandQueue,
                 record: Callable[[mujoco.MjData, np.ndarray], None] | None = None, log: ProtocolLog | None = None,
                 events: list[tuple[float, str]] | None = None):
        self.plant, self.units, self.speed, self.snapshot, self.commands = plant, units, speed, snapshot, commands
        self.record, self.log, self.events = record, log, events
        self.report = PhysicsReport()
        self.end_velocity = EndVelocity(plant.model, plant.data, plant.bank)
        """KM_END_VEL's twist, turned into joint rates each step while held."""
        self._stopping = threading.Event()
        self.finished = threading.Event()
        """Set when the loop has ended, for whatever reason."""
        self._record = snapshot.record()
        self._model = np.zeros(DEVICES)
        self._rate = np.zeros(DEVICES)
        views = plant.index.views(plant.data)
        self._q, self._qd, self._jaw = views.q, views.qd, views.jaw
        self._reversed = (plant.bank.current[::-1], plant.bank.over_current[::-1], plant.bank.modes[::-1])
        self._current_factor = 1.0 / units.current_scale
        per_amp = np.array(plant.bank.limits.torque_per_amp)[::-1]  # [N m/A], device order
        self._torque_factor = per_amp * np.sign(units.servo_scale)  # the motor's torque, in the device's sense
        self._force_torque = plant.force_torque
        self._publish_limits()
        self._publish()

    def factory_torques(self) -> np.ndarray:
        """The largest torque each device's motor gives (7,) [N m], device order: its factory
        current limit times its torque per amp."""
        f = self.plant.bank.limits
        return np.array([max(abs(a), abs(b)) * k for (a, b), k in zip(f.current, f.torque_per_amp)])[::-1]

    def factory_limits(self) -> np.ndarray:
        """The factory limits (7, 6), in the protocol's order and units (as :data:`LAYOUT`'s ``limits``)."""
        f = self.plant.bank.limits
        servo = np.array([[lim[i] for i in range(DEVICES)] for lim in (f.position, f.velocity, f.current)])
        out = np.zeros((DEVICES, 6))
        self.units.limits_from_servo(servo, out)
        return out

    def run(self) -> None:
        """Step until :meth:`stop` or a blow-up (the thread's target); an unexpected error is
        kept in the report."""
        try:
            self._loop()
        except BaseException as exc:  # noqa: BLE001 (reported by the session, in the main thread)
            self.report.error = exc
        finally:
            self.finished.set()

    def stop(self) -> None:
        """Ask the loop to end (from any thread): it ends after the step under way."""
        self._stopping.set()

    def _loop(self) -> None:
        plant, report, commands, stopping = self.plant, self.report, self.commands, self._stopping
        model, data, step, control = plant.model, plant.data, mujoco.mj_step, plant.step
        publish, apply, record, end_velocity = self._publish, self._apply, self.record, self.end_velocity
        commanded, finite, total = plant.controller.commanded_torque, np.isfinite, mujoco.mju_sum
        bad = bad_state_warnings(data)
        period = model.opt.timestep / self.speed
        clock = time.perf_counter
        started = origin = clock()
        k = 0
        forcing = None if plant.forcing is None else plant.forcing.update
        while not stopping.is_set():
            began = clock()
            if commands:
                commands.drain(apply)
            if forcing is not None and k % LOG_EVERY == 0:
                forcing(k // LOG_EVERY)
            if end_velocity.active:
                end_velocity.tick()
            control()
            if record is not None and k % LOG_EVERY == 0:
                record(data, commanded)
            step(model, data)
            k += 1
            publish()
            if k % LOG_EVERY == 0 and (any(w.number for w, _ in bad) or not finite(total(commanded))):
                report.bad_state = tuple(name for w, name in bad if w.number) or ("commanded torque",)
                break
            now = clock()
            report.busy_s += now - began
            ahead = origin + k * period - now
            if ahead > MIN_SLEEP:
                stopping.wait(ahead)
            elif ahead < -MAX_LAG:
                origin -= ahead
                report.lags += 1
        report.steps = k
        report.wall_s = clock() - started

    def _publish(self) -> None:
        """The state now, in the protocol's units and device order, made the latest."""
        r, units, m, rate = self._record, self.units, self._model, self._rate
        current, over, modes = self._reversed
        r.time[0] = self.plant.data.time
        m[0] = self._jaw[0]
        m[1:] = self._q[::-1]
        np.subtract(m, units.model_offset, r.position)
        np.divide(r.position, units.model_scale, r.position)
        rate[0] = self.plant.jaw_velocity[0]
        rate[1:] = self._qd[::-1]
        np.divide(rate, units.model_scale, r.velocity)
        np.multiply(current, self._current_factor, r.current)
        np.multiply(current, self._torque_factor, r.torque)
        np.multiply(over, OVER_CURRENT, r.status)
        r.mode[:] = modes
        if self._force_torque is not None:
            self._force_torque.update()
            r.force_torque[:] = self._force_torque.reading
        self.snapshot.publish(r)

    def _publish_limits(self) -> None:
        self.units.limits_from_servo(self.plant.bank.custom_limits, self._record.limits)

    def _publish_index(self) -> None:
        """The servos' position indexes in the positions' units (device order), as the jaws' and
        the joints' positions are read (:mod:`~bravo_sim.tasks.serve.units`)."""
        u = self.units
        np.divide(self.plant.bank.position_index[::-1] - u.servo_offset, u.servo_scale, self._record.index)

    def _apply(self, command: Command) -> None:
        """One command to the servos, in their units; a refusal is counted, never raised."""
        bank, units, report, d = self.plant.bank, self.units, self.report, command.device
        i, kind, values = servo_index(d), command.kind, command.values
        if kind.startswith("end_velocity"):
            self.end_velocity.set(values, local=kind.endswith("_local"))
            report.applied += 1
            return
        if d > 0 and not kind.endswith("_limits"):
            self.end_velocity.stop()
        try:
            if kind == "mode":
                before = bank.mode(i)
                bank.set_mode(i, int(values[0]))
                if self.events is not None and bank.mode(i) != before:
                    self.events.append((self.plant.data.time, f"device 0x{d + 1:02X} mode {bank.mode(i).name.lower()}"))
                done = True
            elif kind == "relative_position":
                done = bank.set_position(i, units.to_servo("position", d, float(self._record.position[d]) + values[0]))
            elif kind.endswith("_limits"):
                which = kind.removesuffix("_limits")
                bank.set_limits(which, i, *units.limits_to_servo(which, d, *values))
                self._publish_limits()
                done = True
            else:
                done = getattr(bank, f"set_{kind}")(i, units.to_servo(kind, d, values[0]))
            if kind in ("mode", "indexed_position"):
                self._publish_index()
        except BravoSimError as exc:
            report.refused[kind] += 1
            report.last_refusal = str(exc)
            if self.log is not None:
                self.log.note(None, device=d + 1, command=kind, values=[v for v in values if math.isfinite(v)], result=f"refused: {exc}")
            return
        if done:
            report.applied += 1
        else:
            report.ignored += 1
