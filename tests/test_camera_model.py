"""camera = "model": reports drawn from the committed table (hil/camera/model_table.json,
written by bench/camera.py) through the same CameraRunner interface as the render path."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hil.camera import measure, model
from hil.camera.scene import CameraSpec, Obstacle, Scene

RED = (220, 40, 40)
ROBOT = (0.0, 0.0, 0.2)


def test_committed_table_is_complete_and_says_how_to_regenerate():
    t = model.load_table()
    assert t["ranges_m"] == sorted(t["ranges_m"]) and t["ranges_m"][0] <= 0.5 and t["ranges_m"][-1] >= 2.5
    assert all(0.0 <= p <= 1.0 for p in t["p_detect"])
    assert "bench.camera" in t["command"] and "--table" in t["command"]
    i2 = t["ranges_m"].index(2.0)
    assert abs(t["range_bias_rel"][i2]) + t["range_sigma_rel"][i2] <= 0.10  # the bench's goal at 2 m
    assert t["velocity_sigma_mps"][i2] * 3 ** 0.5 <= 0.03


def test_bad_tables_are_refused(tmp_path):
    bad = tmp_path / "t.json"
    bad.write_text(json.dumps({"ranges_m": [1.0, 2.0]}))
    with pytest.raises(ValueError, match="lacks"):
        model.load_table(bad)


def test_model_reports_a_crossing_sphere_with_the_tables_errors():
    sc = Scene(robot_start_m=ROBOT, obstacles=(
        Obstacle("sphere", (2.0, -0.4, 0.2), 0.125, velocity_mps=(0.0, 0.1, 0.0), color_rgb=RED),))
    pairs, msgs = measure.run(sc, 7.0, seed=11, camera_mode="model")
    assert [m for _, m in msgs if m.get_type() == "HEARTBEAT"]
    first = {}
    for p in pairs:
        first.setdefault(p.msg.id, p.t_s)
    late = [p for p in pairs if p.t_s - first[p.msg.id] >= 1.0 and not p.msg.flags & 2]
    assert len(late) >= 60 and {p.msg.id for p in pairs} == {0}
    t = model.load_table()
    i2 = t["ranges_m"].index(2.0)
    rel = np.array([p.range_error() / 2.0 for p in late])
    assert abs(rel.mean() - t["range_bias_rel"][i2]) <= 3 * t["range_sigma_rel"][i2] + 0.005
    vel = np.array([p.velocity_error() for p in late])
    assert np.sqrt(np.mean(vel ** 2)) <= 0.03
    assert all(p.msg.flags & 1 for p in late[5:])
    assert min(p.t_s for p in pairs) >= 2.0, "nothing before the camera's settle time"


def test_model_sees_only_inside_the_fov_and_not_behind_another_obstacle():
    obs = (Obstacle("sphere", (1.0, 0.0, 0.2), 0.125, color_rgb=RED),
           Obstacle("sphere", (2.5, 0.0, 0.2), 0.125, color_rgb=RED),    # hidden by the first
           Obstacle("sphere", (1.0, 1.5, 0.2), 0.125, color_rgb=RED))    # outside the FOV
    pairs, _ = measure.run(Scene(robot_start_m=ROBOT, obstacles=obs), 3.5, seed=12, camera_mode="model")
    assert pairs and {p.truth_id for p in pairs} == {0}


def test_model_drops_a_removed_obstacle_after_expiry_and_honours_velocity_sigma():
    sc = Scene(robot_start_m=ROBOT, camera=CameraSpec(velocity_sigma_mps=0.05),
               obstacles=(Obstacle("sphere", (1.5, 0.0, 0.2), 0.125, color_rgb=RED),))
    pairs, msgs = measure.run(sc, 5.0, seed=13, camera_mode="model", hide=lambda t: [0] if t > 4.0 + 1e-6 else [])
    obst = [m for _, m in msgs if m.get_type() == "SUR_OBSTACLE"]
    lost = [m for m in obst if m.flags & 2]
    assert len(lost) == 1 and lost[0].time_boot_ms == 4550 and max(m.time_boot_ms for m in obst) == 4550
    assert all(m.sigma_vel >= 0.05 for m in obst)


def test_model_is_deterministic_for_a_seed():
    sc = Scene(robot_start_m=ROBOT, obstacles=(Obstacle("sphere", (1.5, 0.0, 0.2), 0.125, color_rgb=RED),))
    a = [bytes(m.get_msgbuf()) for _, m in measure.run(sc, 3.0, seed=5, camera_mode="model")[1]]
    b = [bytes(m.get_msgbuf()) for _, m in measure.run(sc, 3.0, seed=5, camera_mode="model")[1]]
    c = [bytes(m.get_msgbuf()) for _, m in measure.run(sc, 3.0, seed=6, camera_mode="model")[1]]
    assert a == b and a != c
