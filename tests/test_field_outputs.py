"""The current field where users see it: the arrows in Foxglove's scene, the plot's section, and a
run in the ras field logging the flow at the tcp (held against the field evaluated independently)."""

import json
import subprocess
import sys

import numpy as np
import pytest

import bravo_sim
from bravo_sim import scene
from bravo_sim.recording.field_scene import ARROW_TIME, lattice_points
from bravo_sim.recording.foxglove_messages import scene_update
from bravo_sim.tasks.outputs.field_plot import section, write_field_plot
from tests.mcap_file_order import read_messages


def _rotate_x(q) -> np.ndarray:
    """+x turned by the unit quaternion (x, y, z, w): the first column of its rotation matrix."""
    x, y, z, w = q
    return np.array([1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w)])


def test_the_scene_draws_an_arrow_along_the_flow_at_every_lattice_point_its_length_the_speed():
    field = bravo_sim.current_field("ras", speed=0.3)
    update = scene_update(bravo_sim.load_model(), field=field)
    arrows = next(e for e in update.entities if e.id == "current_field").arrows
    points = lattice_points()
    assert len(arrows) == len(points) > 100
    for arrow in arrows[::7]:
        p = arrow.pose.position
        point = np.array([p.x, p.y, p.z])
        v = field.velocity(point)[0]
        o = arrow.pose.orientation
        np.testing.assert_allclose(_rotate_x((o.x, o.y, o.z, o.w)), v / np.linalg.norm(v), atol=1e-9)
        assert arrow.shaft_length + arrow.head_length == pytest.approx(ARROW_TIME * np.linalg.norm(v))
    assert not any(e.id == "current_field" for e in scene_update(bravo_sim.load_model()).entities)


def test_the_plot_s_section_is_the_field_s_speed_through_the_axis_and_the_base(tmp_path):
    field = bravo_sim.current_field("ras", speed=0.4)
    r, h, speed = section(field, radii=21, heights=11)
    toward = -np.asarray(scene.TANK_CENTRE) / np.linalg.norm(scene.TANK_CENTRE)
    for i, j in ((5, 10), (7, 3), (0, 20), (10, 0)):
        point = np.r_[np.asarray(scene.TANK_CENTRE) + r[j] * toward, scene.FLOOR_Z + h[i]]
        assert speed[i, j] == pytest.approx(np.hypot(*field.velocity(point)[0][:2]), rel=1e-12, abs=1e-15)
    mid = np.argmin(np.abs(h - field.depth / 2))
    assert speed[mid, 10] == pytest.approx(0.5 * speed[mid, 20], rel=0.02)  # solid body: half the wall's at half the radius
    png = write_field_plot(field, tmp_path / "field.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


@pytest.mark.slow
def test_a_run_in_the_ras_field_logs_the_flow_at_the_tcp_and_plots_the_field(tmp_path):
    log = tmp_path / "run.mcap"
    result = subprocess.run([sys.executable, "-m", "bravo_sim.tasks.cli.main", "run", "tank_cleaning", "--current-field", "ras",
                             "--current", "0.3", "--log", str(log), "--plots", str(tmp_path), "--json"],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    metrics = json.loads(result.stdout.splitlines()[-1])
    assert metrics["status"] == "ok" and any(p.endswith("_current_field.png") for p in metrics["plots"])
    messages = read_messages(log)
    field = bravo_sim.current_field("ras", speed=0.3)
    tcp = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in messages["/tool/actual"]])
    flow = np.array([m["velocity"] for _, m in messages["/current"]])
    expected = field.velocity(tcp)
    # The tcp's flow, as of the last evaluation of the correction (at most two 20 ms ticks old).
    assert np.abs(flow - expected).max() < 5e-3
    assert np.ptp(np.linalg.norm(flow, axis=1)) > 0.01  # it varies as the tcp goes round the circle
    assert any(e.id == "current_field" for e in messages["/scene"][0][1].entities)
