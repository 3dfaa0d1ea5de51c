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

The obstacle-free background depends only on the camera pose: it is traced on 2 x 2 pixel
blocks and cached for the last pose, so a still camera pays only for the obstacles' pixels
(each traced at full resolution inside the image box of its bounding box's corners).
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
BG_BLOCK = 2


def rot_zyx(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _rotate(v: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Rows of ``v`` rotated by R (``v @ R.T``) without BLAS: numpy's BLAS matmul, called from
    the camera script's thread, was found to cost several milliseconds more per frame than
    these three multiply-adds (OpenBLAS's worker threads against the GIL hand-over)."""
    return v[:, 0:1] * R[:, 0][None, :] + v[:, 1:2] * R[:, 1][None, :] + v[:, 2:3] * R[:, 2][None, :]


class Renderer:
    """``render(lens_pos_W, R_WB, obstacles)`` -> (H, W) uint16 RGB565."""

    def __init__(self, scene, seed: int = 0, noise: bool = True):
        self.scene = scene
        w, h = scene.camera.resolution
        self.w, self.h = w, h
        f = (w / 2.0) / math.tan(math.radians(scene.camera.hfov_deg) / 2.0)
        self.f, self.cu, self.cv = f, w / 2.0, h / 2.0
        u = (np.arange(w) + 0.5 - w / 2.0) / f
        v = (np.arange(h) + 0.5 - h / 2.0) / f
        rays = np.empty((h, w, 3), dtype=np.float64)
        rays[..., 0] = 1.0
        rays[..., 1] = u[None, :]
        rays[..., 2] = v[:, None]
        rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
        self.rays_b = rays.reshape(-1, 3)
        # the background is traced at the centres of 2 x 2 pixel blocks (a quarter of the
        # rays) and repeated: walls and floor are smooth but for the tile grout lines
        hb, wb = h // BG_BLOCK, w // BG_BLOCK
        ub = (np.arange(wb) * BG_BLOCK + BG_BLOCK / 2.0 - w / 2.0) / f
        vb = (np.arange(hb) * BG_BLOCK + BG_BLOCK / 2.0 - h / 2.0) / f
        rb = np.empty((hb, wb, 3), dtype=np.float32)
        rb[..., 0] = 1.0
        rb[..., 1] = ub[None, :]
        rb[..., 2] = vb[:, None]
        rb /= np.linalg.norm(rb, axis=-1, keepdims=True)
        self.rays_bg = rb.reshape(-1, 3)
        self._bg_shape = (hb, wb)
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
        """(hit distance, final colour after the water), per pixel, of the empty pool; kept
        for the last pose."""
        key = (tuple(np.round(o, 6)), tuple(np.round(R, 6).ravel()))
        if key == self._bg_key:
            return self._bg
        self.stats["background_renders"] += 1
        d = _rotate(self.rays_bg, R.astype(np.float32))
        of = o.astype(np.float32)
        lo = np.array([b[0] for b in self.box], dtype=np.float32) - of
        hi = np.array([b[1] for b in self.box], dtype=np.float32) - of
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = np.where(d > 0, hi, lo) / d
        np.copyto(ta, np.float32(np.inf), where=~(ta >= 0))
        axis = np.argmin(ta, axis=1)
        t = np.maximum(ta[np.arange(ta.shape[0]), axis], np.float32(1e-3))
        p = of + d * t[:, None]
        frac = p - np.floor(p * np.float32(1.0 / TILE_M)) * np.float32(TILE_M)
        g3 = (frac < GROUT_M) | (frac > TILE_M - GROUT_M)           # near a tile edge, per coordinate
        g3[np.arange(p.shape[0]), axis] = False                       # only the in-plane ones count
        grout = g3.any(axis=1)
        col = np.where(grout[:, None], GROUT_RGB[None, :], TILE_RGB[None, :]).astype(np.float32)
        surface = (axis == 2) & (d[:, 2] < 0)  # the water surface, from below
        # light dimmed by the depth of the lit point, then the water along the ray: one exp
        zl = np.where(surface, np.float32(0.0), np.clip(p[:, 2], 0, None))
        att = np.exp(-ATTENUATION_PER_M[None, :] * t[:, None])
        lit_att = np.exp(-ATTENUATION_PER_M[None, :] * (zl + t)[:, None])
        col[surface] = SURFACE_RGB
        k = np.where(surface, np.float32(1.0), np.float32(0.9))[:, None]
        final = col * k * lit_att + WATER_RGB[None, :] * (1.0 - att)
        hb, wb = self._bg_shape
        t_full = np.repeat(np.repeat(t.reshape(hb, wb), BG_BLOCK, 0), BG_BLOCK, 1)
        c_full = np.repeat(np.repeat(final.reshape(hb, wb, 3), BG_BLOCK, 0), BG_BLOCK, 1)
        self._bg_key = key
        self._bg = (t_full[: self.h, : self.w].reshape(-1), c_full[: self.h, : self.w].reshape(-1, 3))
        return self._bg

    def _candidates(self, o, R, ob):
        """Flat pixel indices whose rays may meet obstacle ``ob``: the image box of its
        axis-aligned bounding box, clipped at a near plane (None when it is wholly behind)."""
        c = np.asarray(ob.center_m, dtype=np.float64)
        hz = ob.radius_m if ob.shape == "sphere" else ob.half_height_m
        if ob.shape == "hemisphere":
            c = c + np.array([0.0, 0.0, ob.radius_m / 2.0])
            hz = ob.radius_m / 2.0
        ext = np.array([ob.radius_m, ob.radius_m, hz])
        corners = c + ext * np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        cb = (corners - o) @ R           # rows: R^T (corner - o)
        near = 0.02
        if (cb[:, 0] <= near).all():
            return None
        if (cb[:, 0] <= near).any():
            # clip the box's edges at the near plane: the visible part lies in the hull of
            # the corners in front and the edges' crossings of the plane
            pts = [cb[i] for i in range(8) if cb[i, 0] > near]
            for i in range(8):
                for bit in (1, 2, 4):
                    j = i ^ bit
                    if j < i:
                        continue
                    a, b = cb[i], cb[j]
                    if (a[0] > near) != (b[0] > near):
                        s_ = (near - a[0]) / (b[0] - a[0])
                        pts.append(a + s_ * (b - a))
            cb = np.array(pts)
        u = self.cu + self.f * cb[:, 1] / cb[:, 0]
        v = self.cv + self.f * cb[:, 2] / cb[:, 0]
        i0, i1 = max(int(u.min()) - 1, 0), min(int(math.ceil(u.max())) + 1, self.w)
        j0, j1 = max(int(v.min()) - 1, 0), min(int(math.ceil(v.max())) + 1, self.h)
        if i1 <= i0 or j1 <= j0:
            return None
        return (np.arange(j0, j1)[:, None] * self.w + np.arange(i0, i1)[None, :]).ravel()

    # ------------------------------------------------------------ obstacles
    @staticmethod
    def _sphere(o, d, c, r):
        oc = c - o
        b = d[:, 0] * oc[0] + d[:, 1] * oc[1] + d[:, 2] * oc[2]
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
        """(H, W, 3) float32 8-bit levels, before noise and quantisation."""
        o = np.asarray(lens_pos_w, dtype=np.float64)
        R = np.asarray(R_wb, dtype=np.float64)
        t, col = self._background(o, R)
        copied = False
        for ob in obstacles:
            cand = self._candidates(o, R, ob)
            if cand is None:
                continue
            idx_all = np.arange(self.w * self.h) if isinstance(cand, slice) else cand
            d = _rotate(self.rays_b[idx_all], R)
            to, nrm = self._hits(o, d, ob)
            near = to < t[idx_all]
            if not near.any():
                continue
            if not copied:
                t = t.copy()
                col = col.copy()
                copied = True
            idx = idx_all[near]
            tn = to[near]
            pts = o + d[near] * tn[:, None]
            shade = AMBIENT + DIFFUSE * np.clip(-nrm[near, 2], 0.0, None)
            light = np.exp(-ATTENUATION_PER_M[None, :] * np.clip(pts[:, 2:3], 0, None).astype(np.float32))
            c = np.asarray(ob.color_rgb, dtype=np.float32)[None, :] * (shade[:, None] * light).astype(np.float32)
            att = np.exp(-ATTENUATION_PER_M[None, :] * tn[:, None].astype(np.float32))
            col[idx] = c * att + WATER_RGB[None, :] * (1.0 - att)
            t[idx] = tn
        return col.reshape(self.h, self.w, 3)

    def render(self, lens_pos_w, R_wb, obstacles) -> np.ndarray:
        rgb = self.render_rgb(lens_pos_w, R_wb, obstacles)
        if self.noise:
            k = int(self.rng.integers(NOISE_BANK))
            s = int(self.rng.integers(self.w))
            rgb = rgb + np.roll(self._bank[k], s, axis=1)
        q = np.clip(rgb, 0, 255).astype(np.uint16)
        self.stats["frames"] += 1
        return ((q[..., 0] & 0xF8) << 8) | ((q[..., 1] & 0xFC) << 3) | (q[..., 2] >> 3)
