"""Each link feels the flow where it is (bravo_sim/flow/forcing.py): against MuJoCo's own fluid
forces, against strip theory integrated over the local flow, in the loop bit for bit, and the
uniform current left on today's path."""

import gc
import math
import tracemalloc

import mujoco
import numpy as np
import pytest

import bravo_sim
from bravo_sim.arm.arms import arm_parameters
from bravo_sim.arm.kinematics import entry_frames
from bravo_sim import scene
from bravo_sim.flow.field import TankGeometry
from bravo_sim.flow.forcing import relative_fluctuation
from bravo_sim.water.strip_theory import strip_drag_generalized_forces


class TwoFlows(TankGeometry):
    """A test field: ``near`` at every point but the reference point, which sees ``far``."""

    uniform = False

    def __init__(self, far, near):
        self.far, self.near = np.asarray(far, float), np.asarray(near, float)

    def velocity(self, points, t=0.0):
        return np.tile(self.far, (len(np.atleast_2d(points)), 1))

    def bind(self, points, out):
        def evaluate():
            out[:] = self.near
            out[-1] = self.far

        return evaluate


@pytest.mark.parametrize("drag", bravo_sim.DRAG_MODEL_NAMES)
def test_the_correction_makes_mujoco_s_forces_those_of_the_local_flow(drag, rng):
    """Wind u0 plus the correction for a flow u1 at every link = MuJoCo's fluid forces in a
    uniform current u1, for a moving arm, to rounding: the mechanism adds nothing of its own."""
    far, near = np.array([0.1, 0.3, 0.0]), np.array([-0.2, 0.1, 0.15])
    model = bravo_sim.load_model(drag=drag, contacts=False)
    data = mujoco.MjData(model)
    index = bravo_sim.ArmIndex.of(model)
    local = bravo_sim.load_model(drag=drag, contacts=False, current=near)
    local_data = mujoco.MjData(local)
    forcing = bravo_sim.FieldForcing(model, data, TwoFlows(far, near), shields=True)
    for _ in range(4):
        data.qpos[index.qpos], data.qvel[index.dof] = rng.uniform(-2, 2, 6), rng.uniform(-1, 1, 6)
        mujoco.mj_forward(model, data)
        forcing.update()
        np.testing.assert_array_equal(model.opt.wind, far)
        local_data.qpos[:], local_data.qvel[:] = data.qpos, data.qvel
        mujoco.mj_forward(local, local_data)
        scale = np.abs(local_data.qfrc_fluid).max()
        assert np.abs(data.qfrc_fluid + data.qfrc_applied - local_data.qfrc_fluid).max() < 1e-12 * max(scale, 1.0)
        assert np.abs(data.qfrc_applied).max() > 0.1 * scale  # the correction is no small part


def _in_the_water(q) -> bool:
    """Whether every end of the arm's link cylinders at ``q`` is 1 cm inside the water (above
    the floor, inside the wall): the reach of strip theory's strips."""
    frames = entry_frames(q)
    ends = np.array([frames[k][:3, :3] @ np.asarray(end) + frames[k][:3, 3]
                     for k, cyl in enumerate(arm_parameters().link_cylinders, start=1) for end in (cyl.start, cyl.end)])
    radius = np.hypot(ends[:, 0] - scene.TANK_CENTRE[0], ends[:, 1] - scene.TANK_CENTRE[1])
    return bool(ends[:, 2].min() > scene.FLOOR_Z + 0.01 and radius.max() < scene.TANK_RADIUS - 0.01)


def _arm_axes_normal_to_y(q1_candidates=(0.0, math.pi / 2, math.pi, -math.pi / 2)):
    """The base yaw that puts every link in the world x-z plane: the tank's flow past the arm
    (+y) is then cross-flow to all of them, where the ellipsoid mode is exact."""
    q = np.array([0.0, 1.0, 1.0, 0.0, 0.5, 0.0])
    for q1 in q1_candidates:
        q[0] = q1
        frames = entry_frames(q)
        axes = []
        for k, cyl in enumerate(arm_parameters().link_cylinders, start=1):
            rot = frames[k][:3, :3]
            axes.append(rot @ (np.asarray(cyl.end) - np.asarray(cyl.start)))
        if np.all(np.abs(np.array(axes)[:, 1]) < 1e-9 * np.abs(np.array(axes)).max()):
            return q1
    raise AssertionError("no base yaw puts the arm in the x-z plane")


@pytest.mark.parametrize("drag", bravo_sim.DRAG_MODEL_NAMES)
def test_the_arm_at_rest_in_the_tank_s_flow_feels_strip_theory_of_the_local_flow(drag, rng):
    """Poses reaching to the floor (the boundary layer), towards the wall and the centre, in the
    plane normal to the flow: the arm's drag (qfrc_fluid + the correction) within 10 % of strip
    theory with every strip in the flow at its own point; the wind alone (the base's flow) is not."""
    field = bravo_sim.current_field("ras", speed=0.5)
    model = bravo_sim.load_model(drag=drag, contacts=False, current_field=field)
    data = mujoco.MjData(model)
    index = bravo_sim.ArmIndex.of(model)
    forcing = bravo_sim.FieldForcing(model, data, field)
    q1 = _arm_axes_normal_to_y()
    ranges = model.jnt_range[[model.joint(name).id for name in bravo_sim.ARM_JOINTS]]
    worst_without = 0.0
    poses = 0
    while poses < 8:
        q = np.array([q1 + rng.choice([0.0, math.pi]), *rng.uniform(ranges[1:, 0], ranges[1:, 1])])
        q[3] = 0.0  # the forearm roll would take the wrist out of the plane
        if not _in_the_water(q):
            continue  # through the floor
        data.qpos[index.qpos], data.qvel[:] = q, 0.0
        mujoco.mj_forward(model, data)
        poses += 1
        forcing.update()
        tau = data.qfrc_fluid[index.dof] + data.qfrc_applied[index.dof]
        reference = strip_drag_generalized_forces(q, np.zeros(6), field.velocity)
        assert np.linalg.norm(tau - reference) < 0.10 * np.linalg.norm(reference)
        worst_without = max(worst_without, np.linalg.norm(data.qfrc_fluid[index.dof] - reference) / np.linalg.norm(reference))
    assert worst_without > 0.10  # the test can fail: without the local flow some pose misses


def test_the_strip_mode_follows_strip_theory_of_the_local_flow_in_every_pose(rng):
    field = bravo_sim.current_field("ras", speed=0.4)
    model = bravo_sim.load_model(drag="strip", contacts=False, current_field=field)
    data = mujoco.MjData(model)
    index = bravo_sim.ArmIndex.of(model)
    forcing = bravo_sim.FieldForcing(model, data, field)
    ratios = []
    while len(ratios) < 30:
        q = rng.uniform(-math.pi, math.pi, 6)
        if not _in_the_water(q):
            continue
        data.qpos[index.qpos], data.qvel[:] = q, 0.0
        mujoco.mj_forward(model, data)
        forcing.update()
        tau = data.qfrc_fluid[index.dof] + data.qfrc_applied[index.dof]
        ratios.append(np.linalg.norm(tau) / np.linalg.norm(strip_drag_generalized_forces(q, np.zeros(6), field.velocity)))
    assert 0.9 <= np.median(ratios) <= 1.1


def test_a_tick_allocates_nothing():
    """Over 200 ticks the peak memory stays that of a few array views' headers (Python objects
    of ~100 B, freed at once): no buffer is made per tick (one (S, E, 3) temporary of each
    of the ~30 operations would add up to several kB), and nothing piles up."""
    field = bravo_sim.current_field("ras", speed=0.3)
    model = bravo_sim.load_model(current_field=field)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stowed").id)
    mujoco.mj_forward(model, data)
    fluctuation = relative_fluctuation(0.2, 0.5, 0.02, 300, np.random.default_rng(0))
    for forcing in (bravo_sim.FieldForcing(model, data, field, sites=(model.site("tcp").id,)),
                    bravo_sim.FieldForcing(model, data, field, fluctuation)):
        forcing.update(0)
        forcing.update(1)
        gc.collect()
        gc.disable()  # a collection during the ticks would be counted
        peaks = np.zeros(200)
        tracemalloc.start()
        try:
            forcing.update(2)
            base = tracemalloc.get_traced_memory()[0]
            for tick in range(200):
                tracemalloc.reset_peak()
                before = tracemalloc.get_traced_memory()[0]
                forcing.update(tick + 3)
                peaks[tick] = tracemalloc.get_traced_memory()[1] - before
            current = tracemalloc.get_traced_memory()[0]
        finally:
            tracemalloc.stop()
            gc.enable()
        assert np.median(peaks) < 4096  # the median: another thread's allocation would count too
        assert current - base < 16384  # numpy's own caches of small blocks fill, then hold


def test_turbulence_scales_with_the_local_speed_and_the_controller_knows_the_mean():
    field = bravo_sim.current_field("ras", speed=0.3)
    model = bravo_sim.load_model(current_field=field)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stowed").id)
    mujoco.mj_forward(model, data)
    tcp = model.site("tcp").id
    fluctuation = np.array([[0.2, -0.1, 0.05]])
    forcing = bravo_sim.FieldForcing(model, data, field, fluctuation, sites=(tcp,))
    forcing.update(0)
    mean = field.velocity(data.site_xpos[tcp])[0]
    np.testing.assert_allclose(forcing.site_flow[0], mean + np.linalg.norm(mean) * fluctuation[0], rtol=1e-12)
    base = forcing.mean_reference
    np.testing.assert_allclose(model.opt.wind, base + np.linalg.norm(base) * fluctuation[0], rtol=1e-12)
    steady = bravo_sim.FieldForcing(model, data, field)
    steady.update()
    np.testing.assert_allclose(forcing.known, steady.generalized, rtol=1e-12, atol=1e-15)
    assert not np.allclose(forcing.generalized, steady.generalized)


def test_a_uniform_field_or_no_water_is_refused():
    model = bravo_sim.load_model()
    with pytest.raises(bravo_sim.InvalidArgumentError, match="needs no forcing"):
        bravo_sim.FieldForcing(model, mujoco.MjData(model), bravo_sim.current_field("uniform", speed=0.3))
    dry = bravo_sim.load_model(water=False)
    with pytest.raises(bravo_sim.InvalidArgumentError, match="needs water"):
        bravo_sim.FieldForcing(dry, mujoco.MjData(dry), bravo_sim.current_field("ras", speed=0.3))


def test_between_corrections_the_wind_and_the_tcp_flow_follow_the_turbulence_and_the_correction_is_held():
    field = bravo_sim.current_field("ras", speed=0.3)
    model = bravo_sim.load_model(current_field=field)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stowed").id)
    mujoco.mj_forward(model, data)
    tcp = model.site("tcp").id
    fluctuation = np.array([[0.2, -0.1, 0.05], [-0.15, 0.3, -0.02], [0.0, 0.1, 0.1]])
    held = bravo_sim.FieldForcing(model, data, field, fluctuation, sites=(tcp,), every=2)
    fresh_model = bravo_sim.load_model(current_field=field)
    fresh = bravo_sim.FieldForcing(fresh_model, data, field, fluctuation, sites=(tcp,), every=1)
    held.update(0)
    first = held.generalized.copy()
    mujoco.mj_step(model, data)  # the arm moves: a fresh correction would differ
    held.update(1)
    fresh.update(1)
    np.testing.assert_array_equal(held.generalized, first)  # held over the odd tick
    np.testing.assert_array_equal(data.qfrc_applied[: model.nv], fresh.generalized)  # fresh wrote last
    np.testing.assert_allclose(model.opt.wind, fresh_model.opt.wind, rtol=1e-12)  # the wind follows tick 1
    mean = field.velocity(data.site_xpos[tcp])[0]
    np.testing.assert_allclose(held.site_flow[0], fresh.site_flow[0], rtol=1e-2)  # the tcp barely moved in one step
    np.testing.assert_allclose(held.site_flow[0], mean + np.linalg.norm(mean) * fluctuation[1], rtol=1e-2)
    held.update(2)
    assert not np.array_equal(held.generalized, first)  # the next even tick evaluates again
    with pytest.raises(bravo_sim.InvalidArgumentError, match="every"):
        bravo_sim.FieldForcing(model, data, field, every=0)
