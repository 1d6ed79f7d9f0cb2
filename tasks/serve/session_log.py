"""A served session's MCAP log: the arm as a run logs it, plus a ``/protocol`` topic.

The arm's ticks (50 Hz, :data:`bravo_sim.tasks.run.loop.LOG_EVERY`) are recorded as a run's
are (:class:`bravo_sim.recording.recording.Recorder`), with the servos' references as the
desired joints and their forward kinematics as the desired tool; preallocated for
:data:`~bravo_sim.tasks.serve.options.MAX_LOGGED_DURATION` of simulated time at most (a longer
session's log holds its first stretch, and its ``/metrics`` say up to when). The log is written
when the session ends, with the signals held, through the run's writer: complete or absent.

``/protocol`` (JSON, stamped with simulated time) holds what the protocol did:

* one message per command, refusal, ignored packet, heartbeat setting and batch of bad frames,
  with the client, device, packet and data (hex) and what became of it (``queued``,
  ``refused: <reason>``, ``ignored: <reason>``...), up to :data:`MAX_RECORDS` (then counted
  only: ``/metrics`` says how many were left out);
* once a second per client, the counts: requests, replies and heartbeat packets sent (requests
  and heartbeats are too many to log one by one: a ros2_control client polls at 500 Hz).
"""

from __future__ import annotations

import json
import threading
from collections import Counter
from collections.abc import Callable, Hashable

import numpy as np

from bravo_sim.recording.recording import Recorder

MAX_RECORDS = 200_000
"""``/protocol`` messages kept one by one (about 30 MB of JSON at most)."""
SUMMARY_PERIOD = 1.0
"""[s] Wall time between a client's count messages."""


def client_name(client: Hashable) -> str:
    """``udp 127.0.0.1:40000`` or ``pty``."""
    if isinstance(client, tuple) and len(client) == 2:
        return f"udp {client[0]}:{client[1]}"
    return str(client)


class ProtocolLog:
    """The ``/protocol`` messages of a session, gathered from both threads.

    Args:
        clock: The simulated time [s] to stamp messages with.
        limit: Messages kept one by one.
    """

    def __init__(self, clock: Callable[[], float], limit: int = MAX_RECORDS):
        self.clock, self.limit = clock, limit
        self.messages: list[tuple[float, bytes]] = []
        self.left_out = 0
        self._lock = threading.Lock()
        self._counts: dict[str, Counter] = {}
        self._since: float | None = None

    def note(self, client: Hashable | None, **fields) -> None:
        """One message: ``fields`` (JSON-ready) after the client's name (None: no client)."""
        with self._lock:
            if len(self.messages) >= self.limit:
                self.left_out += 1
                return
            record = {"client": client_name(client)} if client is not None else {}
            self.messages.append((self.clock(), json.dumps({**record, **fields}, allow_nan=False).encode()))

    def count(self, client: Hashable, what: str, n: int = 1) -> None:
        """Add ``n`` to a client's count of ``what`` (I/O thread only)."""
        self._counts.setdefault(client_name(client), Counter())[what] += n

    def tick(self, now: float) -> None:
        """Write the counts once :data:`SUMMARY_PERIOD` has passed (``now``: wall time [s])."""
        if self._since is None:
            self._since = now
        elif now - self._since >= SUMMARY_PERIOD:
            self.flush(now - self._since)
            self._since = now

    def flush(self, period: float | None = None) -> None:
        """Write the counts gathered so far (over ``period`` wall seconds)."""
        for name, counts in self._counts.items():
            if counts:
                self.note(name, counts=dict(counts), **({"over_s": round(period, 3)} if period else {}))
        self._counts = {}


class SessionRecorder:
    """The arm's ticks and the servos' references at them, for the log.

    Args:
        recorder: The run's recorder, preallocated.
        q_ref, qd_ref: The servos' reference buffers (6,) [rad, rad/s], read at each tick.
    """

    def __init__(self, recorder: Recorder, q_ref: np.ndarray, qd_ref: np.ndarray):
        self.recorder = recorder
        ticks = len(recorder.recording.time)
        self.q_ref, self.qd_ref = np.zeros((ticks, 6)), np.zeros((ticks, 6))
        self._sources = (q_ref, qd_ref)

    def record(self, data, commanded: np.ndarray) -> None:
        """One tick (call before ``mj_step``, the controls set)."""
        k = self.recorder.recording.count
        if k < len(self.q_ref):
            self.q_ref[k] = self._sources[0]
            self.qd_ref[k] = self._sources[1]
        self.recorder.record(data, commanded)

    def finish(self, kinematics):
        """The recording with its derived arrays, the servos' references as the desired joints
        and their tool poses as the desired tool."""
        from bravo_sim.tasks.run.runner import tool_poses

        n = self.recorder.recording.count
        return self.recorder.finish(tool_poses(kinematics, self.q_ref[:n]), (self.q_ref[:n], self.qd_ref[:n]))


class SessionLog:
    """Everything a session's log gathers, and its writing.

    Args:
        pending: The log's reserved path.
        plant: The served plant (:class:`~bravo_sim.tasks.serve.plant.ServedPlant`).
        ticks: The recording's capacity (ticks of :data:`~bravo_sim.tasks.run.loop.LOG_EVERY` steps).
    """

    def __init__(self, pending, plant, ticks: int):
        self.pending, self.model = pending, plant.model
        data = plant.data
        self.protocol = ProtocolLog(lambda: data.time)
        recorder = Recorder(plant.model, plant.index, ticks, intended_contact_bodies=(plant.fish,), forcing=plant.forcing)
        self.ticks = SessionRecorder(recorder, plant.bank.q_ref, plant.bank.qd_ref)
        self.events = recorder.recording.events

    def write(self, metrics: dict, metadata: dict[str, str]) -> tuple[str | None, str | None]:
        """Reconstruct the ticks and write the log (call with the signals held, once the
        threads have ended): (its path, None), or (None, why it could not be written)."""
        from bravo_sim.errors import OutputWriteError
        from bravo_sim.recording.mcap_log import write_log

        recording = self.ticks.finish(self.model)
        metrics = {**metrics, "logged_s": float(recording.time[-1]) if recording.count else 0.0,
                   "protocol_messages": len(self.protocol.messages), "protocol_messages_left_out": self.protocol.left_out}
        try:
            path = write_log(self.pending, self.model, recording, metrics, metadata, topics={"/protocol": self.protocol.messages})
        except OutputWriteError as exc:
            return None, str(exc)
        return str(path), None
