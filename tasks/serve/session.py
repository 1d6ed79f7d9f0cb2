"""One served session: the endpoints bound, the plant built, the physics and the protocol's
threads started, and everything ended as the session ends.

The UDP socket is bound first, before MuJoCo is loaded: an address in use or that is not this
machine's is one line and exit 2 at once. Once both threads run, the session says where it
listens (stdout, flushed: ``listening on udp://HOST:PORT``, with ``--serial`` ``serial port
/dev/pts/N``) and waits for ``--duration`` (exit 0), SIGINT or SIGTERM (130 / 143) or a blow-up
of the simulation (3). Its end runs with the signals held, so that a second Ctrl-C cannot cut it:
both threads stopped and joined, the log written (``--log``: :mod:`~bravo_sim.tasks.serve.session_log`;
its path reserved before anything starts, an existing one refused), the endpoints closed, a
summary on stderr.
"""

from __future__ import annotations

import dataclasses
import json
import math
import signal
import sys
import threading
import time
from typing import TextIO

from bravo_sim.runtime import interrupts
from bravo_sim.tasks.serve.options import MAX_LOGGED_DURATION, ServeOptions
from bravo_sim.tasks.serve.transport import PtyEndpoint, UdpEndpoint

POLL = 0.2
"""[s] How often the main thread looks at the threads while it waits (signals wake it at once)."""
JOIN_TIMEOUT = 5.0
"""[s] How long the end waits for each thread (they end within a step or a wake-up)."""


@dataclasses.dataclass(frozen=True)
class Outcome:
    """How a session ended.

    Attributes:
        status: ``ended`` (its ``--duration`` was up), ``interrupted`` (a signal) or ``diverged``
            (the simulation blew up).
        message: The same in words.
        signum: The signal, if interrupted.
    """

    status: str
    message: str
    signum: int | None = None
    log: str | None = None
    output_error: str | None = None


def serve(options: ServeOptions, out: TextIO | None = None, err: TextIO | None = None) -> Outcome:
    """Serve the simulated arm as ``options`` say until the session ends; how it ended.

    Raises:
        InvalidArgumentError: The UDP address does not resolve or cannot be bound (nothing started).
    """
    from bravo_sim.runtime.outputs import PendingFile

    out, err = out or sys.stdout, err or sys.stderr
    pending = PendingFile(options.log, "log") if options.log is not None else None  # an existing path: exit 2, now
    endpoints = []
    try:
        endpoints.append(UdpEndpoint(options.host, options.port))
        if options.serial:
            endpoints.append(PtyEndpoint())
        return _Session(options, endpoints, pending).run(out, err)
    finally:
        for endpoint in endpoints:
            endpoint.close()
        if pending is not None:
            pending.discard()


class _Session:
    def __init__(self, options: ServeOptions, endpoints: list, pending):
        from bravo_sim.runtime.mujoco_warnings import route_to_logging
        from bravo_sim.tasks.serve.heartbeat import Heartbeats
        from bravo_sim.tasks.serve.io_loop import IoLoop
        from bravo_sim.tasks.serve.physics import Physics
        from bravo_sim.tasks.serve.plant import build_plant
        from bravo_sim.tasks.serve.protocol import LAYOUT, Protocol
        from bravo_sim.tasks.serve.session_log import SessionLog
        from bravo_sim.tasks.serve.shared import CommandQueue, Snapshot
        from bravo_sim.tasks.serve.units import DeviceUnits

        route_to_logging()  # no MUJOCO_LOG.TXT; a blow-up is reported by the session
        self.options, self.endpoints = options, endpoints
        plant = build_plant(options)
        snapshot, commands, heartbeats = Snapshot(LAYOUT), CommandQueue(), Heartbeats()
        self.log = SessionLog(pending, plant, _log_ticks(options, plant.model.opt.timestep)) if pending is not None else None
        record, protocol_log, events = (self.log.ticks.record, self.log.protocol, self.log.events) if self.log else (None, None, None)
        from bravo_sim.tasks.serve.kinematic import EndPose, PoseSolver

        self.view = None
        if options.live:
            events = events if events is not None else []
            self.view = _start_view(options, plant)
            record = _live_record(self.view, record, plant, events)
        units = DeviceUnits.for_arm(options.arm)
        self.physics = Physics(plant, units, options.speed, snapshot, commands, record, protocol_log, events)
        self.solver = PoseSolver(EndPose(options.arm, units), snapshot, commands, protocol_log)
        self.protocol = Protocol(snapshot, commands, heartbeats, self.physics.factory_limits(), self.physics.factory_torques(),
                                 plant.modes, log=protocol_log, force_torque=plant.force_torque is not None,
                                 end_pose=self.solver)
        self.io = IoLoop(endpoints, self.protocol.respond, self.protocol.beat, heartbeats, log=protocol_log)
        self.threads = [threading.Thread(target=self.physics.run, name="bravo-sim physics", daemon=True),
                        threading.Thread(target=self.io.run, name="bravo-sim protocol", daemon=True)]

    def run(self, out: TextIO, err: TextIO) -> Outcome:
        # The protocol's thread must get the interpreter promptly while the physics computes:
        # a request waits at most one switch interval for it (Python's default is 5 ms).
        switch = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL)
        started = time.monotonic()
        try:
            for thread in self.threads:
                thread.start()
            snapshot, first = self.physics.snapshot, time.monotonic() + JOIN_TIMEOUT
            while snapshot.version < 2 and not self.physics.finished.is_set() and time.monotonic() < first:
                time.sleep(0.001)  # the first step published: no client reads the state before any step
            host, port = self.endpoints[0].address
            print(f"listening on udp://{host}:{port}", file=out, flush=True)
            for endpoint in self.endpoints[1:]:
                print(f"serial port {endpoint.path}", file=out, flush=True)
            if self.view is not None:
                print(f"live view at {self.view.url}", file=out, flush=True)
            outcome = self._wait(started)
        except interrupts.Interrupted as exc:
            outcome = Outcome("interrupted", f"interrupted by {signal.Signals(exc.signum).name}", exc.signum)
        finally:
            with interrupts.held():
                self._stop()
                sys.setswitchinterval(switch)
        with interrupts.held():
            figures = self._figures(outcome, time.monotonic() - started)
            if self.log is not None:
                where, error = self.log.write(figures, self._metadata())
                outcome = dataclasses.replace(outcome, log=where, output_error=error)
            self._report(outcome, figures, err)
            if self.view is not None:
                _end_view(self.view, figures)
        for failure in (self.physics.report.error, self.io.error):
            if failure is not None:
                raise failure
        return outcome

    def _wait(self, started: float) -> Outcome:
        # Events, not Thread.join: a signal's exception inside join() leaves CPython 3.11
        # believing the thread has ended (gh-90882), and the session's end would not wait for it.
        duration, physics, io = self.options.duration, self.physics.finished, self.io.finished
        while not physics.is_set() and not io.is_set():
            left = POLL if duration is None else duration - (time.monotonic() - started)
            if left <= 0:
                return Outcome("ended", f"ended after --duration {duration:g} s")
            physics.wait(min(POLL, left))
        report = self.physics.report
        if report.bad_state:
            return Outcome("diverged", f"diverged: the simulation blew up ({', '.join(report.bad_state)})")
        return Outcome("diverged", "ended by an error in a thread")

    def _stop(self) -> None:
        """Stop both threads and wait for them (with the signals held: nothing interrupts the joins)."""
        self.physics.stop()
        self.io.stop()
        self.solver.stop()
        for thread in self.threads:
            thread.join(JOIN_TIMEOUT)
        self.io.close()

    def _figures(self, outcome: Outcome, wall: float) -> dict:
        """The session in numbers (the summary's and the log's ``/metrics``)."""
        physics, counters, solver = self.physics.report, self.protocol.counters, self.solver
        simulated = physics.steps * self.physics.plant.model.opt.timestep
        return {
            "status": outcome.status, "end": outcome.message, "scenario": self.options.scene, "arm": self.options.arm,
            "sim_time_s": simulated, "wall_time_s": wall, "lags": physics.lags,
            "margin": simulated / physics.busy_s if physics.busy_s > 0 else None,
            "packets": counters.packets, "replies": counters.replies, "heartbeats": counters.heartbeats,
            "bad_frames": sum(endpoint.decoder.dropped + endpoint.traffic.oversized for endpoint in self.endpoints),
            "commands": counters.commands + solver.queued, "applied": physics.applied,
            "refused": dict(counters.refused + physics.refused + solver.refused),
            "ignored": dict(counters.ignored), "ignored_while_disabled": physics.ignored, "bad_state": list(physics.bad_state),
            "faults": self.io.faults,
        }

    def _metadata(self) -> dict[str, str]:
        # Where the outputs went is not the session's: with or without a live view, the same log.
        options = {k: v for k, v in dataclasses.asdict(self.options).items() if k not in ("log", "live", "live_port")}
        return {"scenario": self.options.scene, "session": "serve", "config": json.dumps(options)}

    @staticmethod
    def _report(outcome: Outcome, f: dict, err: TextIO) -> None:
        margin = f"{f['margin']:.1f}x" if f["margin"] is not None else "-"
        print(f"bravo-sim: serve {outcome.message}: {f['sim_time_s']:.1f} s simulated in {f['wall_time_s']:.1f} s "
              f"(margin {margin} real time: simulated s per computing s; {f['lags']} lags)", file=err, flush=True)
        refused = f["refused"]
        print(f"bravo-sim: {f['packets']} packets in, {f['replies']} replies and {f['heartbeats']} heartbeat packets out; "
              f"{f['bad_frames']} bad frames dropped; {f['commands']} commands queued, {f['applied']} applied, "
              f"{sum(refused.values())} refused" + (f" ({refused})" if refused else "")
              + (f"; ignored {f['ignored']}" if f["ignored"] else "")
              + (f"; {f['faults']} packets met a fault of the server (the first is logged above)" if f["faults"] else ""), file=err, flush=True)
        if outcome.output_error:
            print(f"bravo-sim: error: {outcome.output_error}", file=err, flush=True)
        elif outcome.log:
            print(f"bravo-sim: log written to {outcome.log}", file=err, flush=True)


def _start_view(options: ServeOptions, plant):
    """The live view, unpaced: the physics thread paces, and calls it every log tick."""
    from bravo_sim.tasks.run.runner import LiveOptions, start_live

    return start_live(LiveOptions(options.live_port, math.inf), plant.model, plant.index, plant.fish)


def _live_record(view, record, plant, events: list[tuple[float, str]]):
    """The physics' tick hook with the live view: the log's ``record`` (None: no log), then the
    tick to the view with the servos' references as the desired joints, then the mode changes
    not yet sent."""
    q_ref, qd_ref = plant.bank.q_ref, plant.bank.qd_ref
    sent = 0

    def tick(data, commanded) -> None:
        nonlocal sent
        if record is not None:
            record(data, commanded)
        view.tick(data, commanded, q_ref, qd_ref)
        while sent < len(events):
            view.event(*events[sent])
            sent += 1

    return tick


def _end_view(view, figures: dict) -> None:
    """The session's figures to the view as its ``/metrics``, then the view closed (after
    :data:`~bravo_sim.tasks.run.runner.LIVE_LINGER`: stopping at once drops what is queued)."""
    from bravo_sim.tasks.run.metrics import json_safe
    from bravo_sim.tasks.run.runner import LIVE_LINGER

    try:
        view.metrics(figures["sim_time_s"], {k: v for k, v in json_safe(figures).items() if k != "wall_time_s"})
        time.sleep(LIVE_LINGER)
    finally:
        view.close()


def _log_ticks(options: ServeOptions, dt: float) -> int:
    """The log's capacity: the ticks of the session's simulated time, at most
    :data:`~bravo_sim.tasks.serve.options.MAX_LOGGED_DURATION`'s (and the first and last)."""
    from bravo_sim.tasks.run.loop import LOG_EVERY

    simulated = MAX_LOGGED_DURATION if options.duration is None else min(MAX_LOGGED_DURATION, options.duration * options.speed)
    return int(math.ceil(simulated / (LOG_EVERY * dt))) + 2


SWITCH_INTERVAL = 0.0005
"""[s] The interpreter's thread switch interval while serving (see :meth:`_Session.run`)."""
