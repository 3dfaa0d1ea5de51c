"""``camera = "model"``: obstacle reports drawn from the error statistics that the bench
measures on the render path (``bench/camera.py`` writes ``hil/camera/model_table.json``;
regenerate with ``python -m bench.camera --table hil/camera/model_table.json``).

Per frame (the scene's fps, after the camera's settle time), for every obstacle in the field
of view and not hidden behind a nearer one (discs in angle), a detection happens with the
table's probability at its range. A sphere whose disc crosses the left or right edge of the
view counts too when the camera script would measure it from its edges
(camgeom.measure_clipped; :func:`side_clip`: its top and bottom inside the frame, its
silhouette's top and bottom points in the visible part, at least CLIP_MIN_W_PX x
CLIP_MIN_H_PX visible), and a sphere cut anywhere else by the frame when the script would fit
its cut silhouette (camgeom.measure_cut; :func:`cut_fit`: at least CUT_MIN_W_PX x
CUT_MIN_H_PX visible), with the table's ``clipped_*`` columns (measured on the render path
on side-clipped views; the fit is within 3.5 % in range on rendered near views,
tests/test_camera_cut.py) in place of the whole view's while its last detection was cut. Tracks
follow the camera's rules (config.py): confirmed after CONFIRM_HITS detections, reported
every frame while alive, reported once with FLAG_LOST EXPIRY_MS after the last detection. A
report is the truth (relative to the robot, body axes; velocity over the water) plus errors:
range bias and 1-sigma (relative), bearing 1-sigma (both angles), velocity 1-sigma per axis,
all interpolated in range, as first-order Gauss-Markov processes (time constants POS_TAU_S,
VEL_TAU_S: a filter's errors are correlated in time); the velocity sigma grows as
sqrt(1 s / track age) for young tracks.
``[sensors].camera.velocity_sigma_mps`` > 0 replaces the table's velocity sigma.
The bytes are packed by the camera's own ``surlink.py``; the autopilot's messages to the
camera are accepted and ignored (the model takes the true pose).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from hil.openmv.board import Board

from .render import rot_zyx

TABLE = Path(__file__).with_name("model_table.json")
POS_TAU_S = 0.3
VEL_TAU_S = 1.0
TABLE_KEYS = ("ranges_m", "p_detect", "range_bias_rel", "range_sigma_rel", "bearing_sigma_deg",
              "velocity_sigma_mps", "sigma_pos_reported_m", "sigma_vel_reported_mps")
# the same statistics for a sphere clipped at the left or right border (camgeom.measure_clipped)
CLIPPED_KEYS = tuple("clipped_" + k for k in TABLE_KEYS[1:])


def load_table(path=TABLE) -> dict:
    doc = json.loads(Path(path).read_text())
    keys = TABLE_KEYS + CLIPPED_KEYS
    missing = [k for k in keys if k not in doc]
    if missing:
        raise ValueError(f"{path}: camera model table lacks {', '.join(missing)}")
    n = len(doc["ranges_m"])
    if n < 2 or any(len(doc[k]) != n for k in keys):
        raise ValueError(f"{path}: every column of the camera model table needs {n} >= 2 rows")
    bad = [k for k in keys if not all(isinstance(x, (int, float)) and math.isfinite(x) for x in doc[k])]
    if bad:
        raise ValueError(f"{path}: camera model table has non-numbers in {', '.join(bad)}")
    for k in ("p_detect", "clipped_p_detect"):
        if not all(0.0 <= x <= 1.0 for x in doc[k]):
            raise ValueError(f"{path}: camera model table's {k} is not a probability")
    return doc


class _Silhouette(NamedTuple):
    u0: float      # the box in pixels: columns
    u1: float
    v0: float      # ... rows
    v1: float
    c0: float      # the centre's direction (unit)
    c1: float
    c2: float
    t0: float      # the tangents of the extreme rows
    t1: float
    w: int         # the frame and the focal length in pixels
    h: int
    f: float


def _silhouette(c, radius_m, cfg: dict, width=None, height=None, f=None):
    """The box of the silhouette of a sphere of ``radius_m`` centred at ``c`` (lens frame,
    body axes: x forward, y right, z down) in pixels, with what the callers need of the
    geometry (_Silhouette); None when the silhouette is no ellipse (it reaches sideways) or
    the lens is inside."""
    w = width or cfg["WIDTH"]
    h = height or cfg["HEIGHT"]
    f = f or (w / 2.0) / math.tan(math.radians(cfg["HFOV_DEG"]) / 2.0)
    dist = float(np.linalg.norm(c))
    if dist <= radius_m:
        return None
    c0, c1, c2 = (float(x) / dist for x in c)
    k = radius_m / dist                      # sin of the cone's half-angle
    den = c0 * c0 - k * k
    if den <= 0.0:
        return None

    def extremes(cx):                        # the lines (rows or columns) that touch the cone
        q = c0 * c0 + cx * cx - k * k
        r = k * math.sqrt(max(q, 0.0))
        return (c0 * cx - r) / den, (c0 * cx + r) / den

    s0, s1 = extremes(c1)
    t0, t1 = extremes(c2)
    return _Silhouette(w / 2.0 + f * s0, w / 2.0 + f * s1, h / 2.0 + f * t0, h / 2.0 + f * t1, c0, c1, c2, t0, t1,
                       w, h, f)


def side_clip(c, radius_m, cfg: dict, width=None, height=None, f=None) -> bool:
    """True when a sphere of ``radius_m`` centred at ``c`` (lens frame, body axes: x forward,
    y right, z down) crosses the left or right frame edge only and the camera script would
    measure it from its edges (camgeom.Pinhole.measure_clipped's tests on its noise-free
    silhouette: the extreme rows inside the frame by BORDER_PX, the top and bottom rows'
    tangent points inside it, the visible part at least CLIP_MIN_W_PX wide and CLIP_MIN_H_PX
    high)."""
    sil = _silhouette(c, radius_m, cfg, width, height, f)
    if sil is None:
        return False
    u0, u1, v0, v1, c0, c1, c2, t0, t1, w, h, f = sil
    border = cfg["BORDER_PX"]
    left, right = u0 < border, u1 > w - border
    if left == right:
        return False                         # whole (the area method), or cut on both sides
    if v0 < border or v1 > h - border:
        return False
    vis_w = u1 if left else w - u0       # the visible part's width
    if vis_w < cfg["CLIP_MIN_W_PX"] or v1 - v0 < cfg["CLIP_MIN_H_PX"]:
        return False
    for t in (t0, t1):                       # the rows' tangent points in the visible part
        p0 = c0 - (t * c0 - c2) * t / (1.0 + t * t)
        if p0 <= 0.0:
            return False
        ut = w / 2.0 + f * c1 / p0
        if ut < border or ut > w - border:
            return False
    return True


def cut_fit(c, radius_m, cfg: dict, width=None, height=None, f=None) -> bool:
    """True when a sphere of ``radius_m`` centred at ``c`` (lens frame) is cut by the frame
    and the camera script would fit its cut silhouette (camgeom.Pinhole.measure_cut, when
    measure_clipped does not take it): the visible part of its silhouette's box at least
    CUT_MIN_W_PX wide and CUT_MIN_H_PX high (the fit converges on every such rendered view of
    tests/test_camera_cut.py)."""
    sil = _silhouette(c, radius_m, cfg, width, height, f)
    if sil is None:
        return False
    u0, u1, v0, v1, w, h = sil.u0, sil.u1, sil.v0, sil.v1, sil.w, sil.h
    border = cfg["BORDER_PX"]
    if u0 >= border and u1 <= w - border and v0 >= border and v1 <= h - border:
        return False                         # whole: the area method
    vis_w = min(u1, w) - max(u0, 0.0)
    vis_h = min(v1, h) - max(v0, 0.0)
    return vis_w >= cfg["CUT_MIN_W_PX"] and vis_h >= cfg["CUT_MIN_H_PX"]


class _Track:
    def __init__(self, tid, t):
        self.id = tid
        self.hits = 0
        self.first_s = t
        self.seen_s = t
        self.e_pos = np.zeros(3)   # (range rel, bearing h, bearing v) in sigma units
        self.e_vel = np.zeros(3)
        self.dynamic = False
        self.last = None
        self.clipped = False       # its last detection was of a clipped sphere


class CameraModel:
    def __init__(self, scene, cfg: dict, seed: int = 0, table: dict | None = None, script_dir=None):
        from .runner import SCRIPT_DIR
        self.scene = scene
        self.cfg = cfg
        self.table = table or load_table()
        self.rng = np.random.default_rng(seed)
        surlink = Board(lambda t: None).load_module(script_dir or SCRIPT_DIR, "surlink")
        self.surlink = surlink
        self.packer = surlink.Packer(cfg["SYSID"], cfg["COMPID"])
        self.period = 1.0 / scene.camera.fps
        w, h = scene.camera.resolution
        self.width, self.height = w, h
        self.f = (w / 2.0) / math.tan(math.radians(scene.camera.hfov_deg) / 2.0)
        self.half_h = math.radians(scene.camera.hfov_deg) / 2.0
        self.half_v = math.atan(math.tan(self.half_h) * h / w)
        self.lens_b = np.asarray(cfg["LENS_OFFSET_B"], dtype=float)
        self.settle_s = cfg["SETTLE_MS"] / 1000.0
        self.k = 0
        self.tracks: dict[int, _Track] = {}
        self.next_id = 0
        self.last_hb = None
        self.out = bytearray()

    def _interp(self, key, r):
        return float(np.interp(r, self.table["ranges_m"], self.table[key]))

    def feed(self, data: bytes) -> None:
        pass  # the model knows the true pose

    def take_output(self) -> bytes:
        data = bytes(self.out)
        self.out.clear()
        return data

    def advance(self, t_s: float, world_at) -> None:
        while (self.k + 1) * self.period <= t_s + 1e-9:
            self.k += 1
            tf = self.k * self.period
            self._frame(tf, *world_at(tf))

    def _visible(self, pose, obstacles):
        R = rot_zyx(*pose[3:])
        lens = np.asarray(pose[:3]) + R @ self.lens_b
        seen = []
        for o in obstacles:
            c = R.T @ (np.asarray(o.center_m) - lens)
            dist = float(np.linalg.norm(c))
            if c[0] <= o.radius_m or dist <= o.radius_m:
                continue
            ang = math.asin(min(o.radius_m / dist, 1.0))
            az = math.atan2(c[1], c[0])
            el = math.atan2(c[2], c[0])
            clipped = False
            if abs(az) + ang > self.half_h or (o.shape != "cylinder" and abs(el) + ang > self.half_v):
                if o.shape != "sphere" or not (
                        side_clip(c, o.radius_m, self.cfg, self.width, self.height, self.f)
                        or cut_fit(c, o.radius_m, self.cfg, self.width, self.height, self.f)):
                    continue
                clipped = True
            seen.append((dist, az, el, ang, o, clipped))
        seen.sort(key=lambda s: s[0])
        out = []
        for i, (dist, az, el, ang, o, clipped) in enumerate(seen):
            hidden = any(math.hypot(az - s2[1], el - s2[2]) + ang <= s2[3] for s2 in seen[:i])
            if not hidden:
                out.append((dist, o, clipped))
        return R, out

    def _frame(self, tf, pose, obstacles):
        cfg = self.cfg
        ms = int(round(tf * 1000))
        if tf < self.settle_s:
            return
        if self.last_hb is None or ms - self.last_hb >= cfg["HEARTBEAT_PERIOD_MS"]:
            self.last_hb = ms
            self.out += self.packer.heartbeat()
        R, vis = self._visible(pose, obstacles)
        for dist, o, clipped in vis:
            if self.rng.random() < self._interp("clipped_p_detect" if clipped else "p_detect", dist):
                tr = self.tracks.get(o.id)
                if tr is None:
                    tr = self.tracks[o.id] = _Track(self.next_id, tf)
                    self.next_id = (self.next_id + 1) & 0xFF
                    tr.e_pos = self.rng.standard_normal(3)
                    tr.e_vel = self.rng.standard_normal(3)
                tr.hits += 1
                tr.seen_s = tf
                tr.last = o
                tr.clipped = clipped
        by_id = {o.id: o for o in obstacles}
        a_p = math.exp(-self.period / POS_TAU_S)
        a_v = math.exp(-self.period / VEL_TAU_S)
        reports = []
        for oid in list(self.tracks):
            tr = self.tracks[oid]
            tr.e_pos = a_p * tr.e_pos + math.sqrt(1 - a_p * a_p) * self.rng.standard_normal(3)
            tr.e_vel = a_v * tr.e_vel + math.sqrt(1 - a_v * a_v) * self.rng.standard_normal(3)
            lost = (tf - tr.seen_s) * 1000.0 > cfg["EXPIRY_MS"]
            if lost:
                del self.tracks[oid]
                if tr.hits < cfg["CONFIRM_HITS"]:
                    continue
            elif tr.hits < cfg["CONFIRM_HITS"]:
                continue
            o = by_id.get(oid, tr.last)  # gone from the world: its last seen state
            reports.append(self._report(tr, o, pose, R, lost))
        reports.sort(key=lambda r: (r[-1], r[0]))
        n_live = 0
        for dist, args, lost in reports:
            if not lost:
                n_live += 1
                if n_live > cfg["MAX_REPORTS_PER_FRAME"]:
                    continue
            self.out += self.packer.obstacle(ms, *args)

    def _report(self, tr, o, pose, R, lost):
        cfg = self.cfg
        sl = self.surlink
        lens_w = np.asarray(pose[:3]) + R @ self.lens_b
        c = R.T @ (np.asarray(o.extent_center_m()) - lens_w)   # lens frame, body axes
        dist = float(np.linalg.norm(c))
        pre = "clipped_" if tr.clipped else ""
        rel = self._interp(pre + "range_bias_rel", dist) + self._interp(pre + "range_sigma_rel", dist) * tr.e_pos[0]
        sb = math.radians(self._interp(pre + "bearing_sigma_deg", dist))
        az = math.atan2(c[1], c[0]) + sb * tr.e_pos[1]
        el = math.atan2(c[2], math.hypot(c[0], c[1])) + sb * tr.e_pos[2]
        d = dist * (1.0 + rel)
        p = np.array([d * math.cos(el) * math.cos(az), d * math.cos(el) * math.sin(az), d * math.sin(el)])
        p_b = p + self.lens_b
        sv = self.scene.camera.velocity_sigma_mps or self._interp(pre + "velocity_sigma_mps", dist)
        age = max(self.k * self.period - tr.first_s, self.period)
        sv_now = sv * max(1.0, math.sqrt(1.0 / age))
        v_b = R.T @ np.asarray(o.velocity_mps) + sv_now * tr.e_vel
        s_pos = self._interp(pre + "sigma_pos_reported_m", dist)
        s_vel = max(self._interp(pre + "sigma_vel_reported_mps", dist), sv_now)
        th = max(cfg["DYNAMIC_SPEED_MIN"], cfg["DYNAMIC_K"] * s_vel)
        speed = float(np.linalg.norm(v_b))
        if tr.dynamic and speed < 0.5 * th:
            tr.dynamic = False
        elif not tr.dynamic and speed > th:
            tr.dynamic = True
        flags = (sl.FLAG_DYNAMIC if tr.dynamic else 0) | (sl.FLAG_LOST if lost else 0)
        half = o.half_height_m
        args = (float(p_b[0]), float(p_b[1]), float(p_b[2]), float(v_b[0]), float(v_b[1]), float(v_b[2]),
                float(o.radius_m), float(half), s_pos, s_vel, 0.005, tr.id, flags)
        return (dist, args, lost)
