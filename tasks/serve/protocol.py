"""The protocol's answers: what each packet the arm receives does, and what it sends back.

A packet for an actuator (device IDs 0x01 jaws .. 0x07 base rotation) or for all of them (0xFF:
each answers for itself) is either a request (REQUEST: one reply packet per readable packet ID
asked, from the latest state snapshot), a heartbeat setting (HEARTBEAT_SET, _FREQUENCY: this
client's, see :mod:`~bravo_sim.tasks.serve.heartbeat`) or a command (MODE, POSITION, VELOCITY,
CURRENT, RELATIVE_POSITION, INDEXED_POSITION, TORQUE on the MKII, the limits), checked here and
queued for the physics (INDEXED_POSITION: :meth:`~bravo_sim.controllers.servo.ServoBank.set_indexed_position`,
read back as :func:`indexed`). Setting a value sends no reply, as on the real arm; a value is read
back with REQUEST.

What the real arm does not answer gets no answer here either, and is counted
(:class:`Counters`): an unknown device or packet ID, a packet this simulation does not act on,
data of the wrong length. A command whose value is not finite, absurd (beyond
:data:`ABSURD_FACTOR` times the factory limit) or, for a position, outside the device's
position limits (the protocol ignores those, Reach protocol Table 10) is refused and counted: the
arm does not move. Within the absurd bound, a velocity or current beyond its limit is clamped
by the servo (Tables 9 and 12).

KM_END_POS (set, or read with REQUEST), KM_END_VEL and KM_END_VEL_LOCAL to the base computer
(0x0E) move the end effector: see :mod:`~bravo_sim.tasks.serve.kinematic` for their frames, units
and assumptions. The F/T sensor (0x0D) is read, and tared, by ATI_FT_READING (Table 36).

Identity and health are simulated, constant and plausible, and say so: see :data:`IDENTITY`.
"""

from __future__ import annotations

import math
import struct
from collections import Counter
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field

import numpy as np

from bravo_sim.controllers.servo_limits import TURN
from bravo_sim.reach.codec import Packet
from bravo_sim.reach.ids import DeviceID, Mode, PacketID
from bravo_sim.tasks.serve.shared import Command, CommandQueue, Record, Snapshot
from bravo_sim.tasks.serve.heartbeat import SLOTS, Heartbeats
from bravo_sim.tasks.serve.kinematic import PoseSolver
from bravo_sim.tasks.serve.session_log import ProtocolLog

DEVICES = 7
"""The Bravo 7's actuators: device IDs 0x01 (jaws) .. 0x07 (base rotation), index = ID - 1."""
ALL = int(DeviceID.ALL_JOINTS)
FORCE_TORQUE = int(DeviceID.FORCE_TORQUE_SENSOR)
"""The device (0x0D) that answers ATI_FT_READING, on an arm with the sensor (Reach protocol
Table 36: "If a force torque sensor is not attached to the system, no information will be returned")."""
COMPUTE = int(DeviceID.COMPUTE)
"""The base computer: the end-effector packets go to it (:mod:`~bravo_sim.tasks.serve.kinematic`)."""
_POSE = _TARE = struct.Struct("<6f")

ABSURD_FACTOR = 10.0
"""A setpoint beyond this many times its factory limit is refused as absurd, not clamped [A]:
no client means it, and a float's garbage (1e30) must not become a full-speed command."""


@dataclass(frozen=True)
class Identity:
    """What the simulated devices say of themselves (constant; every value simulated).

    Attributes:
        serial_number: SERIAL_NUMBER of device k is this + k (a float, [L] in
            :mod:`bravo_sim.reach.ids`): 990001.. marks a simulated arm [A].
        model_number: MODEL_NUMBER, 7.0: a Bravo 7 [A].
        software_version: SOFTWARE_VERSION bytes [major, sub-major, minor]: bravo-sim's version.
        temperature: TEMPERATURE [deg C]: 14, within the 12-16 deg C of smolt tanks [A]; constant
            (no motor heating is modelled).
        voltage: VOLTAGE [V]: a steady 24 V supply [A] (no source gives the Bravo's bus voltage).
        humidity: INTERNAL_HUMIDITY [%]: 20, a dry, sealed housing [A].
        pressure: INTERNAL_PRESSURE [bar]: 1.0, the housing at atmospheric pressure [A].
    """

    serial_number: float = 990000.0
    model_number: float = 7.0
    software_version: tuple[int, int, int] = (0, 1, 0)
    temperature: float = 14.0
    voltage: float = 24.0
    humidity: float = 20.0
    pressure: float = 1.0


IDENTITY = Identity()

LAYOUT = {
    "time": 1,  # [s] simulated
    "position": DEVICES,  # [rad]; the jaws [mm]
    "velocity": DEVICES,  # [rad/s]; the jaws [mm/s]
    "current": DEVICES,  # [mA]
    "torque": DEVICES,  # [N m] the motor's (the jaws: at the fingers)
    "mode": DEVICES,  # Mode values
    "limits": (DEVICES, 6),  # position max, min; velocity max, min; current max, min (device units)
    "status": DEVICES,  # HardwareFlag bits
    "force_torque": 6,  # [N, N m] the F/T sensor's [FX, FY, FZ, TX, TY, TZ] in its frame (zeros: no sensor), untared
    "index": DEVICES,  # the position index (the servo's) in the position's units
}
"""The snapshot the physics publishes and the protocol reads (:mod:`~bravo_sim.tasks.serve.shared`)."""

_F = struct.Struct("<f")
_FF = struct.Struct("<2f")


@dataclass
class Counters:
    """What the protocol met (written by the I/O thread only).

    Attributes:
        packets: Packets received whole (CRC and length right).
        replies: Reply packets built (heartbeats not included).
        heartbeats: Heartbeat packets built.
        commands: Commands queued for the physics.
        ignored: Packets not acted on, by reason ("unknown device", "unknown packet",
            "not simulated", "bad length", "read only"...).
        refused: Commands refused, by reason ("not finite", "absurd", "outside limits",
            "unknown mode", "bad limits").
    """

    packets: int = 0
    replies: int = 0
    heartbeats: int = 0
    commands: int = 0
    ignored: Counter = field(default_factory=Counter)
    refused: Counter = field(default_factory=Counter)


def indexed(record: Record, k: int) -> float:
    """Device index ``k``'s INDEXED_POSITION reading: its position less the index captured on
    entering mode INDEXED_RELATIVE_POSITION (the servo's), a joint's wrapped to [0, 2 pi) [rad]
    (Reach protocol Table 11), the jaws' (``k`` 0) as it is [mm] [A] (a travel, not an angle)."""
    offset = float(record.position[k] - record.index[k])
    return offset if k == 0 else offset % TURN


READINGS: dict[int, Callable[[Record, int, Identity], bytes]] = {
    PacketID.MODE: lambda r, k, i: bytes([int(r.mode[k])]),
    PacketID.POSITION: lambda r, k, i: _F.pack(r.position[k]),
    PacketID.INDEXED_POSITION: lambda r, k, i: _F.pack(indexed(r, k)),
    PacketID.VELOCITY: lambda r, k, i: _F.pack(r.velocity[k]),
    PacketID.CURRENT: lambda r, k, i: _F.pack(r.current[k]),
    PacketID.TORQUE: lambda r, k, i: _F.pack(r.torque[k]),
    PacketID.POSITION_LIMITS: lambda r, k, i: _FF.pack(*r.limits[k, 0:2]),
    PacketID.VELOCITY_LIMITS: lambda r, k, i: _FF.pack(*r.limits[k, 2:4]),
    PacketID.CURRENT_LIMITS: lambda r, k, i: _FF.pack(*r.limits[k, 4:6]),
    PacketID.HARDWARE_STATUS: lambda r, k, i: int(r.status[k]).to_bytes(4, "big"),
    PacketID.SERIAL_NUMBER: lambda r, k, i: _F.pack(i.serial_number + k + 1),
    PacketID.MODEL_NUMBER: lambda r, k, i: _F.pack(i.model_number),
    PacketID.SOFTWARE_VERSION: lambda r, k, i: bytes(i.software_version),
    PacketID.TEMPERATURE: lambda r, k, i: _F.pack(i.temperature),
    PacketID.VOLTAGE: lambda r, k, i: _F.pack(i.voltage),
    PacketID.INTERNAL_HUMIDITY: lambda r, k, i: _F.pack(i.humidity),
    PacketID.INTERNAL_PRESSURE: lambda r, k, i: _F.pack(i.pressure),
    PacketID.DEVICE_ID: lambda r, k, i: bytes([k + 1]),
}
"""Each readable packet (besides the client's own heartbeat settings) of device index k."""

SETPOINTS = {PacketID.POSITION: "position", PacketID.VELOCITY: "velocity", PacketID.CURRENT: "current",
             PacketID.RELATIVE_POSITION: "relative_position", PacketID.INDEXED_POSITION: "indexed_position",
             PacketID.TORQUE: "torque"}
LIMITS = {PacketID.POSITION_LIMITS: (0, "position_limits"), PacketID.VELOCITY_LIMITS: (2, "velocity_limits"),
          PacketID.CURRENT_LIMITS: (4, "current_limits")}
END_EFFECTOR = {PacketID.KM_END_POS: "end_pose", PacketID.KM_END_VEL: "end_velocity",
                PacketID.KM_END_VEL_LOCAL: "end_velocity_local"}
"""What the base computer does with each end-effector command."""
KNOWN = frozenset(int(p) for p in PacketID)
"""Every packet ID the protocol defines."""
READ_ONLY = frozenset(READINGS) - {PacketID.MODE, *SETPOINTS, *LIMITS}
"""Sent to the arm, these are ignored ("Transmit: command will be ignored", Reach protocol 5.5)."""


class Protocol:
    """The arm's side of the protocol, for every client.

    Args:
        snapshot: The state the physics publishes (:data:`LAYOUT`).
        commands: Where commands go.
        heartbeats: The clients' heartbeat settings.
        factory_limits: Per device (7, 6), as :data:`LAYOUT`'s ``limits``: the absurd bound is
            :data:`ABSURD_FACTOR` times their magnitude.
        factory_torques: Per device (7,) [N m], the largest torque (the absurd bound of a TORQUE
            setpoint alike).
        modes: The mode values the servo acts on; any other is refused.
        identity: What the devices say of themselves.
        log: Where what the protocol did is noted (the session log's ``/protocol``), or None.
        force_torque: The arm has the F/T sensor: device 0x0D answers a REQUEST of ATI_FT_READING.
        end_pose: KM_END_POS's solver (None: the base computer, 0x0E, is not served).
    """

    def __init__(self, snapshot: Snapshot, commands: CommandQueue, heartbeats: Heartbeats, factory_limits, factory_torques,
                 modes: Sequence[int], identity: Identity = IDENTITY, log: ProtocolLog | None = None, force_torque: bool = False,
                 end_pose: PoseSolver | None = None):
        self.force_torque = force_torque
        self.end_pose = end_pose
        self.snapshot, self.commands, self.heartbeats, self.identity, self.log = snapshot, commands, heartbeats, identity, log
        self.outcome = ""
        """What became of the last packet: ``queued``, ``refused: ...``, ``ignored: ...``, ``set``."""
        self.modes = frozenset(int(m) for m in modes)
        self.absurd = [[ABSURD_FACTOR * max(abs(float(a)), abs(float(b))) for a, b in zip(row[0::2], row[1::2])]
                       + [ABSURD_FACTOR * float(torque)] for row, torque in zip(factory_limits, factory_torques)]
        """Per device: position, velocity, current, torque."""
        self.counters = Counters()
        self._state = snapshot.record()
        self._tare = np.zeros(6)
        """[N, N m] The F/T reading at the last tare (the I/O thread's)."""

    def respond(self, client: Hashable, packet: Packet, now: float) -> list[Packet]:
        """The replies to ``packet`` from ``client`` (empty for a command or what is ignored)."""
        self.counters.packets += 1
        self.outcome = "set"
        replies = self._answer(client, packet, now)
        log = self.log
        if log is not None:
            if packet.packet_id == PacketID.REQUEST and not self.outcome.startswith("ignored"):
                log.count(client, "requests")
                log.count(client, "replies", len(replies))
            else:
                name = PacketID(packet.packet_id).name if packet.packet_id in KNOWN else f"0x{packet.packet_id:02X}"
                log.note(client, device=packet.device_id, packet=name, data=packet.data.hex(), result=self.outcome)
        return replies

    def _answer(self, client: Hashable, packet: Packet, now: float) -> list[Packet]:
        device, pid, data = int(packet.device_id), int(packet.packet_id), bytes(packet.data)
        if device == COMPUTE and self.end_pose is not None:
            return self._end_effector(pid, data)
        if device == ALL:
            targets = range(DEVICES)
        elif 1 <= device <= DEVICES:
            targets = (device - 1,)
        elif device == FORCE_TORQUE and self.force_torque:
            return self._force_torque(pid, data)
        else:
            return self._ignore("unknown device")
        if pid == PacketID.REQUEST:
            return self._request(client, targets, data)
        if pid == PacketID.HEARTBEAT_SET or pid == PacketID.HEARTBEAT_FREQUENCY:
            self._heartbeat(client, targets, pid, data, now)
            return []
        if pid == PacketID.MODE or pid in SETPOINTS or pid in LIMITS:
            self._command(targets, pid, data)
            return []
        return self._ignore("read only" if pid in READ_ONLY else "not simulated" if pid in KNOWN else "unknown packet")

    def _end_effector(self, pid: int, data: bytes) -> list[Packet]:
        """The base computer's KM_END_POS (set: to the IK's thread; or read), KM_END_VEL and KM_END_VEL_LOCAL."""
        state = self._state
        self.snapshot.read_into(state)
        if pid == PacketID.REQUEST:
            if PacketID.KM_END_POS not in data:
                return self._ignore("not readable")
            self.counters.replies += 1
            return [Packet(COMPUTE, PacketID.KM_END_POS, _POSE.pack(*self.end_pose.pose(state.position)))]
        kind = END_EFFECTOR.get(pid)
        if kind is None:
            return self._ignore("not simulated" if pid in KNOWN else "unknown packet")
        if len(data) != _POSE.size:
            return self._ignore("bad length")
        values = _POSE.unpack(data)
        if not all(math.isfinite(v) for v in values):
            self._refuse("not finite")
        elif kind == "end_pose":
            self.end_pose.submit(values, state.position.copy())
            self.outcome = "solving"
        else:
            self._queue(kind, (DEVICES - 1,), values)
        return []

    def _ignore(self, reason: str) -> list[Packet]:
        self.counters.ignored[reason] += 1
        self.outcome = f"ignored: {reason}"
        return []

    def _refuse(self, reason: str, n: int = 1) -> None:
        self.counters.refused[reason] += n
        self.outcome = f"refused: {reason}"

    def beat(self, client: Hashable, device: int, packet_ids: Sequence[int]) -> list[Packet]:
        """One heartbeat of ``device`` (its ID) for ``client``: its packets, from the latest state."""
        replies = self._replies(client, (device - 1,), packet_ids)
        self.counters.heartbeats += len(replies)
        return replies

    def _force_torque(self, pid: int, data: bytes) -> list[Packet]:
        """The F/T sensor's reading less its tare, 6 floats [FX, FY, FZ, TX, TY, TZ] [N, N m], for a
        REQUEST of ATI_FT_READING; ATI_FT_READING of six 0.0 tares it (Table 36: "send 6 x float
        (0.0) to tare the sensor readings"): the reading now becomes its zero."""
        self.snapshot.read_into(self._state)
        if pid == PacketID.ATI_FT_READING:
            if len(data) != _TARE.size or any(_TARE.unpack(data)):
                return self._ignore("bad length" if len(data) != _TARE.size else "not a tare")
            self._tare[:] = self._state.force_torque
            self.outcome = "tared"
            return []
        if pid != PacketID.REQUEST:
            return self._ignore("not simulated")
        if not 1 <= len(data) <= SLOTS or PacketID.ATI_FT_READING not in data:
            return self._ignore("not readable")
        self.counters.replies += 1
        return [Packet(FORCE_TORQUE, PacketID.ATI_FT_READING, _TARE.pack(*(self._state.force_torque - self._tare)))]

    def _request(self, client: Hashable, targets, data: bytes) -> list[Packet]:
        if not 1 <= len(data) <= SLOTS:
            return self._ignore("bad length")
        replies = self._replies(client, targets, data)
        self.counters.replies += len(replies)
        return replies

    def _replies(self, client: Hashable, targets, packet_ids) -> list[Packet]:
        state, identity, heartbeats = self._state, self.identity, self.heartbeats
        self.snapshot.read_into(state)
        out = []
        for k in targets:
            for pid in packet_ids:
                read = READINGS.get(pid)
                if read is not None:
                    out.append(Packet(k + 1, pid, read(state, k, identity)))
                elif pid == PacketID.HEARTBEAT_SET:
                    out.append(Packet(k + 1, pid, heartbeats.packets(client, k + 1)))
                elif pid == PacketID.HEARTBEAT_FREQUENCY:
                    out.append(Packet(k + 1, pid, bytes([heartbeats.frequency(client, k + 1)])))
                elif pid:
                    self.counters.ignored["not readable"] += 1
        return out

    def _heartbeat(self, client: Hashable, targets, pid: int, data: bytes, now: float) -> None:
        heartbeats = self.heartbeats
        if pid == PacketID.HEARTBEAT_SET:
            if not 1 <= len(data) <= SLOTS:
                self._ignore("bad length")
                return
            for k in targets:
                heartbeats.set_packets(client, k + 1, data, now)
            return
        if len(data) != 1:
            self._ignore("bad length")
            return
        for k in targets:
            heartbeats.set_frequency(client, k + 1, data[0], now)

    def _command(self, targets, pid: int, data: bytes) -> None:
        if pid == PacketID.MODE:
            if len(data) != 1:
                self._ignore("bad length")
            elif data[0] not in self.modes:
                self._refuse("unknown mode")
            else:
                self._queue("mode", targets, (data[0],))
            return
        if pid in SETPOINTS:
            if len(data) != 4:
                self._ignore("bad length")
                return
            (value,) = _F.unpack(data)
            self._setpoint(SETPOINTS[pid], targets, value)
            return
        if len(data) != 8:
            self._ignore("bad length")
            return
        column, kind = LIMITS[pid]
        high, low = _FF.unpack(data)
        if not (math.isfinite(high) and math.isfinite(low)):
            self._refuse("not finite")
        elif not low <= high:
            self._refuse("bad limits")
        elif any(max(abs(high), abs(low)) > self.absurd[k][column // 2] for k in targets):
            self._refuse("absurd")
        else:
            self._queue(kind, targets, (high, low))

    def _setpoint(self, kind: str, targets, value: float) -> None:
        if not math.isfinite(value):
            self._refuse("not finite")
            return
        if kind == "torque" and Mode.TORQUE not in self.modes:
            self._ignore("no torque mode on this arm")
            return
        which = {"position": 0, "relative_position": 0, "indexed_position": 0, "velocity": 1, "current": 2, "torque": 3}[kind]
        if any(abs(value) > self.absurd[k][which] for k in targets):
            self._refuse("absurd")
            return
        if kind == "position":
            state = self._state
            self.snapshot.read_into(state)
            inside = [k for k in targets if state.limits[k, 1] <= value <= state.limits[k, 0]]
            targets, outside = inside, len(targets) - len(inside)
            if outside:
                self._refuse("outside limits", outside)
                if not targets:
                    return
        self._queue(kind, targets, (value,))

    def _queue(self, kind: str, targets, values: tuple) -> None:
        if self.end_pose is not None and not kind.endswith("_limits"):
            self.end_pose.supersede()  # a pose still being solved must not override this
        for k in targets:
            self.commands.put(Command(kind, k, values))
            self.counters.commands += 1
        self.outcome = "queued" if self.outcome == "set" else f"queued; {self.outcome}"
