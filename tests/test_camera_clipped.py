"""A sphere cut by the left or right frame border (camgeom.Pinhole.measure_clipped): measured
from its top, bottom and inner edges on rendered frames, at bearings 40-50 deg from the lens
on both sides, with range and bearing errors within stated bounds and inside its reported
sigma; the same numbers under MicroPython; slivers and other cuts refused; and the pipeline
tracks such a sphere where it used to drop it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from camera_views import CFG, GEOM, LENS, SPHERE, YELLOW, blobs, scene
from hil.camera import replay


def clipped(b, cls=SPHERE):
    return GEOM.measure_clipped(b, cls, CFG["CLIP_EDGE_SIGMA_PX"], CFG["CLIP_MIN_W_PX"], CFG["CLIP_MIN_H_PX"],
                                CFG["BORDER_PX"])


def errors(m, rel):
    p = np.asarray(m[:3])
    d, dt = float(np.linalg.norm(p)), float(np.linalg.norm(rel))
    brg = math.degrees(math.atan2(p[1], p[0]) - math.atan2(rel[1], rel[0]))
    return (d - dt) / dt, brg, m[3] / d


def test_edge_solve_gives_the_area_range_on_whole_blobs():
    # the three-tangent solve applied to whole blobs (either side edge as the "inner" one)
    # against the area method and the truth, 0.75-2.5 m, -35..30 deg, 0.15 m above and below
    # the lens: range within 6 % of the truth (single frames: the edges' 1-sigma is ~3.5 % at
    # 2.5 m, 20 px high), and on average within 2 % of the area method's; direction within
    # 0.35 deg; the area method itself within 2 % and 0.1 deg
    n = 0
    diff = []
    for range_m in (0.75, 1.5, 2.5):
        for brg in (-35.0, -20.0, 0.0, 15.0, 30.0):
            for dz in (-0.15, 0.0, 0.15):
                sc, rel = scene(range_m, brg, dz)
                (b,) = blobs(sc)
                assert not GEOM.truncated(b, CFG["BORDER_PX"])
                area = np.asarray(GEOM.measure(b, SPHERE, CFG["BEARING_SIGMA_PX"], CFG["AREA_SIGMA_K"])[:3])
                assert abs(np.linalg.norm(area) / np.linalg.norm(rel) - 1) <= 0.02
                assert math.degrees(math.acos(min(1.0, float(area @ rel) / np.linalg.norm(area) / np.linalg.norm(rel)))) <= 0.1
                for side, u in ((-1, b.x() + b.w()), (1, b.x())):
                    edge = np.asarray(GEOM.cone_centre(b.y(), b.y() + b.h(), float(u), side, SPHERE["radius_m"]))
                    d_e, d_t = np.linalg.norm(edge), np.linalg.norm(rel)
                    assert abs(d_e / d_t - 1) <= 0.06, (range_m, brg, dz, side, d_e, d_t)
                    diff.append(d_e / np.linalg.norm(area) - 1)
                    cosang = float(edge @ rel) / (d_e * d_t)
                    assert math.degrees(math.acos(min(1.0, cosang))) <= 0.35, (range_m, brg, dz, side)
                    n += 1
    assert n == 90
    assert abs(float(np.mean(diff))) <= 0.02 and float(np.mean(np.abs(diff))) <= 0.025


# bearing from the lens, degrees: 40 to 50 on each side; the camera measures the cut sphere
# while its silhouette's top and bottom points are in view (its centre about 1-3 deg inside
# the edge, depending on range), and refuses it beyond
@pytest.mark.parametrize("range_m", [0.75, 1.0, 1.5, 2.0, 2.5])
def test_sphere_cut_at_the_left_and_right_border_bearing_40_to_50(range_m):
    rows = []
    for side in (-1, 1):
        for brg in (40.0, 41.0, 42.0, 43.0, 44.0, 45.0, 46.0, 48.0, 50.0):
            for dz in (0.0, 0.15):
                sc, rel = scene(range_m, side * brg, dz)
                bl = blobs(sc)
                if not bl:
                    continue
                b = max(bl, key=lambda b: b.pixels())
                if not GEOM.truncated(b, CFG["BORDER_PX"]):
                    continue  # whole: the area method (tests/test_camera_scenes.py)
                assert GEOM.clip_side(b, CFG["BORDER_PX"]) == side
                m = clipped(b)
                if m is None:
                    continue
                e_rng, e_brg, sig = errors(m, rel)
                rows.append((side, brg, dz, e_rng, e_brg, sig))
                # bounds: range within 4 % and within 2.5 of its own 1-sigma; bearing 0.4 deg
                assert abs(e_rng) <= 0.04, (side, brg, dz, e_rng)
                assert abs(e_rng) <= 2.5 * sig, (side, brg, dz, e_rng, sig)
                assert abs(e_brg) <= 0.4, (side, brg, dz, e_brg)
                assert abs(m[2] - rel[2]) <= 0.01
                assert 0.005 <= sig <= 0.12
    # measured on both sides over at least 2 bearings each (1-deg steps), up to 43 deg or more
    for side in (-1, 1):
        got = {r[1] for r in rows if r[0] == side}
        assert len(got) >= 2 and max(got) >= 43.0, (side, sorted(got))
    # the reported sigma covers the error over the lot (rms of error / sigma; the sigma is
    # twice the single-frame spread, config.CLIP_EDGE_SIGMA_PX: about 0.5 expected)
    z = np.array([r[3] / r[5] for r in rows])
    assert 0.2 <= float(np.sqrt(np.mean(z * z))) <= 1.0, z


def test_slivers_and_other_cuts_are_refused():
    # a sphere mostly outside the view: a sliver, refused (its top and bottom rows are the
    # cut's, not tangents), on both sides
    for range_m, brg in ((2.0, 47.0), (1.0, 48.0), (1.0, 46.0), (0.75, 45.0), (1.5, 46.0)):
        for side in (-1, 1):
            (b,) = blobs(scene(range_m, side * brg)[0])
            assert GEOM.clip_side(b, CFG["BORDER_PX"]) == side
            assert clipped(b) is None, (range_m, side * brg, b.x(), b.w(), b.h())
    # the minimum size: a small sphere (r 0.04 m) cut at 2.5 m: 8 px high, below CLIP_MIN_H_PX
    bl = blobs(scene(2.5, 43.5, radius=0.04)[0])
    assert all(clipped(b) is None for b in bl)

    class B:  # a hand-made blob: x, y, w, h
        def __init__(self, x, y, w, h):
            self.v = (x, y, w, h)
        def x(self): return self.v[0]
        def y(self): return self.v[1]
        def w(self): return self.v[2]
        def h(self): return self.v[3]

    H, W = CFG["HEIGHT"], CFG["WIDTH"]
    good = B(0, 106, 24, 28)          # the sphere at 2 m, 44 deg left (rendered)
    assert clipped(good) is not None and clipped(B(W - 24, 106, 24, 28)) is not None
    assert clipped(B(0, 106, 12, 28)) is None, "less than about half the disc: its top is cut"
    # the floors: with the minimum width or height just above this blob's, it is refused
    assert GEOM.measure_clipped(good, SPHERE, 0.5, 25, CFG["CLIP_MIN_H_PX"], 1) is None
    assert GEOM.measure_clipped(good, SPHERE, 0.5, CFG["CLIP_MIN_W_PX"], 29, 1) is None
    assert GEOM.measure_clipped(good, SPHERE, 0.5, 24, 28, 1) is not None
    assert CFG["CLIP_MIN_W_PX"] >= 6 and CFG["CLIP_MIN_H_PX"] >= 10
    assert clipped(B(0, 0, 24, 28)) is None, "touches the top too"
    assert clipped(B(0, H - 28, 24, 28)) is None, "touches the bottom too"
    assert clipped(B(0, 106, W, 28)) is None, "both sides"
    assert clipped(B(10, 106, 24, 28)) is None, "not cut at all"
    hemi = CFG["CLASSES"][1]
    assert clipped(good, hemi) is None, "a hemisphere cut at the side stays truncated"
    assert clipped(good, CFG["CLASSES"][2]) is None, "a cylinder needs only its width whole"
    # a hemisphere cut at the side: not measured, through the whole pipeline check below too
    (b,) = blobs(scene(1.5, 42.0, shape="hemisphere", radius=0.15, color=YELLOW)[0], code=2)
    assert GEOM.truncated(b, CFG["BORDER_PX"]) and clipped(b, hemi) is None


def test_same_numbers_under_micropython_as_under_cpython(tmp_path):
    assert replay.wasm_available() is None, replay.wasm_available()
    recs = []
    for range_m, brg, dz in ((0.75, -41.0, 0.0), (1.0, 42.0, 0.15), (1.5, -43.0, -0.1), (2.0, 44.0, 0.0),
                             (2.5, -44.0, 0.1), (1.0, 48.0, 0.0), (1.5, 20.0, 0.0)):
        recs += [[b.x(), b.y(), b.w(), b.h(), b.pixels(), b.cxf(), b.cyf(), b.code()]
                 for b in blobs(scene(range_m, brg, dz)[0])]
    cpy, mpy = replay.measure_both(recs, tmp_path / "blobs.json")  # Camera.measure, bit for bit
    assert (cpy[0], mpy[0]) == ("impl cpython", "impl micropython")
    assert len(cpy) == len(recs) + 1
    assert sum(line != "none" for line in cpy[1:]) >= 6, "the clipped ones and the whole one measured"
    assert cpy[1:] == mpy[1:], "bit for bit: the WebAssembly port computes in double precision"


def test_pipeline_tracks_a_sphere_cut_at_the_border_under_both_interpreters(tmp_path):
    # a sphere approaching at 0.05 m/s along 42 deg right of the lens axis from 1.3 m: cut at
    # the right border all the way (the old pipeline reported nothing); the same bytes under
    # MicroPython as under CPython
    from sur import dialect
    mav = dialect.load().MAVLink(None)
    mav.robust_parsing = True

    def reports(bearing_deg, name, micropython=False):
        inputs = replay.record(scene(1.3, bearing_deg, speed=0.05)[0], 40, seed=2)
        path = replay.write_inputs(inputs, tmp_path / name)
        cpy = replay.replay_cpython(path)
        if micropython:
            assert cpy.out == replay.replay_micropython(path).out
        return [m for data in cpy.out for m in (mav.parse_buffer(data) or []) if m.get_type() == "SUR_OBSTACLE"]

    obst = reports(42.0, "cut.json", micropython=True)
    whole = reports(30.0, "whole.json")
    assert len(obst) >= 35, "confirmed after 3 frames, then every frame"
    # the clipped measurements' larger sigma reaches the report: the track's sigma_pos
    # (both have the measurement-noise floor, 3 % / 1.5 % of the range, in quadrature, which
    # narrows the gap: 1.5 times before it)
    assert np.mean([m.sigma_pos for m in obst[-10:]]) >= 1.15 * np.mean([m.sigma_pos for m in whole[-10:]])
    for m in obst[-10:]:
        p = np.array([m.x, m.y, m.z]) - LENS
        d = float(np.linalg.norm(p))
        t = m.time_boot_ms / 1000.0
        d_true = 1.3 - 0.05 * t
        assert abs(d / d_true - 1) <= 0.04
        assert abs(math.degrees(math.atan2(p[1], p[0])) - 42.0) <= 0.4
