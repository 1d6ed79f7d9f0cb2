"""The servo bank: each joint's servo as Reach's actuator runs it (controllers/servo.py).

References: hand calculations of a trapezoid's and a triangle's minimum time, finite differences
of the sampled reference against the limits, the torque constant sheet by hand, Reach's protocol
specification for what each mode does with a command, and the plant itself in closed loop.
"""

import math

import mujoco
import numpy as np
import pytest

import bravo_sim
from bravo_sim import InvalidArgumentError, UnknownNameError
from bravo_sim.controllers.factory import make_controller
from bravo_sim.controllers.models import controller_model
from bravo_sim.controllers.servo import ServoBank
from bravo_sim.controllers.servo_drive import drive
from bravo_sim.controllers.servo_limits import (
    DEVICE_IDS, JAWS, JawServo, Mode, ServoLimits, device_index, jaw_opening, jaw_travel)
from bravo_sim.controllers.servo_profile import Move, Moves
from tests.conftest import ARMS_UNDER_TEST

DT = 0.002
READY = (-math.pi, 2.4, 0.6, 0.0, 0.6, 0.0)
"""[rad] The 2020 arm's ready pose, inside every range."""


def bank(arm="bravo7_2020", q=READY, jaw=0.0) -> ServoBank:
    return ServoBank(ServoLimits.for_arm(arm), JawServo(kp=20.0, opening=(0.0, 0.5)), q, jaw)


def run(servos: ServoBank, steps: int, q=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Step the bank against a plant that follows its reference exactly (or sits at ``q``):
    the reference (q, qd, qdd) and the jaw command at every step."""
    out = np.zeros((steps, 6)), np.zeros((steps, 6)), np.zeros((steps, 6)), np.zeros(steps)
    measured, velocity, opening = np.array(servos.q_ref), np.zeros(6), servos.jaw_command[0]
    for k in range(steps):
        servos.step(measured if q is None else np.asarray(q, float), velocity, opening, DT)
        out[0][k], out[1][k], out[2][k], out[3][k] = servos.q_ref, servos.qd_ref, servos.qdd_ref, servos.jaw_command[0]
        measured, velocity, opening = servos.q_ref.copy(), servos.qd_ref.copy(), servos.jaw_command[0]
    return out


def assert_within_limits(q_ref, v_max, a_max):
    """Finite differences of the sampled reference within the limits: the mean velocity over a
    step, and the second difference (the mean acceleration over two steps)."""
    velocity = np.diff(q_ref, axis=0) / DT
    acceleration = np.diff(q_ref, 2, axis=0) / DT**2
    assert np.all(np.abs(velocity) <= v_max * (1 + 1e-9)), np.abs(velocity).max(axis=0)
    assert np.all(np.abs(acceleration) <= a_max * (1 + 1e-6) + 1e-9), np.abs(acceleration).max(axis=0)


# ---- the profile ---------------------------------------------------------------------


def test_a_trapezoid_and_a_triangle_arrive_in_the_minimum_time_by_hand():
    servos = bank()
    servos.set_limits("velocity", 2, -0.3, 0.3)
    servos.set_position(2, 0.6 + 0.6)  # q3: 0.6 rad at 0.3 rad/s, a = 0.392 rad/s^2 (MoveIt's)
    servos.set_position(1, 2.4 - 0.2)  # q2: 0.2 rad back, a = 0.294: the peak sqrt(a D) = 0.24 < 1.57
    trapezoid = 0.6 / 0.3 + 0.3 / 0.392  # D / v + v / a = 2.7653 s
    triangle = 2.0 * math.sqrt(0.2 / 0.294)  # 2 sqrt(D / a) = 1.6496 s
    q, qd, _, _ = run(servos, 1500)
    for joint, target, minimum in ((2, 0.6 + 0.6, trapezoid), (1, 2.4 - 0.2, triangle)):
        arrived = np.flatnonzero((q[:, joint] == target) & (qd[:, joint] == 0.0))
        first = arrived[0]
        assert np.all(np.diff(arrived) == 1)  # and stays
        assert (first - 1) * DT < minimum <= first * DT, (joint, first * DT, minimum)
    assert servos._moves.moves[2].end == pytest.approx(trapezoid, abs=1e-12)
    assert servos._moves.moves[1].end == pytest.approx(triangle, abs=1e-12)
    assert np.abs(qd[:, 2]).max() == pytest.approx(0.3, abs=1e-12)  # it cruises
    assert np.abs(qd[:, 1]).max() == pytest.approx(math.sqrt(0.294 * 0.2), abs=0.294 * DT)


def test_the_reference_never_exceeds_the_velocity_and_acceleration_limits(rng):
    servos = bank()
    limits = ServoLimits.for_arm()
    a_max = np.array(limits.acceleration[:6])
    for joint in range(6):
        servos.set_limits("velocity", joint, -0.4, 0.5)
    q_all = []
    for _ in range(4):  # new setpoints mid-move, anywhere in the ranges
        for joint, (lo, hi) in enumerate(limits.position[:6]):
            servos.set_position(joint, rng.uniform(lo, hi))
        q_all.append(run(servos, int(rng.integers(200, 2000)))[0])
    q_ref = np.concatenate(q_all)
    assert_within_limits(q_ref, 0.5, a_max)
    assert np.all(np.diff(q_ref, axis=0) / DT >= -0.4 * (1 + 1e-9))  # the limits are (min, max)


def test_a_new_setpoint_mid_move_continues_position_and_velocity():
    servos = bank()
    servos.set_position(0, -math.pi + 1.0)
    q1, qd1, _, _ = run(servos, 600)  # 1.2 s: accelerating at 0.588 rad/s^2
    servos.set_position(0, -math.pi - 0.5)  # behind: it must brake and turn back
    q2, qd2, _, _ = run(servos, 4000)
    q, qd = np.concatenate([q1[:, 0], q2[:, 0]]), np.concatenate([qd1[:, 0], qd2[:, 0]])
    assert_within_limits(q[:, None], 1.57, 0.588)
    assert np.abs(np.diff(qd)).max() <= 0.588 * DT * (1 + 1e-9)  # no velocity jump at the re-plan
    assert qd2[0, 0] == pytest.approx(qd1[-1, 0] + 0.588 * DT, abs=1e-12)
    assert q2[0, 0] == pytest.approx(q1[-1, 0] + DT * qd1[-1, 0] + 0.5 * 0.588 * DT**2, abs=1e-12)
    assert q[-1] == -math.pi - 0.5 and qd[-1] == 0.0


def test_the_arrays_step_every_move_as_the_closed_form_gives_it(rng):
    moves, n = Moves(40), 40
    plans = [Move.plan(*rng.uniform(-2, 2, 3), *rng.uniform(0.1, 2, 2), rng.uniform(0.1, 3)) for _ in range(n)]
    plans[0] = Move.hold(0.3)
    for i, move in enumerate(plans):
        moves.load(i, move)
    p, v, a = np.zeros((3, n))
    for k in range(3000):  # past every move's end; a new move for one device now and then
        moves.advance(DT if k % 7 else float(rng.uniform(0, 0.05)))
        if k % 500 == 250:
            moves.load(k % n, Move.plan(p[k % n], v[k % n], 0.0, 1.0, 1.0, 0.5))
        moves.evaluate(p, v, a)
        closed = np.array([moves.moves[i].state(float(moves.tau[i])) for i in range(n)])
        np.testing.assert_allclose(np.stack([p, v], axis=1), closed[:, :2], rtol=0, atol=1e-9)
        np.testing.assert_array_equal(a, closed[:, 2])
    assert np.array_equal(p, [m.target for m in moves.moves]) and not v.any()


def test_every_plan_comes_to_rest_at_its_target_and_stays_within_its_start_and_stopping_point(rng):
    for _ in range(300):
        p0, v0, x = rng.uniform(-2, 2, 3)
        up, down, a = rng.uniform(0.1, 2, 3)
        move = Move.plan(p0, v0, x, up, down, a)
        tau = np.linspace(0, move.end, 400)
        states = np.array([move.state(t) for t in tau])
        stop = p0 + v0 * abs(v0) / (2 * a)
        assert move.state(move.end) == (x, 0.0, 0.0)
        assert states[-1, 0] == pytest.approx(x, abs=1e-9)
        assert np.all(states[:, 0] >= min(p0, x, stop) - 1e-9) and np.all(states[:, 0] <= max(p0, x, stop) + 1e-9)
        assert np.all(np.abs(states[:, 2]) <= a * (1 + 1e-12))
        assert np.all((states[:, 1] <= max(up, v0) + 1e-9) & (states[:, 1] >= min(-down, v0) - 1e-9))


# ---- velocity mode -------------------------------------------------------------------


def test_velocity_mode_ramps_at_the_acceleration_limit_and_saturates_at_the_velocity_limit():
    servos = bank()
    servos.set_velocity(3, 0.5)  # q4, a = 0.49 rad/s^2: 1.02 s to 0.5 rad/s
    _, qd, qdd, _ = run(servos, 1000)
    ramp = np.minimum(0.49 * DT * np.arange(1000), 0.5)
    np.testing.assert_allclose(qd[:, 3], ramp, rtol=0, atol=1e-12)
    assert np.all(qdd[:510, 3] == 0.49) and np.all(qdd[520:, 3] == 0.0)
    assert servos.set_velocity(3, 100.0) and servos.setpoints[1, 3] == 1.57  # [S]: set to the maximum
    servos.set_velocity(3, -100.0)
    assert servos.setpoints[1, 3] == -1.57


def test_velocity_mode_comes_to_rest_at_the_position_limit():
    servos = bank(q=(-math.pi, 3.3, 0.6, 0.0, 0.6, 0.0))
    servos.set_velocity(1, 1.0)  # q2 up towards its 3.5 rad stop, 0.2 rad away
    q, qd, _, _ = run(servos, 3000)
    assert q[:, 1].max() <= 3.5 and q[-1, 1] == 3.5 and qd[-1, 1] == 0.0
    assert_within_limits(q[:, 1:2], 1.0, 0.294)
    servos.set_velocity(1, 0.0)
    assert run(servos, 10)[0][-1, 1] == 3.5


def test_position_mode_entered_by_a_mode_command_comes_to_rest_where_the_reference_can_stop():
    servos = bank()
    servos.set_velocity(0, 0.5)
    q, qd, _, _ = run(servos, 1000)
    servos.set_mode(0, Mode.POSITION)
    q2, qd2, _, _ = run(servos, 1000)
    stop = q[-1, 0] + DT * qd[-1, 0] + qd[-1, 0] ** 2 / (2 * 0.588)
    assert q2[-1, 0] == pytest.approx(stop, abs=1e-12) and qd2[-1, 0] == 0.0
    assert servos.setpoints[0, 0] == pytest.approx(stop, abs=1e-12)


def test_a_move_out_of_current_mode_starts_from_where_the_joint_is_and_how_fast_it_moves():
    servos = bank()
    servos.set_current(0, 0.2)
    measured, speed = np.array(READY), np.zeros(6)
    measured[0], speed[0] = -3.0, 0.4  # the joint swung by its own torque
    servos.step(measured, speed, 0.0, DT)
    servos.set_position(0, -2.0)
    q, qd, qdd, _ = run(servos, 2)
    assert (q[0, 0], qd[0, 0], qdd[0, 0]) == (-3.0 + 0.4 * DT, 0.4, 0.588)
    servos.set_mode(0, Mode.CURRENT)  # by a MODE packet: 0 A, the joint left to itself [S]
    servos.step(measured, speed, 0.0, DT)
    assert servos.torque[0] == 0.0 and servos.torque_mask[0] and servos.setpoints[2, 0] == 0.0


# ---- current and torque --------------------------------------------------------------


def test_current_mode_gives_the_torque_constant_times_the_gear_ratio_by_hand():
    servos = bank()
    assert servos.set_current(2, 1.0)
    servos.step(np.array(READY), np.zeros(6), 0.0, DT)
    hand = 0.215 * 120 * 0.75 * 1.0  # Kt [K] Table 6 x N x eta (the model's torque limits carry it) x I
    assert servos.torque[2] == pytest.approx(hand, rel=1e-12) and hand == pytest.approx(19.35)
    assert list(servos.torque_mask) == [False, False, True, False, False, False]
    controller, out = np.arange(6.0), np.zeros(6)
    servos.merge(controller, out)
    assert out[2] == servos.torque[2] and list(np.delete(out, 2)) == [0.0, 1.0, 3.0, 4.0, 5.0]
    assert servos.current[2] == pytest.approx(1.0) and not servos.over_current.any()
    # The reference of a joint in current mode is where it is, so the controller does not fight it.
    assert servos.q_ref[2] == READY[2] and servos.qd_ref[2] == 0.0 and servos.qdd_ref[2] == 0.0


def test_a_current_beyond_the_limit_saturates_and_sets_the_over_current_flag():
    servos = bank()
    assert servos.set_current(2, 5.0)  # [S]: set to the maximum
    assert servos.setpoints[2, 2] == 2.0 and servos.over_current[2]
    servos.step(np.array(READY), np.zeros(6), 0.0, DT)
    model = bravo_sim.load_model()
    assert servos.torque[2] == pytest.approx(model.actuator_ctrlrange[2, 1], rel=1e-15)  # 38.7 N m
    servos.merge(np.zeros(6), np.zeros(6))
    assert servos.over_current[2]
    servos.set_current(2, -1.0)
    servos.merge(np.zeros(6), np.zeros(6))
    assert not servos.over_current[2]
    # A tracking joint's torque is held to the current limits too, and flagged when it saturates.
    servos.set_limits("current", 4, -0.5, 1.0)
    out = np.zeros(6)
    servos.merge(np.array([0.0, 0.0, 0.0, 0.0, -30.0, 0.0]), out)
    assert out[4] == pytest.approx(-0.5 * 19.35) and servos.over_current[4] and servos.current[4] == pytest.approx(-0.5)


def test_torque_mode_is_the_mk2s_only():
    servos = bank("bravo7_mk2", q=bravo_sim.arm.arms.arm_parameters("bravo7_mk2").ready_pose)
    assert servos.set_torque(1, 10.0) and servos.mode(1) == Mode.TORQUE
    servos.set_torque(1, 100.0)
    assert servos.setpoints[2, 1] == 2.0 and servos.over_current[1]
    with pytest.raises(InvalidArgumentError, match="not available on the Bravo MKI"):
        bank().set_torque(1, 1.0)
    with pytest.raises(InvalidArgumentError, match="torque"):
        bank().set_mode(1, 0x30)


# ---- modes ---------------------------------------------------------------------------


def test_standby_accepts_a_command_and_switches_mode():
    servos = bank()
    assert all(servos.mode(i) == Mode.STANDBY for i in range(7))  # as at power-up
    assert servos.set_position(0, -3.0) and servos.mode(0) == Mode.POSITION
    assert servos.set_velocity(1, 0.1) and servos.mode(1) == Mode.VELOCITY
    assert servos.set_current(2, 0.1) and servos.mode(2) == Mode.CURRENT
    assert servos.set_position(JAWS, 0.01) and servos.mode(JAWS) == Mode.POSITION
    # [S]: "receiving a control packet will automatically change the mode of operation" in any mode but disabled.
    assert servos.set_velocity(0, 0.1) and servos.mode(0) == Mode.VELOCITY
    assert servos.set_position(2, 1.0) and servos.mode(2) == Mode.POSITION


def test_disabled_ignores_commands_and_holds():
    # [S] 5.2: "when in Disabled or Passive mode all control packets will be ignored".
    servos = bank()
    servos.set_velocity(0, 1.0)
    run(servos, 100)
    servos.step(np.array(READY) + 0.05, np.zeros(6), 0.0, DT)  # where the joints are, measured
    servos.set_mode(0, Mode.DISABLED)
    before = servos.modes.copy(), servos.setpoints.copy()
    assert not servos.set_position(0, -3.0)
    assert not servos.set_velocity(0, 1.0)
    assert not servos.set_current(0, 1.0)
    assert servos.mode(0) == Mode.DISABLED
    assert np.array_equal(servos.modes, before[0]) and np.array_equal(servos.setpoints, before[1])
    q, qd, _, _ = run(servos, 50)
    assert np.all(q[:, 0] == READY[0] + 0.05) and np.all(qd[:, 0] == 0.0)  # held where it was when disabled
    servos.set_mode(0, Mode.STANDBY)  # a MODE packet is not a control packet
    assert servos.set_position(0, -3.0)


def test_indexed_position_moves_from_the_index_captured_where_the_joint_was_and_wraps_to_the_nearest_turn():
    # [S] Table 11: the index is captured from the joint's position on entering the mode; a demand
    # sets the position relative to it, whose reading is wrapped to [0, 2 pi).
    servos = bank()
    measured = np.array(READY) + 0.05
    servos.step(measured, np.zeros(6), 0.0, DT)  # the joints 0.05 rad past their references
    servos.set_mode(2, Mode.INDEXED_RELATIVE_POSITION)
    assert servos.mode(2) == Mode.INDEXED_RELATIVE_POSITION and servos.position_index[2] == measured[2]
    assert servos.set_indexed_position(2, 0.3)
    q, qd, _, _ = run(servos, 1500)
    assert q[-1, 2] == pytest.approx(measured[2] + 0.3, abs=1e-12) and qd[-1, 2] == 0.0
    assert servos.set_indexed_position(2, 2.0 * math.pi - 0.1)  # read back, this is 0.1 rad below the index
    q, _, _, _ = run(servos, 1500)
    assert q[-1, 2] == pytest.approx(measured[2] - 0.1, abs=1e-12) and servos.setpoints[0, 2] == pytest.approx(measured[2] - 0.1)
    with pytest.raises(InvalidArgumentError, match="outside its limits"):
        servos.set_indexed_position(2, -1.0)  # 0.65 - 1 (its nearest turn): below q3's 0 rad
    assert servos.mode(2) == Mode.INDEXED_RELATIVE_POSITION and servos.position_index[2] == measured[2]


def test_an_indexed_position_from_standby_starts_where_the_joint_is_then_moves_by_the_change():
    # Reach's earlier SDK: "on first receiving indexed position an offset is created between the
    # indexed position demand received and the current position"; the jaws' offset is a travel [m].
    servos = bank(jaw=0.3)
    start = np.array(servos.q_ref)
    for i, first in ((4, 1.0), (JAWS, 0.004)):
        assert servos.set_indexed_position(i, first) and servos.mode(i) == Mode.INDEXED_RELATIVE_POSITION
    q, _, _, jaw = run(servos, 500)
    assert np.all(q[:, 4] == start[4]) and jaw[-1] == pytest.approx(0.3)  # no jump
    assert servos.set_indexed_position(4, 1.2) and servos.set_indexed_position(JAWS, 0.002)
    q, _, _, jaw = run(servos, 1500)
    rod = ServoLimits.for_arm("bravo7_2020").jaw_rad_per_m  # [rad/m]
    assert q[-1, 4] == pytest.approx(start[4] + 0.2, abs=1e-12) and jaw[-1] == pytest.approx(0.3 - 0.002 * rod, abs=1e-9)
    servos.set_mode(4, Mode.DISABLED)
    assert not servos.set_indexed_position(4, 1.0) and servos.mode(4) == Mode.DISABLED


def test_standby_holds_the_joint_where_it_is_when_entered():
    servos = bank()
    servos.set_position(4, 1.5)
    run(servos, 300)
    blocked = np.array(READY)
    blocked[4] = 0.61  # the joint stuck behind its reference
    servos.step(blocked, np.zeros(6), 0.0, DT)
    servos.set_mode(4, Mode.STANDBY)
    q, qd, qdd, _ = run(servos, 20, q=blocked)
    assert np.all(q[:, 4] == 0.61) and np.all(qd[:, 4] == 0.0) and np.all(qdd[:, 4] == 0.0)


def test_bad_modes_are_refused_with_the_valid_ones():
    servos = bank()
    with pytest.raises(UnknownNameError, match=r"unknown servo mode '0x42'; valid: standby \(0x00\), disabled \(0x01\), position \(0x02\)"):
        servos.set_mode(0, 0x42)
    with pytest.raises(InvalidArgumentError, match=r"0x1d \(position hold\) is not simulated; valid: standby"):
        servos.set_mode(0, 0x1D)
    for bad in ("position", 2.0, True, None):
        with pytest.raises(InvalidArgumentError, match="valid: standby"):
            servos.set_mode(0, bad)
    for bad in (7, -1, True, 1.0):
        with pytest.raises(InvalidArgumentError, match="device index must be 0..6"):
            servos.set_position(bad, 0.0)
    assert servos.modes.tolist() == [0] * 7


# ---- bad values ----------------------------------------------------------------------


def snapshot(servos):
    moves = servos._moves
    return (servos.modes.copy(), servos.setpoints.copy(), servos.custom_limits.copy(), np.array(moves.moves, dtype=object),
            np.stack([moves.position, moves.velocity, moves.acceleration, moves.tau]))


@pytest.mark.parametrize("command, value", [
    ("set_position", math.nan), ("set_position", math.inf), ("set_position", 3.6), ("set_position", -0.01),
    ("set_position", "1"), ("set_velocity", math.nan), ("set_velocity", -math.inf), ("set_current", math.nan),
    ("set_current", math.inf),
])
def test_bad_setpoints_are_refused_and_nothing_changes(command, value):
    servos = bank()
    servos.set_position(2, 1.0)
    run(servos, 100)
    before = snapshot(servos)
    with pytest.raises(InvalidArgumentError, match="refused"):
        getattr(servos, command)(2, value)
    after = snapshot(servos)
    assert all(np.array_equal(a, b) for a, b in zip(before, after))
    assert run(servos, 2000)[0][-1, 2] == 1.0  # the move carries on


@pytest.mark.parametrize("kind, low, high, rule", [
    ("position", 0.0, 3.6, "min < max within the factory limits"), ("position", 2.0, 1.0, "min < max"),
    ("position", math.nan, 1.0, "finite"), ("velocity", -2.0, 1.0, "min < 0 < max"),
    ("velocity", 0.0, 1.0, "min < 0 < max"), ("velocity", -1.0, math.inf, "finite"),
    ("current", 0.5, 1.0, "min <= 0 <= max"), ("current", -3.0, 1.0, "within the factory limits"),
])
def test_bad_limits_are_refused_and_nothing_changes(kind, low, high, rule):
    servos = bank()
    before = snapshot(servos)
    with pytest.raises(InvalidArgumentError, match=rule):
        servos.set_limits(kind, 2, low, high)
    assert all(np.array_equal(a, b) for a, b in zip(before, snapshot(servos)))
    with pytest.raises(UnknownNameError, match="valid: position, velocity, current"):
        servos.set_limits("acceleration", 2, -1.0, 1.0)


# ---- limits --------------------------------------------------------------------------


@pytest.mark.parametrize("arm", ARMS_UNDER_TEST)
def test_the_factory_limits_are_the_models_ranges_and_the_sheets(arm):
    model = bravo_sim.load_model(arm=arm)
    index = bravo_sim.ArmIndex.of(model)
    limits = ServoLimits.for_arm(arm)
    np.testing.assert_allclose(limits.position[:6], model.jnt_range[[model.jnt_qposadr.tolist().index(a) for a in index.qpos]])
    k = limits.jaw_rad_per_m
    assert limits.position[JAWS] == (0.0, model.actuator_ctrlrange[index.jaw_actuator, 1] / k)
    assert JawServo.of(model) == JawServo(kp=20.0, opening=(0.0, 0.5))
    torque_limits = np.array(limits.torque_per_amp[:6]) * np.array([c[1] for c in limits.current[:6]])
    np.testing.assert_array_equal(torque_limits, model.actuator_ctrlrange[index.actuators, 1])
    assert limits.velocity[0] == (-1.57, 1.57) and limits.acceleration[:6] == (0.588, 0.294, 0.392, 0.490, 0.588, 0.785)
    np.testing.assert_array_equal(bank(arm, q=np.mean(limits.position[:6], axis=1)).custom_limits,
                                  [limits.position, limits.velocity, limits.current])


def test_limits_are_settable_and_a_lowered_velocity_limit_applies_mid_move():
    servos = bank()
    servos.set_position(0, -1.0)
    q1 = run(servos, 2000)[0]  # at full speed by now
    servos.set_limits("velocity", 0, -0.2, 0.2)
    assert servos.custom_limits[1, 0].tolist() == [-0.2, 0.2]
    q2, qd2, _, _ = run(servos, 4000)
    q = np.concatenate([q1[:, 0], q2[:, 0]])
    assert_within_limits(q[:, None], 1.57, 0.588)  # continuous: it brakes to the new limit
    settle = int(math.ceil((qd2[0, 0] - 0.2) / 0.588 / DT)) + 1
    assert np.abs(qd2[settle:, 0]).max() <= 0.2 + 1e-12
    servos.set_limits("position", 0, -6.0, -2.0)
    assert servos.setpoints[0, 0] == -2.0  # the target clipped into the new limits
    assert run(servos, 4000)[0][-1, 0] == -2.0
    with pytest.raises(InvalidArgumentError, match="outside its limits"):
        servos.set_position(0, -1.0)


# ---- the jaws ------------------------------------------------------------------------


@pytest.mark.parametrize("arm, rad_per_m", [("bravo7_2020", 15.0), ("bravo7_mk2", 54.0)])
def test_the_jaws_take_push_rod_travel_and_command_the_finger_opening(arm, rad_per_m):
    # [U] bravo_7.urdf: fingers mimic axis A (0..35 mm) with multiplier 15; [U2] finger_jaws.urdf.xacro: 54.
    assert jaw_opening(0.01, arm) == pytest.approx(0.01 * rad_per_m) and jaw_travel(0.27, arm) == pytest.approx(0.27 / rad_per_m)
    servos = bank(arm, q=bravo_sim.arm.arms.arm_parameters(arm).ready_pose)
    travel = 0.4 / rad_per_m
    servos.set_position(JAWS, travel)
    q, _, _, command = run(servos, 1000)
    assert command[-1] == pytest.approx(0.4, abs=1e-12)
    opening_speed = np.abs(np.diff(command)).max() / DT
    assert opening_speed <= 1.0 * (1 + 1e-9)  # the fingers' assumed 1 rad/s
    with pytest.raises(InvalidArgumentError, match="outside its limits"):
        servos.set_position(JAWS, 0.51 / rad_per_m)
    servos.set_current(JAWS, -0.5)  # squeeze with 0.5 N m: the servo's spring stretched by tau / kp
    servos.step(np.zeros(6), np.zeros(6), 0.3, DT)
    assert servos.jaw_command[0] == pytest.approx(0.3 - 0.5 / 20.0)


def test_device_ids_map_to_indices():
    assert [device_index(d) for d in DEVICE_IDS] == list(range(7))
    assert device_index(0x07) == 0 and device_index(0x01) == JAWS
    with pytest.raises(UnknownNameError, match="valid: 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01"):
        device_index(0xFF)


def test_the_row_is_the_controllers_feedforward():
    model = controller_model("exact")
    controller = make_controller("idc", model, DT)
    servos = bank()
    servos.set_velocity(0, 0.3)
    servos.set_position(2, 1.5)
    row = np.zeros(6)
    for _ in range(50):
        servos.step(servos.q_ref.copy(), servos.qd_ref.copy(), 0.0, DT)
        servos.feedforward(controller.gains.kp, controller.gains.kd, row)
        np.testing.assert_allclose(row, controller.feedforward(servos.q_ref, servos.qd_ref, servos.qdd_ref), rtol=1e-15, atol=1e-12)


# ---- closed loop on the plant --------------------------------------------------------


def test_position_mode_moves_joint_3_and_the_jaws_on_the_plant():
    plant = bravo_sim.load_model()
    data = mujoco.MjData(plant)
    mujoco.mj_resetDataKeyframe(plant, data, plant.key("ready").id)
    mujoco.mj_forward(plant, data)
    views = bravo_sim.ArmIndex.of(plant).views(data)
    servos = ServoBank.for_model(plant, data)
    step = drive(servos, make_controller("idc", controller_model("exact"), plant.opt.timestep), plant, data)
    start = views.q.copy()
    servos.set_limits("velocity", 2, -0.3, 0.3)
    servos.set_position(2, start[2] + 0.6)
    servos.set_position(JAWS, jaw_travel(0.4))
    speed = 0.0
    for _ in range(int(3.5 / plant.opt.timestep)):  # the move takes 2.77 s
        step()
        mujoco.mj_step(plant, data)
        speed = max(speed, abs(views.qd[2]))
    assert views.q[2] == pytest.approx(start[2] + 0.6, abs=1e-4)
    assert speed <= 0.3 * 1.01
    assert np.abs(np.delete(views.q - start, 2)).max() < 1e-4  # the rest held
    assert views.jaw[0] == pytest.approx(0.4, abs=5e-3)
    servos.set_current(0, 0.5)  # the base in current mode: its torque goes to the motor as it is
    step()
    assert data.ctrl[0] == pytest.approx(0.5 * 19.98) and servos.torque_mask[0]
