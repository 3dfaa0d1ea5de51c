"""A sphere's blob is measured only when it is one whole sphere (camgeom.Pinhole.whole): its
box matches the silhouette of the sphere the area method puts at its range. Two spheres of
one colour merged into one blob, or a sphere cut by the water surface, have the area of no
sphere, and the area method put them 10-25 % off in range. Such a blob gives no measurement;
a track whose predicted centre lies inside it is held (config.HOLD_MS) instead of expiring.

Figs. 32-33: D1 passed in front of S1 while the robot turned; the merged blob made a still
phantom between them, a new camera track took it for D1 with a velocity wrong by 0.15 m/s and
a sigma_v of 0.02 m/s, and the robot passed ahead of D1."""

from __future__ import annotations

import math

import numpy as np

from hil.camera import measure, replay
from hil.camera.render import Renderer
from hil.camera.runner import SCRIPT_DIR, find_blobs, lens_pose, load_config
from hil.camera.scene import Obstacle, Scene
from hil.openmv import image
from hil.openmv.board import Board

RED = (220, 40, 40)
CFG = load_config(SCRIPT_DIR)
CAMGEOM = Board(lambda t: None).load_module(SCRIPT_DIR, "camgeom")
GEOM = CAMGEOM.Pinhole(CFG["WIDTH"], CFG["HEIGHT"], CFG["HFOV_DEG"])
SPHERE = CFG["CLASSES"][0]
LENS = np.asarray(CFG["LENS_OFFSET_B"], dtype=float)
FLAG_LOST = 2


def sphere_blobs(sc):
    """(blob, area-method measurement in C) of the red blobs of the scene's first frame."""
    rend = Renderer(sc, seed=1)
    o, R = lens_pose(sc.robot_pose(), CFG["LENS_OFFSET_B"])
    img = image.Image.from_array(rend.render(o, R, sc.obstacle_states(0.0)))
    out = []
    for b in find_blobs(img, CFG):
        if b.code() == 1 and not GEOM.truncated(b, CFG["BORDER_PX"]):
            out.append((b, GEOM.measure(b, SPHERE, CFG["BEARING_SIGMA_PX"], CFG["AREA_SIGMA_K"], CFG["BORDER_PX"])))
    return out


def whole(b, m):
    return GEOM.whole(b, m[0], m[1], m[2], SPHERE["radius_m"], CFG["WHOLE_TOL"], CFG["WHOLE_TOL_PX"])


def at(robot, range_m, bearing_deg, dz=0.0):
    """A point range_m from the lens of a level robot (yaw 0) at ``robot``."""
    b = math.radians(bearing_deg)
    return tuple(np.asarray(robot) + LENS + np.array([range_m * math.cos(b), range_m * math.sin(b), dz]))


def test_a_whole_sphere_fills_the_box_of_its_silhouette():
    # 0.5-2.5 m, -40..35 deg, 0.2 m above and below the lens: every blob is whole, and its
    # width and height are within 4 % + 1 px of the predicted silhouette (the check allows
    # 8 % + 2 px)
    robot = (0.0, 0.0, 0.5)
    n = 0
    for range_m in (0.5, 1.0, 1.7, 2.5):
        for brg in (-40.0, -20.0, 0.0, 15.0, 35.0):
            for dz in (-0.2, 0.0, 0.2):
                sc = Scene(pool_size_m=(6.0, 8.0, 1.2), start_from_corner_m=(1.0, 4.0), robot_start_m=robot,
                           obstacles=(Obstacle("sphere", at(robot, range_m, brg, dz), 0.125, color_rgb=RED),))
                for b, m in sphere_blobs(sc):
                    e = GEOM.sphere_extent(m[0], m[1], m[2], 0.125)
                    assert abs(b.w() - e[0]) <= 0.04 * e[0] + 1.0, (range_m, brg, dz, b.w(), e)
                    assert abs(b.h() - e[1]) <= 0.04 * e[1] + 1.0, (range_m, brg, dz, b.h(), e)
                    assert whole(b, m)
                    n += 1
    assert n >= 45, "the cases away from the border (49 of 60: near ones at the side touch it)"


def test_two_merged_spheres_and_one_cut_by_the_surface_are_not_whole():
    robot = (0.0, 0.0, 0.3)
    pool = dict(pool_size_m=(6.0, 8.0, 1.2), start_from_corner_m=(1.0, 4.0), robot_start_m=robot)
    # D1 at 0.8 m (9 deg across) in front of S1 at 1.8 m (4 deg), 10 and 12 deg apart: one
    # blob, the area method 5-7 cm off D1; 6 deg apart only a sliver of S1 shows: whole,
    # and within 1 cm
    front = at(robot, 0.8, 8.0)
    for back_deg, ok in ((18.0, False), (20.0, False), (14.0, True)):
        sc = Scene(**pool, obstacles=(Obstacle("sphere", front, 0.125, color_rgb=RED),
                                      Obstacle("sphere", at(robot, 1.8, back_deg), 0.125, color_rgb=RED)))
        (b, m), = sphere_blobs(sc)
        d = math.dist(np.asarray(m[:3]), np.asarray(front) - np.asarray(robot) - LENS)
        assert whole(b, m) == ok, back_deg
        assert (d <= 0.01) if ok else (d >= 0.05), f"the area method is {d:.3f} m off at {back_deg} deg"
    # half above the water (centred at the surface, 1.5 m ahead): the area method over 10 % far
    sc = Scene(**pool, obstacles=(Obstacle("sphere", (1.7, 0.0, 0.0), 0.125, color_rgb=RED),))
    (b, m), = sphere_blobs(sc)
    rng = float(np.linalg.norm(m[:3]))
    assert rng >= 1.1 * math.dist((1.7, 0.0, 0.0), np.asarray(robot) + LENS)
    assert not whole(b, m)
    # the same sphere 0.2 m deeper, whole
    sc = Scene(**pool, obstacles=(Obstacle("sphere", (1.7, 0.0, 0.2), 0.125, color_rgb=RED),))
    (b, m), = sphere_blobs(sc)
    assert whole(b, m)


def passing_in_front():
    # D1 crosses 1.0 m ahead at 0.1 m/s, in front of a still S1 2.0 m ahead, 0.6 m to the
    # right: their blobs merge for about a second on either side of D1 hiding S1
    return Scene(robot_start_m=(0.0, 0.0, 0.2), obstacles=(
        Obstacle("sphere", (1.0, -0.3, 0.2), 0.125, velocity_mps=(0.0, 0.1, 0.0), color_rgb=RED),
        Obstacle("sphere", (2.0, 0.6, 0.2), 0.125, color_rgb=RED)))


def test_a_sphere_passing_in_front_of_another_of_its_colour_keeps_its_track():
    # one track for D1 all along, within 5 cm and (after 1 s) 0.035 m/s of the truth; the
    # pipeline before this check: two tracks, 14 cm and 0.083 m/s (four times its sigma_v)
    pairs, _ = measure.run(passing_in_front(), 9.0, seed=3)
    d1 = [p for p in pairs if p.truth_id == 0 and not p.msg.flags & FLAG_LOST]
    s1 = [p for p in pairs if p.truth_id == 1 and not p.msg.flags & FLAG_LOST]
    assert len(d1) >= 120 and len(s1) >= 40
    assert {p.msg.id for p in d1} == {d1[0].msg.id}, "one track through the merge"
    assert max(p.position_error() for p in d1) <= 0.05
    first = d1[0].t_s
    assert max(p.velocity_error() for p in d1 if p.t_s >= first + 1.0) <= 0.035
    # S1 is measured only whole: every report of it within 1 cm
    assert max(p.position_error() for p in s1) <= 0.01
    # D1's track was held through frames it was not measured in: between 4.0 and 5.0 s (S1
    # partly behind it) its reports keep coming every frame
    times = sorted(p.t_s for p in d1 if 4.0 <= p.t_s <= 5.0)
    assert len(times) >= 19


def test_the_hold_under_micropython_gives_the_same_bytes(tmp_path):
    from sur import dialect
    mav = dialect.load().MAVLink(None)
    mav.robust_parsing = True
    inputs = replay.record(passing_in_front(), 70, seed=3)   # 2.0-5.5 s
    path = replay.write_inputs(inputs, tmp_path / "merge.json")
    cpy = replay.replay_cpython(path)
    assert cpy.out == replay.replay_micropython(path).out
    obst = [m for data in cpy.out for m in (mav.parse_buffer(data) or []) if m.get_type() == "SUR_OBSTACLE"]
    near = [m for m in obst if math.hypot(m.x, m.y) < 1.5 and not m.flags & FLAG_LOST]
    assert len(near) >= 60 and len({m.id for m in near}) == 1
