"""``bravo-sim serve``'s extras: the live view (``--live``) and the force/torque sensor of the
``bravo7_mk2_ft`` arm (ATI_FT_READING from device 0x0D: read, tared, the water's drag on the jaws in it),
each against its own server on loopback (the drag in process)."""

from __future__ import annotations

import json
import signal
import struct
import time

import numpy as np
import pytest

from bravo_sim.reach.codec import Packet
from bravo_sim.reach.devices import q_to_readings
from bravo_sim.reach.ids import PacketID
from tests.reach_client import DEVICES, UdpClient, positions, start_server
from tests.test_serve import JOINT_TOLERANCE


def test_live_streams_the_served_arm_to_a_websocket_client():
    # The run's live view, served from the physics thread at the log rate (every 10th 2 ms step).
    websockets_sync = pytest.importorskip("websockets.sync.client")
    from foxglove_schemas_protobuf.JointStates_pb2 import JointStates
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

    served = start_server("--live", "--port", "0", "--duration", "60")
    got: dict[str, list[bytes]] = {}
    try:
        with websockets_sync.connect(served.live, subprotocols=["foxglove.sdk.v1"], open_timeout=10) as ws:
            ws.recv(timeout=10)  # serverInfo
            advertise = json.loads(ws.recv(timeout=10))
            channels = {c["id"]: c["topic"] for c in advertise["channels"]}
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": i, "channelId": i} for i in channels]}))
            client = UdpClient(served.port)
            try:
                reported = positions(client)
            finally:
                client.close()
            window = 2.0  # [s] of wall time at real-time pace: ~100 ticks
            deadline = time.monotonic() + window
            while time.monotonic() < deadline:
                try:
                    frame = ws.recv(timeout=1.0)
                except TimeoutError:
                    continue
                if isinstance(frame, bytes) and frame[0] == 1:  # opcode 1: message data
                    subscription, _ = struct.unpack_from("<IQ", frame, 1)
                    got.setdefault(channels[subscription], []).append(frame[13:])
        code, err = served.stop()
    finally:
        if served.process.poll() is None:
            served.process.kill()
            served.process.wait()
    assert code == 128 + signal.SIGINT, err
    assert {e.id for e in SceneUpdate.FromString(got["/scene"][0]).entities} >= {"body/link2", "body/world"}
    # 50 Hz ticks for 2 s; a busy machine's scheduling may cost some, never half.
    assert len(got["/joints/actual"]) >= 0.5 * window * 50, len(got["/joints/actual"])
    joints = JointStates.FromString(got["/joints/actual"][-1]).joints
    q = np.array([j.position for j in joints])
    assert len(q) == 6 and np.all(np.isfinite(q))
    # The arm at rest in standby: the view's joints are the ones the protocol reports.
    readings = q_to_readings(None, np.r_[q, 0.0])
    assert np.allclose(readings[1:], [reported[d] for d in range(2, 8)], atol=JOINT_TOLERANCE)


FT_FORCE_TOLERANCE, FT_TORQUE_TOLERANCE = 0.01, 1e-3
"""[N], [N m] The reading of the arm holding still against the hand balance: float32 on the wire
(~1e-6 relative) and the servos' residual motion (the hold settles to ~1e-9 rad/s) are far below."""


def test_the_ft_sensor_balances_what_hangs_beyond_it_and_other_arms_have_none():
    import mujoco

    import bravo_sim
    from bravo_sim.arm import parameters as p
    from bravo_sim.arm.arms import arm_parameters
    from bravo_sim.reach.devices import readings_to_q

    request = Packet(0x0D, PacketID.REQUEST, bytes([PacketID.ATI_FT_READING]))
    served = start_server("--arm", "bravo7_mk2_ft", "--current", "0", "--scenario", "empty", "--duration", "60")
    try:
        client = UdpClient(served.port)
        time.sleep(2.0)  # the servos' hold settles
        client.send(request)
        replies = [r for r in client.receive(2.0, count=1) if r.packet_id == PacketID.ATI_FT_READING]
        reported = positions(client)
        client.close()
        tared = _tare_with_pybravo(served.port)
        mk2 = start_server("--arm", "bravo7_mk2", "--duration", "60")
        try:
            other = UdpClient(mk2.port)
            other.send(request)
            assert other.receive(1.0) == []  # as a real arm without the sensor
            other.close()
        finally:
            mk2.stop()
    finally:
        served.stop()
    assert len(replies) == 1 and replies[0].device_id == 0x0D
    reading = np.array(struct.unpack("<6f", replies[0].data))
    # By hand: the jaws (entry 7, palm and closed fingers) hang from the sensor at the flange;
    # link 6 holds their weight minus their buoyancy, and the moment of both about the sensor.
    jaws = arm_parameters("bravo7_mk2_ft").link_table[7]
    weight, buoyancy = jaws.mass * p.GRAVITY, p.WATER_DENSITY * jaws.volume * p.GRAVITY  # [N]
    model = bravo_sim.load_model(arm="bravo7_mk2_ft")
    data = mujoco.MjData(model)
    data.qpos[:6] = readings_to_q("bravo7_mk2_ft", [reported[d] for d in DEVICES])[:6]
    mujoco.mj_kinematics(model, data)
    site, body = model.site("ft_sensor").id, model.body("jaws").id
    frame, rotation = data.site_xmat[site].reshape(3, 3), data.xmat[body].reshape(3, 3)
    up = np.array([0.0, 0.0, 1.0])
    com, cob = (rotation @ np.array(jaws.com), rotation @ np.array(jaws.cob))  # [m] from the flange (the jaws' origin)
    support_force = (weight - buoyancy) * up
    support_torque = -(np.cross(com, -weight * up) + np.cross(cob, buoyancy * up))
    assert np.allclose(reading[:3], frame.T @ support_force, atol=FT_FORCE_TOLERANCE), (reading, frame.T @ support_force)
    assert np.allclose(reading[3:], frame.T @ support_torque, atol=FT_TORQUE_TOLERANCE), (reading, frame.T @ support_torque)
    assert abs(np.linalg.norm(reading[:3]) - (0.64 - 0.16) * 9.81) < FT_FORCE_TOLERANCE  # 0.64 kg, 0.16 L: [K2] Tables 3, 5
    # Table 36: "send 6 x float (0.0) to tare the sensor readings": the reading then starts from zero.
    zeroed, after_other, turned = tared
    assert np.abs(zeroed).max() < 1e-3 and np.abs(after_other).max() < 1e-3, tared  # six non-zeros are no tare
    assert np.linalg.norm(turned[:3]) > 0.5, turned  # [N] the wrist turned: the weight's direction changed, a tare is no freeze


def _tare_with_pybravo(port: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tare device 0x0D and read it back (pybravo's framing), send a non-tare, then turn the wrist
    by 1 rad and read again: the three readings."""
    from tests.test_serve_commands import PyBravoWire

    wire = PyBravoWire(port)
    try:
        wire.send(0x0D, PacketID.ATI_FT_READING, struct.pack("<6f", *[0.0] * 6))
        time.sleep(0.05)
        zeroed = np.array(struct.unpack("<6f", wire.ask(0x0D, PacketID.ATI_FT_READING)))
        wire.send(0x0D, PacketID.ATI_FT_READING, struct.pack("<6f", *[1.0] * 6))
        time.sleep(0.05)
        after_other = np.array(struct.unpack("<6f", wire.ask(0x0D, PacketID.ATI_FT_READING)))
        wrist = struct.unpack("<f", wire.ask(0x02, PacketID.POSITION))[0]
        wire.send(0x02, PacketID.POSITION, struct.pack("<f", wrist + 1.0 if wrist < 3.0 else wrist - 1.0))
        time.sleep(1.0)
        turned = np.array(struct.unpack("<6f", wire.ask(0x0D, PacketID.ATI_FT_READING)))
    finally:
        wire.close()
    return zeroed, after_other, turned


def _water_on_the_jaws(model, data, site: int, root: int) -> np.ndarray:
    """The water's wrench on the bodies beyond the sensor, [F, T about the site] (6,) [N, N m] in the
    world frame, by hand: the ellipsoid fluid formulas written out in numpy
    (:mod:`bravo_sim.water.ellipsoid_fluid`) geom by geom, and each carrier's lift, gravcomp m g at its
    centre of mass (MuJoCo's gravcomp)."""
    import mujoco

    from bravo_sim.water.ellipsoid_fluid import FluidCoefficients, ellipsoid_fluid_wrench

    def beyond(body: int) -> bool:
        while body > 0 and body != root:
            body = int(model.body_parentid[body])
        return body == root

    total, velocity = np.zeros(6), np.zeros(6)
    for g in range(model.ngeom):
        fluid = model.geom_fluid[g]
        if fluid[0] == 0 or not beyond(int(model.geom_bodyid[g])):
            continue
        size = model.geom_size[g]
        semi = {int(mujoco.mjtGeom.mjGEOM_SPHERE): np.full(3, size[0]),
                int(mujoco.mjtGeom.mjGEOM_CYLINDER): np.array([size[0], size[0], size[1]])}[int(model.geom_type[g])]
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_GEOM, g, velocity, 1)
        rotation = data.geom_xmat[g].reshape(3, 3)
        force, torque = ellipsoid_fluid_wrench(semi, FluidCoefficients(*fluid[1:6]), velocity[3:] - rotation.T @ model.opt.wind,
                                               velocity[:3], model.opt.density, model.opt.viscosity, fluid[6:9], fluid[9:12])
        total[:3] += rotation @ force
        total[3:] += rotation @ torque + np.cross(data.geom_xpos[g] - data.site_xpos[site], rotation @ force)
    for b in range(model.nbody):
        if beyond(b) and model.body_gravcomp[b] > 0:
            lift = -model.body_gravcomp[b] * model.body_mass[b] * model.opt.gravity
            total[:3] += lift
            total[3:] += np.cross(data.xipos[b] - data.site_xpos[site], lift)
    return total


def test_the_ft_reading_holds_the_waters_drag_on_the_jaws():
    # Held in a 0.3 m/s current, the sensor feels the drag on the jaws and fingers (MuJoCo's
    # passive forces, which its force/torque sensors leave out) beside what it feels in still water.
    import mujoco

    from bravo_sim.tasks.serve.options import ServeOptions
    from bravo_sim.tasks.serve.plant import build_plant

    readings, waters = [], []
    for current in (0.0, 0.3):
        plant = build_plant(ServeOptions(arm="bravo7_mk2_ft", scene="empty", current=current))
        model, data, sensor = plant.model, plant.data, plant.force_torque
        for _ in range(1000):  # 2 s: the servos' hold settles (to ~1e-9 rad/s)
            plant.step()
            mujoco.mj_step(model, data)
        mujoco.mj_forward(model, data)  # sensors, fingers and bodies at one state
        sensor.update()
        water = _water_on_the_jaws(model, data, sensor.site, sensor.root)
        frame = data.site_xmat[sensor.site].reshape(3, 3)
        raw = data.sensordata[model.sensor("ft_force").adr[0]:][:3], data.sensordata[model.sensor("ft_torque").adr[0]:][:3]
        # The reading is MuJoCo's sensors less the water's wrench, in the sensor's frame.
        assert np.allclose(sensor.reading[:3], raw[0] - frame.T @ water[:3], atol=1e-9), (sensor.reading, water)
        assert np.allclose(sensor.reading[3:], raw[1] - frame.T @ water[3:], atol=1e-9), (sensor.reading, water)
        readings.append(sensor.reading.copy())
        waters.append(np.r_[frame.T @ water[:3], frame.T @ water[3:]])  # in the sensor's frame
    change, drag = readings[1] - readings[0], waters[1] - waters[0]  # the lift is the same in both: the drag is left
    # The arm held still: the current changes the reading by minus the drag (link 6 need not hold what the water pushes).
    assert np.linalg.norm(drag[:3]) > 0.15, drag  # [N] ~ 1/2 rho C_D D L U^2 on the jaws: a quarter newton
    assert np.allclose(change, -drag, atol=0.03 * np.linalg.norm(drag[:3])), (change, drag)


@pytest.mark.slow
def test_the_served_arm_stands_in_the_tank_s_flow_and_logs_it_at_the_tcp(tmp_path):
    import subprocess
    import sys

    import mujoco

    import bravo_sim
    from tests.mcap_file_order import assert_in_log_time_order

    log = tmp_path / "field.mcap"
    served = start_server("--scenario", "empty", "--current-field", "ras", "--current", "0.3", "--duration", "3", "--log", str(log))
    client = UdpClient(served.port)
    try:
        before = positions(client)
        time.sleep(1.5)
        after = positions(client)
    finally:
        client.close()
    code, err = served.wait(timeout=60)
    assert code == 0, err
    assert [after[d] for d in DEVICES] == pytest.approx([before[d] for d in DEVICES], abs=JOINT_TOLERANCE)  # held in the flow
    model = bravo_sim.load_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stowed").id)
    mujoco.mj_kinematics(model, data)
    expected = bravo_sim.current_field("ras", speed=0.3).velocity(data.site_xpos[model.site("tcp").id])[0]
    flows = [json.loads(payload)["velocity"] for topic, _, payload in assert_in_log_time_order(log) if topic == "/current"]
    assert len(flows) > 50
    np.testing.assert_allclose(flows[-1], expected, atol=2e-3)  # the field at the held tcp, not the wall speed
    assert abs(np.linalg.norm(expected) - 0.3) > 0.02
    for argv, message in ((["--current-field", "grid"], "--field-file"),  (["--current-field", "grid", "--field-file", str(tmp_path / "none.csv")], "no such file")):
        result = subprocess.run([sys.executable, "-m", "bravo_sim.tasks.cli.main", "serve", "--udp", "127.0.0.1:0", *argv],
                                capture_output=True, text=True, timeout=60)
        assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1, result.stderr
        assert message is None or message in result.stderr, result.stderr
