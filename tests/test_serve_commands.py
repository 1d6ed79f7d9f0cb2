"""``bravo-sim serve``'s further commands, each against Reach's specification: INDEXED_POSITION
(framed by pybravo, not by this project's codec), RELATIVE_POSITION, KM_END_VEL_LOCAL, a REQUEST
of every readable packet; and KM_END_POS's IK on targets far from where the arm is.

One server (the 2020 arm, the empty tank, still water) serves the wire tests in file order.
"""

from __future__ import annotations

import math
import socket
import struct
import time

import numpy as np
import pytest

from bravo_sim.reach.codec import Packet
from bravo_sim.reach.ids import Mode, PacketID
from tests.reach_client import DEVICES, UdpClient, positions, read, start_server
from tests.test_serve import COMPUTE, JOINT_TOLERANCE, SETTLE_TIMEOUT, _at_rest, _tcp

TURN = 2.0 * math.pi


@pytest.fixture(scope="module")
def server():
    served = start_server("--scenario", "empty", "--current", "0", "--duration", "300")
    yield served
    served.stop()


@pytest.fixture
def udp(server):
    client = UdpClient(server.port)
    yield client
    client.close()


class PyBravoWire:
    """A UDP client that frames and parses with pybravo's ``Packet`` (its own COBS and CRC code)."""

    def __init__(self, port: int):
        from pybravo import DeviceID, Packet as PyPacket, PacketID as PyPacketID

        self.types = PyPacket, DeviceID, PyPacketID
        self.address = ("127.0.0.1", port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(1.0)

    def send(self, device: int, packet_id: int, data: bytes) -> None:
        packet, device_id, pid = self.types
        self.sock.sendto(packet(device_id(device), pid(packet_id), data).encode(), self.address)

    def ask(self, device: int, packet_id: int) -> bytes:
        """REQUEST ``packet_id`` of ``device``: the reply's data (pybravo decodes it)."""
        self.send(device, PacketID.REQUEST, bytes([packet_id]))
        while True:
            reply = self.types[0].decode(self.sock.recv(4096))
            if reply.device_id.value == device and reply.packet_id.value == packet_id:
                return reply.data

    def close(self) -> None:
        self.sock.close()


def _settle(wire: PyBravoWire, targets: dict[int, float]) -> dict[int, float]:
    """Poll POSITION (pybravo) until each device is at its target [rad] or time is up."""
    deadline = time.monotonic() + SETTLE_TIMEOUT
    while True:
        now = {d: struct.unpack("<f", wire.ask(d, PacketID.POSITION))[0] for d in targets}
        if all(abs(now[d] - t) < JOINT_TOLERANCE for d, t in targets.items()) or time.monotonic() > deadline:
            return now
        time.sleep(0.1)


def _indexed(wire: PyBravoWire, device: int) -> float:
    return struct.unpack("<f", wire.ask(device, PacketID.INDEXED_POSITION))[0]


def test_indexed_position_moves_from_the_index_and_reads_back_wrapped(server):
    # Reach protocol Table 11: the index is captured where the joint is on entering mode 0x13; a
    # demand sets the position relative to it; read, the position relative to it in [0, 2 pi).
    wire = PyBravoWire(server.port)
    try:
        start = {d: struct.unpack("<f", wire.ask(d, PacketID.POSITION))[0] for d in (3, 7)}
        for d in (3, 7):
            wire.send(d, PacketID.MODE, bytes([Mode.INDEXED_RELATIVE_POSITION]))
        time.sleep(0.3)
        modes = [wire.ask(d, PacketID.MODE)[0] for d in (3, 7)]
        index = {d: struct.unpack("<f", wire.ask(d, PacketID.POSITION))[0] for d in (3, 7)}  # at rest where entered
        at_index = [_indexed(wire, d) for d in (3, 7)]
        for d, offset in ((3, 0.2), (7, TURN - 0.1)):  # device 7 reads -q1 (URDF sign): its turn in its own sense
            wire.send(d, PacketID.INDEXED_POSITION, struct.pack("<f", offset))
        now = _settle(wire, {3: index[3] + 0.2, 7: index[7] - 0.1})
        read_back = {d: _indexed(wire, d) for d in (3, 7)}
        wire.send(7, PacketID.INDEXED_POSITION, struct.pack("<f", read_back[7]))  # what was read: no motion
        time.sleep(0.5)
        still = struct.unpack("<f", wire.ask(7, PacketID.POSITION))[0]
    finally:
        wire.close()
    assert modes == [Mode.INDEXED_RELATIVE_POSITION] * 2
    assert all(abs(index[d] - start[d]) < 1e-3 for d in (3, 7)), (start, index)
    assert all(min(v, TURN - v) < 1e-3 for v in at_index), at_index
    assert abs(now[3] - index[3] - 0.2) < JOINT_TOLERANCE and abs(now[7] - index[7] + 0.1) < JOINT_TOLERANCE, (index, now)
    assert read_back[3] == pytest.approx(0.2, abs=JOINT_TOLERANCE) and read_back[7] == pytest.approx(TURN - 0.1, abs=JOINT_TOLERANCE)
    assert abs(still - now[7]) < 1e-3


def test_an_indexed_position_from_another_mode_starts_where_the_joint_is(server):
    # Reach's earlier SDK: "on first receiving indexed position an offset is created between the
    # indexed position demand received and the current position"; then it moves by the change.
    wire = PyBravoWire(server.port)
    try:
        wire.send(5, PacketID.MODE, bytes([Mode.POSITION]))
        time.sleep(0.3)
        start = struct.unpack("<f", wire.ask(5, PacketID.POSITION))[0]
        wire.send(5, PacketID.INDEXED_POSITION, struct.pack("<f", 1.0))
        time.sleep(0.5)
        first = struct.unpack("<f", wire.ask(5, PacketID.POSITION))[0], wire.ask(5, PacketID.MODE)[0], _indexed(wire, 5)
        wire.send(5, PacketID.INDEXED_POSITION, struct.pack("<f", 1.15))
        now = _settle(wire, {5: start + 0.15})
        wire.send(5, PacketID.INDEXED_POSITION, struct.pack("<f", 5.0))  # 1 + 4 rad: beyond q3's range on every turn
        time.sleep(0.5)
        refused = struct.unpack("<f", wire.ask(5, PacketID.POSITION))[0]
    finally:
        wire.close()
    assert abs(first[0] - start) < 1e-3 and first[1] == Mode.INDEXED_RELATIVE_POSITION and first[2] == pytest.approx(1.0, abs=1e-3)
    assert abs(now[5] - start - 0.15) < JOINT_TOLERANCE, (start, now)
    assert abs(refused - now[5]) < 1e-3


def test_relative_position_steps_from_where_the_joint_is(udp):
    start = positions(udp)
    udp.send(Packet(4, PacketID.RELATIVE_POSITION, struct.pack("<f", 0.1)))
    deadline = time.monotonic() + SETTLE_TIMEOUT
    while abs(positions(udp)[4] - start[4] - 0.1) > JOINT_TOLERANCE and time.monotonic() < deadline:
        time.sleep(0.1)
    now = positions(udp)
    assert abs(now[4] - start[4] - 0.1) < JOINT_TOLERANCE, (start, now)
    assert all(abs(now[d] - start[d]) < 1e-3 for d in DEVICES if d != 4), (start, now)


SIZES = {PacketID.MODE: 1, PacketID.VELOCITY: 4, PacketID.POSITION: 4, PacketID.CURRENT: 4, PacketID.TORQUE: 4,
         PacketID.INDEXED_POSITION: 4, PacketID.POSITION_LIMITS: 8, PacketID.VELOCITY_LIMITS: 8, PacketID.CURRENT_LIMITS: 8,
         PacketID.SERIAL_NUMBER: 4, PacketID.MODEL_NUMBER: 4, PacketID.DEVICE_ID: 1, PacketID.INTERNAL_HUMIDITY: 4,
         PacketID.TEMPERATURE: 4, PacketID.INTERNAL_PRESSURE: 4, PacketID.HARDWARE_STATUS: 4, PacketID.SOFTWARE_VERSION: 3,
         PacketID.VOLTAGE: 4, PacketID.HEARTBEAT_SET: 10, PacketID.HEARTBEAT_FREQUENCY: 1}
"""Each readable packet's data size [bytes], from the specification's tables (1 float = 4 bytes)."""


def test_every_readable_packet_is_answered_by_every_device_with_its_size(udp):
    ids = list(SIZES)
    for batch in (ids[:10], ids[10:]):  # Table 4: up to 10 packet IDs per REQUEST
        udp.send(Packet(0xFF, PacketID.REQUEST, bytes(batch)))
        replies = udp.receive(2.0, count=7 * len(batch))
        got = {(p.device_id, p.packet_id): len(p.data) for p in replies}
        assert got == {(d, pid): SIZES[pid] for d in DEVICES for pid in batch}
    assert all(p.data == bytes([p.device_id]) for p in replies if p.packet_id == PacketID.DEVICE_ID)


def test_km_end_vel_local_moves_the_tcp_along_the_tool_axis(udp):
    udp.send(*(Packet(d, PacketID.MODE, bytes([Mode.POSITION])) for d in DEVICES[1:]))
    _at_rest(udp)
    before, rotation = _tcp(udp)
    udp.send(Packet(COMPUTE, PacketID.KM_END_VEL_LOCAL, struct.pack("<6f", 20.0, 0.0, 0.0, 0.0, 0.0, 0.0)))  # [mm/s] along x
    time.sleep(1.0)
    udp.send(Packet(COMPUTE, PacketID.KM_END_VEL_LOCAL, struct.pack("<6f", *[0.0] * 6)))
    time.sleep(0.3)
    after, turned = _tcp(udp)
    udp.send(*(Packet(d, PacketID.MODE, bytes([Mode.POSITION])) for d in DEVICES[1:]))
    moved = after - before
    along = float(moved @ rotation[:, 0])  # the tool axis: the tcp frame's x (the jaws' direction)
    assert 10.0 < along < 30.0 and np.linalg.norm(moved - along * rotation[:, 0]) < 0.1 * along, (moved, rotation[:, 0])
    assert np.abs(turned - rotation).max() < 0.02  # the tool kept its orientation [rad ~ 1]


def test_km_end_pos_far_from_the_arm_is_reached_from_another_seed():
    # Targets the IK misses from the stowed pose alone (as KM_END_POS did, seeded with the joints
    # only), reached now: each solution checked by the model's own forward kinematics.
    import mujoco

    from bravo_sim.errors import UnreachableTargetError
    from bravo_sim.model import ARM_JOINTS, TCP_SITE, load_model
    from bravo_sim.planning.ik import ToolTarget
    from bravo_sim.tasks.serve.kinematic import EndPose, euler_to_matrix
    from bravo_sim.tasks.serve.units import DeviceUnits

    solver = EndPose("bravo7_2020", DeviceUnits.for_arm("bravo7_2020"))
    model = load_model(scene="arm", water=False)
    data, site = mujoco.MjData(model), model.site(TCP_SITE).id
    qpos = [model.joint(n).qposadr[0] for n in ARM_JOINTS]
    rng = np.random.default_rng(7)
    missed, reached = 0, 0
    while missed < 6:
        data.qpos[qpos] = rng.uniform(solver.lower + 0.1, solver.upper - 0.1)
        mujoco.mj_kinematics(model, data)
        position, rotation = data.site_xpos[site].copy(), data.site_xmat[site].reshape(3, 3).copy()
        yaw, pitch = math.atan2(rotation[1, 0], rotation[0, 0]), math.asin(-rotation[2, 0])
        pose = (*(1e3 * position), yaw, pitch, math.atan2(rotation[2, 1], rotation[2, 2]))
        try:
            solver.ik.solve(ToolTarget(position, euler_to_matrix(*pose[3:])), solver.stowed)
            continue  # reachable from the stowed pose already
        except UnreachableTargetError:
            missed += 1
        try:
            q = solver.joints(pose, solver.stowed)
        except UnreachableTargetError:
            continue
        data.qpos[qpos] = q
        mujoco.mj_kinematics(model, data)
        assert np.linalg.norm(data.site_xpos[site] - position) < 1e-4 and np.abs(data.site_xmat[site].reshape(3, 3) - rotation).max() < 1e-3
        assert np.all(q >= solver.lower - 1e-9) and np.all(q <= solver.upper + 1e-9)
        reached += 1
    assert reached >= 5, reached  # of the 6 the stowed seed missed


def test_km_end_pos_is_solved_off_the_protocols_thread(udp):
    # A pose out of reach costs the IK its whole budget of seeds; requests meanwhile are answered at once.
    _at_rest(udp)
    start = positions(udp)
    udp.send(Packet(COMPUTE, PacketID.KM_END_POS, struct.pack("<6f", 2000.0, 0.0, 300.0, 0.0, 0.0, 0.0)))
    waits = []
    for _ in range(20):
        began = time.perf_counter()
        assert len(positions(udp)) == 7
        waits.append(time.perf_counter() - began)
    time.sleep(0.5)
    now = positions(udp)
    assert max(waits) < 0.1, waits  # [s] a request of 7 devices, never the seeds' solves (~0.2 s all told)
    assert all(abs(now[d] - start[d]) < JOINT_TOLERANCE for d in DEVICES[1:]), (start, now)
