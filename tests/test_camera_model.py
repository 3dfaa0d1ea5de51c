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
    # the clipped view (a sphere cut by the left or right border): larger errors, still small
    assert all(0.0 <= p <= 1.0 for p in t["clipped_p_detect"])
    assert abs(t["clipped_range_bias_rel"][i2]) + t["clipped_range_sigma_rel"][i2] <= 0.10
    assert t["clipped_range_sigma_rel"][i2] >= t["range_sigma_rel"][i2]


def test_bad_tables_are_refused(tmp_path):
    bad = tmp_path / "t.json"
    bad.write_text(json.dumps({"ranges_m": [1.0, 2.0]}))
    with pytest.raises(ValueError, match="lacks"):
        model.load_table(bad)
    good = model.load_table()
    old = {k: v for k, v in good.items() if not k.startswith("clipped_")}   # a table before the clipped columns
    bad.write_text(json.dumps(old))
    with pytest.raises(ValueError, match="lacks clipped_p_detect"):
        model.load_table(bad)
    for key, value in (("clipped_p_detect", 1.5), ("clipped_range_sigma_rel", None)):
        doc = dict(good)
        doc[key] = list(doc[key])
        doc[key][0] = value
        bad.write_text(json.dumps(doc))
        with pytest.raises(ValueError, match=key):
            model.load_table(bad)
    doc = dict(good)
    doc["clipped_bearing_sigma_deg"] = doc["clipped_bearing_sigma_deg"][:-1]
    bad.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="rows"):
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


def _edge_scene(range_m, bearing_deg):
    """A still sphere ``range_m`` from the lens at ``bearing_deg`` (right positive), level
    with it, in a pool large enough (hil.camera.runner.lens_view)."""
    from hil.camera.runner import lens_view
    return lens_view(range_m, bearing_deg, color=RED)


def test_model_reports_a_side_clipped_sphere_when_the_render_path_does_and_not_a_sliver():
    # 42 deg right at 1.3 m: the disc crosses the right edge of the view (the old model's
    # whole-disc rule dropped it); the render path measures it from its edges, so must the model
    sc, _ = _edge_scene(1.3, 42.0)
    rendered, _ = measure.run(sc, 3.5, seed=21)
    modelled, _ = measure.run(sc, 3.5, seed=21, camera_mode="model")
    assert len(rendered) >= 20 and len(modelled) >= 20
    t = model.load_table()
    bias = np.interp(1.3, t["ranges_m"], t["clipped_range_bias_rel"])
    sd = np.interp(1.3, t["ranges_m"], t["clipped_range_sigma_rel"])
    for pairs in (rendered, modelled):
        rel = np.array([p.range_error() / np.hypot(*p.p_true_b[:2]) for p in pairs])
        assert abs(rel.mean() - bias) <= 3 * sd + 0.01
        assert max(abs(p.bearing_error_deg()) for p in pairs) <= 1.0
    # 47 deg at 2 m: a sliver (the disc's top and bottom out of the visible part, 14 x 26 px,
    # under the fit's CUT_MIN_W_PX x CUT_MIN_H_PX): neither
    sliver, _ = _edge_scene(2.0, 47.0)
    assert measure.run(sliver, 3.5, seed=21)[0] == []
    assert measure.run(sliver, 3.5, seed=21, camera_mode="model")[0] == []


def test_model_reports_a_near_sphere_cut_at_a_corner_when_the_render_path_does():
    # 0.5 m from the lens at 46 deg right and 0.15 m above it: cut at the right border and the
    # top, which the render path fits (camgeom.measure_cut); the model reports it too, with
    # the clipped statistics, and both are near the truth
    from hil.camera.runner import SCRIPT_DIR, lens_view, load_config
    sc, rel = lens_view(0.5, 46.0, dz=-0.15, color=RED)
    cfg = load_config(SCRIPT_DIR)
    assert model.cut_fit(rel, 0.125, cfg) and not model.side_clip(rel, 0.125, cfg)
    rendered, _ = measure.run(sc, 3.5, seed=21)
    modelled, _ = measure.run(sc, 3.5, seed=21, camera_mode="model")
    assert len(rendered) >= 20 and len(modelled) >= 20
    for pairs in (rendered, modelled):
        err = np.array([p.range_error() / np.linalg.norm(p.p_true_b) for p in pairs])
        assert abs(float(err.mean())) <= 0.03 and max(abs(p.bearing_error_deg()) for p in pairs) <= 1.0
    # the old model (side_clip alone) dropped it: its disc crosses the top of the view too
    assert abs(np.degrees(np.arctan2(-rel[2], rel[0]))) + np.degrees(np.arcsin(0.125 / np.linalg.norm(rel))) \
        > np.degrees(np.arctan(np.tan(np.radians(cfg["HFOV_DEG"] / 2)) * cfg["HEIGHT"] / cfg["WIDTH"]))


def test_model_side_clip_agrees_with_the_render_path_on_a_grid():
    # per view (0.75-2.5 m, 38-48 deg both sides, level): the model's side_clip against the
    # camera script's measure_clipped on the rendered frame; they may differ only within
    # 0.6 deg of the edge of the window where the script measures (pixel quantisation)
    from hil.camera.render import Renderer
    from hil.camera.runner import SCRIPT_DIR, find_blobs, lens_pose, load_config
    from hil.openmv import image
    from hil.openmv.board import Board
    cfg = load_config(SCRIPT_DIR)
    geom = Board(lambda t: None).load_module(SCRIPT_DIR, "camgeom").Pinhole(cfg["WIDTH"], cfg["HEIGHT"], cfg["HFOV_DEG"])
    agree = total = 0
    for r in (0.75, 1.0, 1.5, 2.0, 2.5):
        script = {}
        for brg in np.arange(38.0, 48.01, 0.5):
            for side in (-1, 1):
                sc, c = _edge_scene(r, side * brg)
                o, R = lens_pose(sc.robot_pose(), cfg["LENS_OFFSET_B"])
                img = image.Image.from_array(Renderer(sc, seed=1).render(o, R, sc.obstacle_states(0.0)))
                bl = find_blobs(img, cfg)
                got = any(b.code() == 1 and geom.truncated(b, cfg["BORDER_PX"]) and geom.measure_clipped(
                    b, cfg["CLASSES"][0], cfg["CLIP_EDGE_SIGMA_PX"], cfg["CLIP_MIN_W_PX"], cfg["CLIP_MIN_H_PX"],
                    cfg["BORDER_PX"]) is not None for b in bl)
                script[(side, float(brg))] = (got, model.side_clip(c, 0.125, cfg))
        for side in (-1, 1):
            yes = [b for (s_, b), (g, m) in script.items() if s_ == side and m]
            assert yes, (r, side)
            lo, hi = min(yes), max(yes)
            for (s_, b), (g, m) in script.items():
                if s_ != side:
                    continue
                total += 1
                agree += g == m
                if g != m:
                    assert min(abs(b - lo), abs(b - hi)) <= 0.6, (r, side, b, g, m, lo, hi)
    assert agree >= 0.9 * total, (agree, total)
