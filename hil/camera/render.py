"""The pool seen from the camera (numpy): walls and floor, obstacles, water, light, noise.

Per pixel, a ray from the lens (pixel centres, the pinhole of firmware/openmv/camgeom.py)
meets the nearest of: the pool's walls, floor and water surface (a box), and the obstacles
(analytic sphere, hemisphere with its flat face up, vertical cylinder with caps).

- Surfaces: tiled walls and floor (pale blue tiles, grey grout lines every 0.25 m), the
  surface seen from below bright. Obstacles have their ``color_rgb`` under full light.
- Light: from above, Lambertian on the obstacle (``AMBIENT + DIFFUSE * max(0, -n_z)``), and
  dimmed with depth of the lit point by the water (``exp(-k * z)`` per channel).
- Water: along the ray of length t, per channel ``c * exp(-k t) + water * (1 - exp(-k t))``
  with ``ATTENUATION_PER_M`` (red fades first) and the veiling colour ``WATER_RGB``.
- Sensor: Gaussian noise (``NOISE_SIGMA`` of 8-bit levels) drawn from a seeded bank of
  noise fields (rolled by a random offset each frame), then RGB565 by truncation.

The obstacle-free background depends only on the camera pose and is cached for the last
pose, so a still or slowly stepped camera pays only for the obstacles' pixels.
"""

from __future__ import annotations

import math

import numpy as np

ATTENUATION_PER_M = np.array([0.30, 0.07, 0.05], dtype=np.float32)
WATER_RGB = np.array([20.0, 95.0, 115.0], dtype=np.float32)
TILE_RGB = np.array([150.0, 200.0, 225.0], dtype=np.float32)
GROUT_RGB = np.array([110.0, 130.0, 140.0], dtype=np.float32)
SURFACE_RGB = np.array([190.0, 225.0, 240.0], dtype=np.float32)
TILE_M = 0.25
GROUT_M = 0.012
AMBIENT = 0.65
DIFFUSE = 0.35
NOISE_SIGMA = 2.0
NOISE_BANK = 4


def rot_zyx(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


class Renderer:
    """``render(lens_pos_W, R_WB, obstacles)`` -> (H, W) uint16 RGB565."""

    def __init__(self, scene, seed: int = 0, noise: bool = True):
        self.scene = scene
        w, h = scene.camera.resolution
        self.w, self.h = w, h
        f = (w / 2.0) / math.tan(math.radians(scene.camera.hfov_deg) / 2.0)
        u = (np.arange(w) + 0.5 - w / 2.0) / f
        v = (np.arange(h) + 0.5 - h / 2.0) / f
        rays = np.empty((h, w, 3), dtype=np.float64)
        rays[..., 0] = 1.0
        rays[..., 1] = u[None, :]
        rays[..., 2] = v[:, None]
        rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
        self.rays_b = rays.reshape(-1, 3)
        self.box = scene.pool_box()
        self.rng = np.random.default_rng(seed)
        self.noise = noise
        self._bank = None
        if noise:
            self._bank = (self.rng.standard_normal((NOISE_BANK, h, w, 3), dtype=np.float32)
                          * NOISE_SIGMA)
        self._bg_key = None
        self._bg = None
        self.stats = {"frames": 0, "background_renders": 0}

    # ------------------------------------------------------------ background
    def _background(self, o: np.ndarray, R: np.ndarray):
        key = (tuple(np.round(o, 6)), tuple(np.round(R, 6).ravel()))
        if key == self._bg_key:
            return self._bg
        self.stats["background_renders"] += 1
        d = self.rays_b @ R.T
        n = d.shape[0]
        t = np.full(n, np.inf)
        face = np.zeros(n, dtype=np.int8)
        with np.errstate(divide="ignore", invalid="ignore"):
            for axis in range(3):
                lo, hi = self.box[axis]
                da = d[:, axis]
                th = np.where(da > 0, (hi - o[axis]) / da, np.where(da < 0, (lo - o[axis]) / da, np.inf))
                better = th < t
                t = np.where(better, th, t)
                face = np.where(better, axis * 2 + (da > 0), face)
        t = np.maximum(t, 1e-3)
        p = o[None, :] + d * t[:, None]
        # tiles: grout where either in-plane coordinate is near a tile edge
        col = np.empty((n, 3), dtype=np.float32)
        inplane = {0: (1, 2), 1: (0, 2), 2: (0, 1)}
        axis_of = face // 2
        grout = np.zeros(n, dtype=bool)
        for a, (i, j) in inplane.items():
            m = axis_of == a
            for c in (i, j):
                frac = np.mod(p[m, c], TILE_M)
                g = (frac < GROUT_M) | (frac > TILE_M - GROUT_M)
                grout[np.flatnonzero(m)[g]] = True
        col[:] = TILE_RGB
        col[grout] = GROUT_RGB
        surface = face == 4  # z axis, going up (d_z < 0): the water surface from below
        col[surface] = SURFACE_RGB
        light = np.exp(-ATTENUATION_PER_M[None, :] * np.clip(p[:, 2:3], 0, None).astype(np.float32))
        lit = col * np.where(surface[:, None], 1.0, light * 0.9)
        self._bg_key = key
        self._bg = (d, t, lit.astype(np.float32))
        return self._bg

    # ------------------------------------------------------------ obstacles
    @staticmethod
    def _sphere(o, d, c, r):
        oc = c - o
        b = d @ oc
        disc = b * b - (oc @ oc - r * r)
        ok = disc > 0
        sq = np.sqrt(np.where(ok, disc, 0.0))
        return b - sq, b + sq, ok

    def _hits(self, o, d, ob):
        """(t, normal) of the nearest hit of ``d`` on obstacle state ``ob`` (inf: none)."""
        n = d.shape[0]
        c = np.asarray(ob.center_m, dtype=np.float64)
        r = ob.radius_m
        t = np.full(n, np.inf)
        nrm = np.zeros((n, 3))
        if ob.shape in ("sphere", "hemisphere"):
            bound = np.linalg.norm(c - o) + r
            t0, t1, ok = self._sphere(o, d, c, r)
            idx = np.flatnonzero(ok & (t1 > 1e-6))
            if idx.size == 0:
                return t, nrm
            tt = np.where(t0[idx] > 1e-6, t0[idx], t1[idx])
            pts = o + d[idx] * tt[:, None]
            if ob.shape == "hemisphere":
                keep = pts[:, 2] >= c[2]
                tt = np.where(keep, tt, np.inf)
                with np.errstate(divide="ignore", invalid="ignore"):
                    td = (c[2] - o[2]) / d[idx, 2]
                pd = o + d[idx] * np.where(np.isfinite(td), td, 0)[:, None]
                ondisc = np.isfinite(td) & (td > 1e-6) & \
                    (((pd[:, 0] - c[0]) ** 2 + (pd[:, 1] - c[1]) ** 2) <= r * r) & (td < tt)
                nn = (pts - c) / r
                nn[ondisc] = (0.0, 0.0, -1.0)
                tt = np.where(ondisc, td, tt)
            else:
                nn = (pts - c) / r
            t[idx] = tt
            nrm[idx] = nn
            del bound
            return t, nrm
        # vertical cylinder, axis through (c_x, c_y), z in [c_z - h, c_z + h]
        h = ob.half_height_m
        z0, z1 = c[2] - h, c[2] + h
        ox, oy = o[0] - c[0], o[1] - c[1]
        a = d[:, 0] ** 2 + d[:, 1] ** 2
        b = d[:, 0] * ox + d[:, 1] * oy
        cc = ox * ox + oy * oy - r * r
        disc = b * b - a * cc
        ok = (disc > 0) & (a > 1e-12)
        with np.errstate(divide="ignore", invalid="ignore"):
            ts = np.where(ok, (-b - np.sqrt(np.where(ok, disc, 0))) / a, np.inf)
        zs = o[2] + d[:, 2] * ts
        side = ok & (ts > 1e-6) & (zs >= z0) & (zs <= z1)
        t = np.where(side, ts, np.inf)
        ps = o + d * np.where(side, ts, 0)[:, None]
        nrm[:, 0] = (ps[:, 0] - c[0]) / r
        nrm[:, 1] = (ps[:, 1] - c[1]) / r
        for zc, nz in ((z0, -1.0), (z1, 1.0)):
            with np.errstate(divide="ignore", invalid="ignore"):
                tc = (zc - o[2]) / d[:, 2]
            pc = o + d * np.where(np.isfinite(tc), tc, 0)[:, None]
            cap = np.isfinite(tc) & (tc > 1e-6) & (((pc[:, 0] - c[0]) ** 2 + (pc[:, 1] - c[1]) ** 2) <= r * r) & (tc < t)
            t = np.where(cap, tc, t)
            nrm[cap] = (0.0, 0.0, nz)
        return t, nrm

    # ------------------------------------------------------------ frame
    def render_rgb(self, lens_pos_w, R_wb, obstacles) -> np.ndarray:
        """(H, W, 3) float32 linear-ish 8-bit levels, before noise and quantisation."""
        o = np.asarray(lens_pos_w, dtype=np.float64)
        R = np.asarray(R_wb, dtype=np.float64)
        d, t_bg, lit_bg = self._background(o, R)
        t = t_bg
        col = lit_bg
        copied = False
        for ob in obstacles:
            to, nrm = self._hits(o, d, ob)
            near = to < t
            if not near.any():
                continue
            if not copied:
                t = t.copy()
                col = col.copy()
                copied = True
            idx = np.flatnonzero(near)
            pts = o + d[idx] * to[idx, None]
            shade = AMBIENT + DIFFUSE * np.clip(-nrm[idx, 2], 0.0, None)
            light = np.exp(-ATTENUATION_PER_M[None, :] * np.clip(pts[:, 2:3], 0, None).astype(np.float32))
            col[idx] = np.asarray(ob.color_rgb, dtype=np.float32)[None, :] * (shade[:, None] * light).astype(np.float32)
            t[idx] = to[idx]
        att = np.exp(-ATTENUATION_PER_M[None, :] * t[:, None].astype(np.float32))
        out = col * att + WATER_RGB[None, :] * (1.0 - att)
        return out.reshape(self.h, self.w, 3)

    def render(self, lens_pos_w, R_wb, obstacles) -> np.ndarray:
        rgb = self.render_rgb(lens_pos_w, R_wb, obstacles)
        if self.noise:
            k = int(self.rng.integers(NOISE_BANK))
            s = int(self.rng.integers(self.w))
            rgb = rgb + np.roll(self._bank[k], s, axis=1)
        q = np.clip(rgb, 0, 255).astype(np.uint16)
        self.stats["frames"] += 1
        return ((q[..., 0] & 0xF8) << 8) | ((q[..., 1] & 0xFC) << 3) | (q[..., 2] >> 3)
