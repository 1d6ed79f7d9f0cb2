"""MCAP logs of runs, readable by Foxglove, stamped with simulation time.

Topics (all in the world frame, SI units):

=========================  ===========================  ==========================================
topic                      schema                        content
=========================  ===========================  ==========================================
``/tf``                    foxglove.FrameTransforms      world -> every moving body, each tick
``/tf_static``             foxglove.FrameTransforms      parent -> body for the jointless ones, once
``/scene``                 foxglove.SceneUpdate          the arm, tank, vehicle and fish, frame-locked
``/tool/actual``           foxglove.PoseInFrame          tool centre point
``/tool/desired``          foxglove.PoseInFrame          its reference
``/joints/actual``         foxglove.JointStates          q [rad], qd [rad/s], applied torque [N m]
``/joints/desired``        foxglove.JointStates          q_ref, qd_ref, commanded torque
``/tracking_error``        JSON                          tcp error [mm], joint errors [rad]
``/hydro``                 JSON                          drag, buoyancy, added mass on q1..q6 [N m]
``/current``               JSON                          water velocity [m/s] and speed
``/events``                JSON                          phase starts and ends, jaw commands, a stop
``/metrics``               JSON                          the run's summary, once at the end
=========================  ===========================  ==========================================

Messages are written in log-time order, all topics interleaved, so that a reader streaming the
file meets each message when it falls due (``mcap doctor --strict-message-order`` holds). At
one log time the order is: the messages sent once (``/scene``, ``/tf_static``, at the first
tick), the tick's messages in the table's order (``/tf`` to ``/current``), then the events of
that time in the order the run recorded them; ``/metrics`` comes last, at the latest time of
the log. An event before the first tick precedes everything.

The file is written to a temporary file of its own next to its destination and linked into
place only when finished (never over another file), so a log is either complete and
readable or absent; :func:`write_log` is called in a ``finally`` so that a run that fails
still leaves its log. The same recording gives the same bytes: no wall-clock time is
written. Writing goes through foxglove-sdk's MCAP writer (Rust) and the batch encoders of
:mod:`bravo_sim.recording.foxglove_messages`; reading stays on the ``mcap`` library.
"""

from __future__ import annotations

import bisect
import contextlib
import json
import logging
import os
import stat
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path

import mujoco

from bravo_sim.runtime import interrupts
from bravo_sim.errors import InvalidArgumentError, LogReadError, OutputWriteError
from bravo_sim.recording.foxglove_messages import JSON_SCHEMA, TickEncoder, foxglove_sdk, open_channels, time_ns
from bravo_sim.runtime.outputs import PendingFile, describe
from bravo_sim.recording.recording import Recording
from bravo_sim.recording.wire_templates import json_bytes


def event_order(events: list[tuple[float, str]]) -> list[tuple[int, str]]:
    """A recording's events as (log time [ns], text) in the order a log writes them: by time,
    events of the same time in the order they were recorded (a stable sort)."""
    return sorted(((time_ns(t), text) for t, text in events), key=lambda e: e[0])


def _log_ticks(logs: list, payloads: list[list[bytes]], nanos: list[int], first: int, stop: int, stream: _GuardedStream) -> None:
    """Ticks ``first`` to ``stop``, each tick's topics in :meth:`TickEncoder.ticks` order;
    none once a write has failed (the writer would refuse each message, one warning apiece)."""
    for k in range(first, stop):
        if stream.error is not None:
            return
        t = nanos[k]
        for log, payload in zip(logs, payloads):
            log(payload[k], t)


class _GuardedStream:
    """The log's file as the MCAP writer sees it, keeping the first OSError of a write: the
    writer itself reports only that "a write method failed", not why (no space left...)."""

    def __init__(self, stream):
        self.stream = stream
        self.error: OSError | None = None

    def write(self, data) -> int:
        try:
            return self.stream.write(data)
        except OSError as exc:
            if self.error is None:
                self.error = exc
            raise

    def __getattr__(self, name: str):
        return getattr(self.stream, name)


WRITER_LOGGER = "foxglove.log_sink_set"
"""The logger foxglove-sdk 0.30 warns on for each message it could not write."""


@contextlib.contextmanager
def _quiet_after_failure(stream: _GuardedStream) -> Iterator[None]:
    """Drop the writer's per-message warnings once a write has failed: the failure is
    reported once, as an :class:`OutputWriteError`, not as thousands of warnings."""

    def keep(record: logging.LogRecord) -> bool:
        return stream.error is None

    logger = logging.getLogger(WRITER_LOGGER)
    logger.addFilter(keep)
    try:
        yield
    finally:
        logger.removeFilter(keep)


def _write_stream(
    stream: _GuardedStream,
    model: mujoco.MjModel,
    recording: Recording,
    metrics: dict | None = None,
    metadata: dict[str, str] | None = None,
    topics: Mapping[str, Sequence[tuple[float, bytes]]] | None = None,
    field=None,
) -> None:
    """Write the log to an open, seekable binary stream (all of the encoding; no file handling).

    Raises:
        InvalidArgumentError: If ``metrics`` holds NaN or Infinity (checked before writing).
    """
    fg = foxglove_sdk()
    from foxglove.mcap import MCAPCompression, MCAPWriteOptions

    rec = recording.view()
    metrics_payload = json_bytes(metrics or {}, "metrics")
    encoder = TickEncoder(model)
    start = float(rec.time[0]) if rec.count else 0.0
    end = float(rec.time[rec.count - 1]) if rec.count else start
    context = fg.Context()  # its own, so nothing else logged in the process lands in this file
    # LZ4: a third of zstd's cost here for files about 1.5x larger.
    options = MCAPWriteOptions(compression=MCAPCompression.Lz4, profile="")
    writer = fg.open_mcap(stream, context=context, writer_options=options)
    channels: dict = {}
    try:
        channels = open_channels(context)
        if metadata:
            writer.write_metadata("run", {k: str(v) for k, v in metadata.items()})
        nanos, per_topic = encoder.ticks(rec)
        logs = [channels[topic].base.log for topic, _ in per_topic]  # the Rust call, skipping a type dispatch
        payloads = [p for _, p in per_topic]
        log_event = channels["/events"].base.log
        events = [(t, log_event, TickEncoder.event(text)) for t, text in event_order(rec.events)]
        if topics:
            events = sorted(events + _timed(context, channels, topics), key=lambda e: e[0])  # stable: events first at a time
        start_ns = time_ns(start)
        early = bisect.bisect_left(events, start_ns, key=lambda e: e[0])  # before the first tick: before the scene too
        for t, log, payload in events[:early]:
            log(payload, t)
        for topic, payload in encoder.once(start, field):
            channels[topic].log(payload, log_time=start_ns)
        first = 0
        for t, log, payload in events[early:]:
            # The ticks up to the event's time go first: at equal times, ticks before events.
            stop = bisect.bisect_right(nanos, t, lo=first)
            _log_ticks(logs, payloads, nanos, first, stop, stream)
            log(payload, t)
            first = stop
        _log_ticks(logs, payloads, nanos, first, len(nanos), stream)
        last = max(time_ns(end), events[-1][0]) if events else time_ns(end)
        channels["/metrics"].log(metrics_payload, log_time=last)
    finally:
        try:
            writer.close()
        finally:
            for channel in channels.values():
                channel.close()


def _timed(context, channels: dict, topics: Mapping[str, Sequence[tuple[float, bytes]]]) -> list[tuple[int, Callable, bytes]]:
    """The messages of topics beyond the run's, each topic a JSON channel of its own, as
    (log time [ns], the channel's log, payload)."""
    fg = foxglove_sdk()
    name, encoding, data = JSON_SCHEMA
    out = []
    for topic, messages in topics.items():
        if topic in channels:
            raise InvalidArgumentError(f"topic {topic} is one of the run's own; extra topics must not be: {', '.join(channels)}")
        channels[topic] = fg.Channel(topic, schema=fg.Schema(name=name, encoding=encoding, data=data), message_encoding="json", context=context)
        log = channels[topic].base.log
        out += [(time_ns(t), log, payload) for t, payload in messages]
    return out


def write_log(
    path: str | Path | PendingFile,
    model: mujoco.MjModel,
    recording: Recording,
    metrics: dict | None = None,
    metadata: dict[str, str] | None = None,
    topics: Mapping[str, Sequence[tuple[float, bytes]]] | None = None,
    field=None,
) -> Path:
    """Write ``recording`` to an MCAP file at ``path`` (parent folders are created).

    The file appears at ``path`` only when finished, from a temporary file of this writer's
    own, never over an existing file; SIGINT/SIGTERM wait until it is done.

    Args:
        path: Destination, or a :class:`bravo_sim.runtime.outputs.PendingFile` reserved earlier.
        topics: JSON topics beyond the run's (a served session's ``/protocol``): topic ->
            (time [s], JSON payload) messages, written in log-time order with the events
            (None: none; a run's log is the same bytes either way).
        field: The current field the run was in, if not uniform: its arrows join ``/scene``.

    Returns:
        The path written.

    Raises:
        OutputPathError: ``path`` cannot be written or exists already.
        OutputWriteError: Writing failed (no space left on the device, an I/O error); nothing
            is left of the file.
    """
    pending = path if isinstance(path, PendingFile) else PendingFile(path, "log")
    guarded = None
    try:
        with interrupts.deferred(), pending.open() as stream:
            guarded = _GuardedStream(stream)
            with _quiet_after_failure(guarded):
                _write_stream(guarded, model, recording, metrics, metadata, topics, field)
            stream.flush()
            os.fsync(stream.fileno())
        return pending.publish()
    except (OSError, RuntimeError) as exc:
        # foxglove-sdk raises RuntimeError when closing after a failed write; the cause is the OSError kept.
        cause = guarded.error if guarded is not None and guarded.error is not None else exc
        if not isinstance(cause, OSError):
            raise
        raise OutputWriteError(f"cannot write {pending.what} {pending.path}: {describe(cause)}") from None
    finally:
        pending.discard()


def _open_reader(path: str | Path, stream):
    """An mcap reader of a bravo-sim log, or LogReadError naming what is wrong."""
    from mcap.reader import make_reader

    info = os.fstat(stream.fileno())
    if not stat.S_ISREG(info.st_mode):  # a device's size is 0 too: say what it is
        raise LogReadError(f"{path} is not a regular file (a device, a pipe?), not a bravo-sim log")
    if info.st_size == 0:
        raise LogReadError(f"{path} is empty, not a bravo-sim log")
    if stream.read(8) != b"\x89MCAP0\r\n":
        raise LogReadError(f"{path} is not an MCAP file (no MCAP magic at its start)")
    stream.seek(0)
    return make_reader(stream)


def _reading(path: str | Path):
    """Context for reading: mcap's own exceptions become one LogReadError."""
    import contextlib

    @contextlib.contextmanager
    def guard():
        try:
            yield
        except LogReadError:
            raise
        except FileNotFoundError:
            raise LogReadError(f"no log at {path}") from None
        except IsADirectoryError:
            raise LogReadError(f"{path} is a directory, not a log") from None
        except Exception as exc:  # the mcap library raises many types for a damaged file
            raise LogReadError(f"{path} is not a readable bravo-sim log (truncated or damaged?): {type(exc).__name__}: {exc}") from None

    return guard()


def read_metadata(path: str | Path) -> dict[str, str]:
    """The ``run`` metadata of a bravo-sim log (scenario, config, ...).

    Raises:
        LogReadError: Not a readable MCAP file, or not written by bravo-sim.
    """
    with _reading(path), open(path, "rb") as stream:
        reader = _open_reader(path, stream)
        for record in reader.iter_metadata():
            if record.name == "run":
                return dict(record.metadata)
    raise LogReadError(f"{path} has no bravo-sim run metadata: not a bravo-sim log")


def read_log(path: str | Path, handle: Callable[[str, float, object], None]) -> None:
    """Read a bravo-sim log back, decoding protobuf and JSON.

    Args:
        path: The MCAP file.
        handle: Called with (topic, time [s], decoded message or dict) for every message.

    Raises:
        LogReadError: Empty, truncated, damaged or not MCAP (errors raised by ``handle``
            itself pass through).
    """
    from mcap_protobuf.decoder import DecoderFactory

    factory = DecoderFactory()
    decoders: dict[int, Callable[[bytes], object]] = {}
    messages = []
    with _reading(path), open(path, "rb") as stream:
        reader = _open_reader(path, stream)
        for schema, channel, message in reader.iter_messages():
            t = message.log_time * 1e-9
            if channel.message_encoding == "json":
                messages.append((channel.topic, t, json.loads(message.data)))
                continue
            if channel.id not in decoders:
                decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
            messages.append((channel.topic, t, decoders[channel.id](message.data)))
    for topic, t, decoded in messages:  # outside the guard: the handler's own errors are its own
        handle(topic, t, decoded)
