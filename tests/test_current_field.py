"""The current fields (bravo_sim/flow): the RAS tank's published shape, continuity, the grid
field against the field it samples, the uniform field against today's current, bad input."""

import math

import numpy as np
import pytest

import bravo_sim
from bravo_sim import scene
from bravo_sim.flow.ras import FISH_FACTORS, RasField
from bravo_sim.names import CURRENT_FIELD_NAMES

CENTRE = np.array([*scene.TANK_CENTRE, scene.FLOOR_Z])
MID = scene.WATER_DEPTH / 2


def _at(radius: float, height: float, angle: float = 0.0) -> np.ndarray:
    """World point at ``radius`` from the tank's axis and ``height`` above its floor [m]."""
    return CENTRE + np.array([radius * math.cos(angle), radius * math.sin(angle), height])


def _azimuthal(field, radius, height, angle=0.0):
    u = field.velocity(_at(radius, height, angle))[0]
    return u @ np.array([-math.sin(angle), math.cos(angle), 0.0])


def test_the_geometry_is_the_scene_s():
    field = bravo_sim.current_field("ras", speed=0.3)
    assert field.centre == scene.TANK_CENTRE and field.radius == scene.TANK_RADIUS and field.floor_z == scene.FLOOR_Z
    assert bravo_sim.CURRENT_FIELD_NAMES == CURRENT_FIELD_NAMES == ("uniform", "ras", "grid")


def test_the_speed_is_the_wall_s_at_mid_depth_and_half_at_half_the_radius():
    """Davidson & Summerfelt (2004): rotational velocity nearly linear in the radius."""
    field = bravo_sim.current_field("ras", speed=0.3)
    r = field.radius
    for angle in np.linspace(0, 2 * math.pi, 7):
        assert _azimuthal(field, r, MID, angle) == pytest.approx(0.3, rel=1e-12)
        assert _azimuthal(field, r / 2, MID, angle) == pytest.approx(0.15, rel=1e-12)
    profile = [_azimuthal(field, x, MID) for x in np.linspace(0.1, r, 12)]
    assert np.all(np.diff(profile) > 0)


def test_the_flow_is_slower_near_the_floor_by_the_log_law():
    field = bravo_sim.current_field("ras", speed=0.3)
    heights = np.array([0.0, 0.001, 0.01, 0.05, 0.1, 0.2, field.layer_thickness, 1.0, MID])
    speeds = np.array([_azimuthal(field, 3.0, h) for h in heights])
    assert speeds[0] == 0.0  # no slip
    assert np.all(np.diff(speeds[:7]) > 0) and speeds[6] == pytest.approx(speeds[-1])
    # Two heights in the layer: u1 / u2 = ln(1 + h1/z0) / ln(1 + h2/z0), z0 = k_s / 30 (Nikuradse)
    z0 = field.roughness / 30
    assert speeds[2] / speeds[4] == pytest.approx(math.log1p(0.01 / z0) / math.log1p(0.1 / z0), rel=1e-12)


def test_the_tea_cup_inflow_runs_along_the_floor_towards_the_centre():
    field = bravo_sim.current_field("ras", speed=0.3)
    delta = field.layer_thickness
    radial = field.velocity(_at(2.0, delta / 2))[0] @ np.array([1.0, 0.0, 0.0])
    assert radial == pytest.approx(-field.inflow * 0.3 * 2.0 / field.radius, rel=1e-12)  # its peak, mid-layer
    assert field.velocity(_at(2.0, 1.0))[0][0] == pytest.approx(0.0, abs=1e-15)  # none above the layer


def _divergence(field, point, step=1e-5):
    total = 0.0
    for axis in range(3):
        dp = np.zeros(3)
        dp[axis] = step
        total += (field.velocity(point + dp)[0][axis] - field.velocity(point - dp)[0][axis]) / (2 * step)
    return total


@pytest.mark.parametrize("core", [None, 1.5])
def test_the_field_conserves_mass(rng, core):
    """Finite differences of the field: its divergence is zero everywhere in the water (the
    upwelling carries away what the floor's inflow brings), against a scale of S / delta."""
    field = bravo_sim.current_field("ras", speed=0.4, core_radius=core)
    scale = 0.4 / field.layer_thickness
    for _ in range(40):
        point = _at(rng.uniform(0.2, 3.8), rng.uniform(0.01, 2.9), rng.uniform(0, 2 * math.pi))
        if core is not None and abs(np.hypot(*(point - CENTRE)[:2]) - core) < 1e-3:
            continue  # the Rankine profile's kink
        assert abs(_divergence(field, point)) < 1e-6 * scale


def test_a_rankine_core_is_a_solid_body_inside_and_a_free_vortex_outside():
    field = bravo_sim.current_field("ras", speed=0.3, core_radius=1.0)
    assert _azimuthal(field, field.radius, MID) == pytest.approx(0.3, rel=1e-12)
    assert _azimuthal(field, 2.0, MID) == pytest.approx(0.3 * field.radius / 2.0, rel=1e-12)  # v r constant
    assert _azimuthal(field, 0.5, MID) == pytest.approx(0.5 * _azimuthal(field, 1.0 - 1e-12, MID), rel=1e-9)


def test_fish_cut_the_mean_velocity_as_plew_measured():
    empty = bravo_sim.current_field("ras", speed=0.3)
    for density, factor in (("low", 0.85), ("medium", 0.85), ("high", 0.43)):
        stocked = bravo_sim.current_field("ras", speed=0.3, fish=density)
        assert FISH_FACTORS[density] == factor
        points = np.array([_at(3.0, 0.1), _at(1.0, MID)])
        np.testing.assert_allclose(stocked.velocity(points), factor * empty.velocity(points), rtol=1e-12)


def test_clockwise_turns_the_other_way():
    ccw, cw = (bravo_sim.current_field("ras", speed=0.3, clockwise=c) for c in (False, True))
    assert ccw.velocity([0.0, 0.0, 0.0])[0][1] > 0 > cw.velocity([0.0, 0.0, 0.0])[0][1]  # +y past the arm by default


def test_the_uniform_field_is_today_s_current():
    field = bravo_sim.current_field("uniform", speed=0.3, direction=(1.0, 2.0, 0.0))
    expected = bravo_sim.current_velocity(0.3, (1.0, 2.0, 0.0))
    np.testing.assert_array_equal(field.vector, expected)
    np.testing.assert_array_equal(field.velocity(np.zeros((4, 3))), np.tile(expected, (4, 1)))
    with_field, with_current = bravo_sim.load_model(current_field=field), bravo_sim.load_model(current=expected)
    np.testing.assert_array_equal(with_field.opt.wind, with_current.opt.wind)


def test_the_grid_field_interpolates_what_it_samples(tmp_path, rng):
    """A lattice sampled from the ras field, written as CSV and NPZ: exact at the data,
    within linear interpolation's error between (a few % of the speed on a 0.25 m lattice)."""
    ras = bravo_sim.current_field("ras", speed=0.3)
    axes = [np.linspace(-1.0, 0.2, 9), np.linspace(-0.8, 1.2, 9), np.linspace(scene.FLOOR_Z + 0.3, 0.8, 6)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    velocities = ras.velocity(points)
    np.savez(tmp_path / "flow.npz", points=points, velocities=velocities)
    table = np.column_stack([points, velocities])
    np.savetxt(tmp_path / "flow.csv", table, delimiter=",", header="x,y,z,u,v,w", comments="")
    for name in ("flow.npz", "flow.csv"):
        grid = bravo_sim.current_field("grid", path=tmp_path / name)
        np.testing.assert_allclose(grid.velocity(points[::7]), velocities[::7], atol=1e-12)
        inside = rng.uniform([-0.9, -0.7, scene.FLOOR_Z + 0.35], [0.1, 1.1, 0.75], (50, 3))
        error = np.linalg.norm(grid.velocity(inside) - ras.velocity(inside), axis=1)
        assert error.max() < 0.02 * 0.3


def test_bad_fields_say_what_is_wrong_and_what_is_valid(tmp_path):
    with pytest.raises(bravo_sim.UnknownNameError, match="unknown current field 'river'; valid: uniform, ras, grid"):
        bravo_sim.current_field("river", speed=0.3)
    with pytest.raises(bravo_sim.InvalidArgumentError, match="takes no option depth; it takes: core_radius"):
        bravo_sim.current_field("ras", speed=0.3, depth=2.0)
    with pytest.raises(bravo_sim.InvalidArgumentError, match="needs a speed"):
        bravo_sim.current_field("ras")
    with pytest.raises(bravo_sim.InvalidArgumentError, match="core radius must be a finite number > 0 m and < 4 m"):
        bravo_sim.current_field("ras", speed=0.3, core_radius=5.0)
    with pytest.raises(bravo_sim.UnknownNameError, match="unknown fish density 'packed'; valid: none, low, medium, high"):
        bravo_sim.current_field("ras", speed=0.3, fish="packed")
    with pytest.raises(bravo_sim.InvalidArgumentError, match="outside the water"):
        bravo_sim.current_field("ras", speed=0.3).velocity([10.0, 0.0, 0.0])
    with pytest.raises(bravo_sim.InvalidArgumentError, match="give no speed"):
        bravo_sim.current_field("grid", speed=0.3, path="x.csv")
    with pytest.raises(bravo_sim.InvalidArgumentError, match="does not exist"):
        bravo_sim.current_field("grid", path=tmp_path / "none.csv")
    (tmp_path / "flow.txt").write_text("x")
    with pytest.raises(bravo_sim.InvalidArgumentError, match=r"unknown format \.txt; valid: \.csv, \.npz"):
        bravo_sim.current_field("grid", path=tmp_path / "flow.txt")
    (tmp_path / "cols.csv").write_text("x,y,z,u,v\n0,0,0,1,1\n")
    with pytest.raises(bravo_sim.InvalidArgumentError, match="missing w"):
        bravo_sim.current_field("grid", path=tmp_path / "cols.csv")
    (tmp_path / "word.csv").write_text("x,y,z,u,v,w\n0,0,0,1,1,fast\n")
    with pytest.raises(bravo_sim.InvalidArgumentError, match="line 2: expected numbers"):
        bravo_sim.current_field("grid", path=tmp_path / "word.csv")
    (tmp_path / "flat.csv").write_text("x,y,z,u,v,w\n" + "".join(f"{i},{j},0,0,1,0\n" for i in range(3) for j in range(3)))
    with pytest.raises(bravo_sim.InvalidArgumentError, match="span no volume"):
        bravo_sim.current_field("grid", path=tmp_path / "flat.csv")
    np.savez(tmp_path / "keys.npz", xyz=np.zeros((5, 3)))
    with pytest.raises(bravo_sim.InvalidArgumentError, match="needs arrays 'points' and 'velocities'; it has xyz"):
        bravo_sim.current_field("grid", path=tmp_path / "keys.npz")
    cube = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (-1, 0)], float)
    np.savez(tmp_path / "cube.npz", points=cube, velocities=np.ones_like(cube))
    with pytest.raises(bravo_sim.InvalidArgumentError, match="outside the grid field's data"):
        bravo_sim.current_field("grid", path=tmp_path / "cube.npz").velocity([2.0, 0.0, 0.0])


def test_a_field_and_a_current_are_not_given_together():
    with pytest.raises(bravo_sim.InvalidArgumentError, match="not both"):
        bravo_sim.load_model(current=(0, 0.3, 0), current_field=bravo_sim.current_field("ras", speed=0.3))
    with pytest.raises(bravo_sim.InvalidArgumentError, match="must be a current field"):
        bravo_sim.load_model(current_field="ras")


def test_ras_is_frozen():
    field = RasField(speed=0.3)
    with pytest.raises(AttributeError):
        field.speed = 0.5
