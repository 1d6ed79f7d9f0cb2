"""What the two threads share: the arm's latest state (physics to protocol) and the commands
(protocol to physics).

**State.** One flat float64 record with named fields (:class:`Record`); the physics fills a
record of its own, then :meth:`Snapshot.publish` copies it in under a lock, and a reader copies
it out (:meth:`Snapshot.read_into`) into its own. Both are one ``np.copyto`` of a few hundred
bytes: the physics publishes every step without allocating, and a request is answered from a
consistent state however the threads interleave.

**Commands.** A :class:`Command` is checked before it is queued (a finite value of the right
kind, within the limits the protocol knows of); the physics takes every queued command at the
start of its next control step (:meth:`CommandQueue.drain`), in the order they came. ``deque``'s
``append`` and ``popleft`` are atomic: no lock on either side.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np


class Record:
    """A flat float64 array and named views of it (``record.q``, ``record.modes``...).

    Args:
        layout: Field name -> its shape (an int or a tuple), in order.
    """

    def __init__(self, layout: Mapping[str, int | tuple[int, ...]]):
        shapes = {name: (shape,) if isinstance(shape, int) else tuple(shape) for name, shape in layout.items()}
        sizes = [int(np.prod(shape)) for shape in shapes.values()]
        self.flat = np.zeros(sum(sizes))
        start = 0
        for (name, shape), size in zip(shapes.items(), sizes):
            setattr(self, name, self.flat[start : start + size].reshape(shape))
            start += size
        self.layout = dict(layout)


class Snapshot:
    """The latest published :class:`Record` of a layout, shared between threads.

    Attributes:
        version: How many times it was published (0: never).
    """

    def __init__(self, layout: Mapping[str, int | tuple[int, ...]]):
        self._front = Record(layout)
        self._lock = threading.Lock()
        self.version = 0

    def record(self) -> Record:
        """A new record of this layout (zeros), for a writer or a reader to fill."""
        return Record(self._front.layout)

    def publish(self, record: Record) -> None:
        """Make ``record`` the latest state."""
        with self._lock:
            np.copyto(self._front.flat, record.flat)
            self.version += 1

    def read_into(self, record: Record) -> int:
        """Copy the latest state into ``record``; returns its version."""
        with self._lock:
            np.copyto(record.flat, self._front.flat)
            return self.version


KINDS = ("mode", "position", "velocity", "current", "relative_position", "indexed_position", "torque", "end_velocity", "end_velocity_local",
         "position_limits", "velocity_limits", "current_limits")
"""What a command sets: a device's mode, one of its setpoints, or one of its limits."""


@dataclass(frozen=True)
class Command:
    """One device's mode, setpoint or limits, in the device's own units (as on the wire).

    Attributes:
        kind: One of :data:`KINDS`.
        device: The device index, 0..6 for device IDs 0x01 (jaws) .. 0x07 (base rotation).
        values: The mode (one int), the setpoint (one float: [rad], [rad/s], [mA]; the jaws'
            [mm], [mm/s]), or the limits (max, min).
    """

    kind: str
    device: int
    values: tuple[float, ...]


class CommandQueue:
    """Commands from the protocol's thread to the physics' (one writer, one reader)."""

    def __init__(self):
        self._queue: deque[Command] = deque()

    def put(self, command: Command) -> None:
        self._queue.append(command)

    def drain(self, apply: Callable[[Command], None]) -> int:
        """Apply every queued command in order; returns how many."""
        queue, n = self._queue, 0
        while queue:
            apply(queue.popleft())
            n += 1
        return n

    def __bool__(self) -> bool:
        return bool(self._queue)
