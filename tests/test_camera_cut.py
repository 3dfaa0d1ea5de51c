"""A near sphere at the edge of the view (camgeom.Pinhole.measure_cut): cut by the frame at a
corner, or at one side with its top and bottom tangent points beyond the border, which
measure_clipped refuses. Its silhouette, cut as the frame cuts it, is fitted to the blob's box,
pixels and centroid. In Figs. 32-33 the robot swam into S1 with S1 in view for the last 2.5 s
as such a blob, and no measurement came out (13 of the 14 S1 contacts over 32 seeds,
docs/camera.md). Here: rendered spheres 0.3-1.0 m from the lens at 36-56 deg, within stated
bounds and their sigma; what is no sphere refused; the same numbers under MicroPython; and the
pipeline tracking a sphere that comes at the robot from the edge of the view."""

from __future__ import annotations

import math

import numpy as np

from camera_views import CFG, GEOM, LENS, SPHERE, blobs, scene
from hil.camera import replay


def biggest_blob(sc):
    bl = blobs(sc)
    return max(bl, key=lambda b: b.pixels()) if bl else None


def clipped(b):
    return GEOM.measure_clipped(b, SPHERE, CFG["CLIP_EDGE_SIGMA_PX"], CFG["CLIP_MIN_W_PX"], CFG["CLIP_MIN_H_PX"],
                                CFG["BORDER_PX"])


def cut(b, cls=SPHERE):
    return GEOM.measure_cut(b, cls, CFG["CLIP_EDGE_SIGMA_PX"], CFG["CUT_AREA_SIGMA"], CFG["CUT_MAX_RMS"],
                            CFG["CUT_MAX_REL_SIGMA"], CFG["CUT_ROWS"], CFG["BORDER_PX"])


def test_near_spheres_cut_by_the_frame_are_fitted():
    # 0.3-1.0 m from the lens (the robot's surface 0.07 m behind the lens: 0.3 m is a
    # clearance of ~0.1 m), 36-56 deg, 0.15 m above and below the lens, both sides: every blob
    # the frame cuts and measure_clipped refuses is fitted, range within 3.5 %, bearing within
    # 0.6 deg, height within 1 cm, each within 1.5 of its own 1-sigma
    rows = []
    for range_m in (0.3, 0.4, 0.5, 0.7, 1.0):
        for brg in (36.0, 44.0, 48.0, 52.0, 56.0):
            for dz in (-0.15, 0.0, 0.15):
                for side in (-1, 1):
                    sc, rel = scene(range_m, side * brg, dz)
                    b = biggest_blob(sc)
                    if b is None or not GEOM.truncated(b, CFG["BORDER_PX"]) or clipped(b) is not None:
                        continue
                    m = cut(b)
                    assert m is not None, (range_m, side * brg, dz, b.x(), b.y(), b.w(), b.h())
                    p = np.asarray(m[:3])
                    d, dt = float(np.linalg.norm(p)), float(np.linalg.norm(rel))
                    e = d / dt - 1.0
                    brg_e = math.degrees(math.atan2(p[1], p[0]) - math.atan2(rel[1], rel[0]))
                    assert abs(e) <= 0.035, (range_m, side * brg, dz, e)
                    assert abs(brg_e) <= 0.6, (range_m, side * brg, dz, brg_e)
                    assert abs(p[2] - rel[2]) <= 0.01, (range_m, side * brg, dz, p[2], rel[2])
                    assert abs(d - dt) <= 1.5 * m[3], (range_m, side * brg, dz, d - dt, m[3])
                    corner = b.y() < CFG["BORDER_PX"] or b.y() + b.h() > CFG["HEIGHT"] - CFG["BORDER_PX"]
                    rows.append((range_m, corner, e, m[3] / d))
    # the cases: most of the grid, corners among them, at every range
    assert len(rows) >= 100, len(rows)
    assert sum(r[1] for r in rows) >= 40
    assert {r[0] for r in rows} == {0.3, 0.4, 0.5, 0.7, 1.0}
    # the reported sigma is an honest bound, not a blanket: under 10 % of the range in most
    assert float(np.median([r[3] for r in rows])) <= 0.05


def test_what_is_no_cut_sphere_is_refused():
    class B:  # a hand-made blob: x, y, w, h, pixels, centroid
        def __init__(self, x, y, w, h, pixels, cx=None, cy=None):
            self.v = (x, y, w, h, pixels, x + w / 2 - 0.5 if cx is None else cx, y + h / 2 - 0.5 if cy is None else cy)
        def x(self): return self.v[0]
        def y(self): return self.v[1]
        def w(self): return self.v[2]
        def h(self): return self.v[3]
        def pixels(self): return self.v[4]
        def cxf(self): return float(self.v[5])
        def cyf(self): return float(self.v[6])

    W, H = CFG["WIDTH"], CFG["HEIGHT"]
    b = biggest_blob(scene(0.4, 44.0, -0.15)[0])        # a corner cut, fitted
    assert b.y() == 0 and b.x() + b.w() == W
    good = B(b.x(), b.y(), b.w(), b.h(), b.pixels(), b.cxf(), b.cyf())
    assert cut(good) is not None
    # a full rectangle in the corner (no sphere's silhouette fills its box)
    assert cut(B(b.x(), 0, b.w(), b.h(), b.w() * b.h())) is None
    # the same box with a third of the pixels (no sphere's cut is that thin)
    assert cut(B(b.x(), 0, b.w(), b.h(), b.pixels() // 3)) is None
    # the right pixels with the centroid 15 px off
    assert cut(B(b.x(), 0, b.w(), b.h(), b.pixels(), b.cxf() - 15, b.cyf())) is None
    # other shapes: a hemisphere and a cylinder are not fitted as spheres
    for cls in CFG["CLASSES"][1:]:
        assert cut(good, cls) is None
    # the floors: the pipeline fits no blob under CLIP_MIN_W_PX x CLIP_MIN_H_PX (pipeline.measure)
    assert CFG["CLIP_MIN_W_PX"] >= 6 and CFG["CLIP_MIN_H_PX"] >= 10
    assert CFG["CUT_MAX_RMS"] <= 3.0 and CFG["CUT_MAX_REL_SIGMA"] <= 0.3


def test_same_numbers_under_micropython_as_under_cpython(tmp_path):
    assert replay.wasm_available() is None, replay.wasm_available()
    recs = []
    for range_m, brg, dz in ((0.3, 44.0, -0.15), (0.4, -48.0, 0.15), (0.5, 52.0, 0.0), (0.7, -44.0, 0.0),
                             (1.0, 48.0, 0.15)):
        b = biggest_blob(scene(range_m, brg, dz)[0])
        assert GEOM.truncated(b, CFG["BORDER_PX"]) and clipped(b) is None
        recs.append([b.x(), b.y(), b.w(), b.h(), b.pixels(), b.cxf(), b.cyf(), b.code()])
    cpy, mpy = replay.measure_both(recs, tmp_path / "blobs.json")  # Camera.measure, bit for bit
    assert (cpy[0], mpy[0]) == ("impl cpython", "impl micropython")
    assert len(cpy) == len(recs) + 1
    assert all(line != "none" for line in cpy[1:]), cpy
    assert cpy[1:] == mpy[1:], "bit for bit: the WebAssembly port computes in double precision"


def test_pipeline_tracks_a_near_sphere_coming_from_the_edge_of_the_view(tmp_path):
    # a sphere 0.75 m from the lens at 47 deg right, coming at the lens at 0.1 m/s: cut at the
    # right border all the way in, then at the corner (it is 0.15 m above the lens); the
    # pipeline without the fit reported nothing after the first frames
    from sur import dialect
    mav = dialect.load().MAVLink(None)
    mav.robust_parsing = True
    inputs = replay.record(scene(0.75, 47.0, dz=-0.15, speed=0.1)[0], 40, seed=2)
    path = replay.write_inputs(inputs, tmp_path / "near.json")
    out = replay.replay_cpython(path).out
    obst = [m for data in out for m in (mav.parse_buffer(data) or []) if m.get_type() == "SUR_OBSTACLE"]
    assert len(obst) >= 30, len(obst)
    u = np.array([math.cos(math.radians(47.0)), math.sin(math.radians(47.0)), 0.0])
    for m in obst[-10:]:
        t = m.time_boot_ms / 1000.0
        truth = (0.75 - 0.1 * t) * u + np.array([0.0, 0.0, -0.15])
        p = np.array([m.x, m.y, m.z]) - LENS
        assert float(np.linalg.norm(p - truth)) <= 0.05, (t, p, truth)
