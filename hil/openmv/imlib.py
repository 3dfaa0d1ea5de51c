"""The pixel arithmetic of OpenMV's imlib (firmware 4.8) in numpy: RGB565, LAB, find_blobs.

What is reproduced, from imlib's ``blob.c`` / ``imlib.h`` / the ``find_blobs`` docs:

- RGB565 packing from RGB888 by truncation (``(r & 0xF8) << 8 | (g & 0xFC) << 3 | b >> 3``)
  and its expansion back to 8 bits by rounding (``round(v5 * 255 / 31)``, ``round(v6 * 255 / 63)``,
  imlib's ``rb528_table`` / ``g628_table``).
- LAB of an RGB565 pixel as imlib's ``lab_table``: sRGB linearisation, XYZ with the D65 white,
  CIE LAB with floor; L clamped to 0..100, A and B saturated to -128..127.
- ``find_blobs``: one pass per threshold (code ``1 << index``) that seeds on the stride grid
  (``y`` from ``roi.y`` by ``y_stride``, ``x`` from ``roi.x + y % x_stride`` by ``x_stride``)
  and flood-fills the 4-connected region of matching pixels inside the ROI. The visited
  bitmap is shared by all thresholds (a pixel claimed by threshold 0 is not seen by 1), and a
  region without a seed pixel on the grid is not found. Blobs come in seed raster order;
  ``area_threshold`` applies to the bounding box, ``pixels_threshold`` to the pixel count;
  ``merge`` joins blobs whose boxes (the second grown by ``margin``) overlap, repeatedly, as
  blob.c does, OR-ing codes and pixel-weighting centroids.

The region labelling is scipy's (4-connectivity); the statistics are exact integer sums.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

_FOUR = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=bool)


# ---------------------------------------------------------------- RGB565
def rgb888_to_rgb565(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) uint8 -> (...) uint16, by truncation like ``COLOR_R8_G8_B8_TO_RGB565``."""
    rgb = np.asarray(rgb, dtype=np.uint16)
    return ((rgb[..., 0] & 0xF8) << 8) | ((rgb[..., 1] & 0xFC) << 3) | (rgb[..., 2] >> 3)


_R5_TO_R8 = np.array([int(math.floor(i * 255 / 31 + 0.5)) for i in range(32)], dtype=np.uint8)
_G6_TO_G8 = np.array([int(math.floor(i * 255 / 63 + 0.5)) for i in range(64)], dtype=np.uint8)


def rgb565_to_rgb888(px: np.ndarray) -> np.ndarray:
    """(...) uint16 -> (..., 3) uint8, the 5/6-bit fields expanded by rounding."""
    px = np.asarray(px, dtype=np.uint16)
    return np.stack([_R5_TO_R8[px >> 11], _G6_TO_G8[(px >> 5) & 0x3F], _R5_TO_R8[px & 0x1F]], axis=-1)


def _lab_of_rgb888(rgb: np.ndarray) -> np.ndarray:
    c = rgb.astype(np.float64) / 255.0
    lin = np.where(c > 0.04045, ((c + 0.055) / 1.055) ** 2.4, c / 12.92) * 100.0
    r, g, b = lin[..., 0], lin[..., 1], lin[..., 2]
    x = (r * 0.4124 + g * 0.3576 + b * 0.1805) / 95.047
    y = (r * 0.2126 + g * 0.7152 + b * 0.0722) / 100.000
    z = (r * 0.0193 + g * 0.1192 + b * 0.9505) / 108.883

    def f(t):
        return np.where(t > 0.008856, np.cbrt(t), t * 7.787037 + 0.137931)

    fx, fy, fz = f(x), f(y), f(z)
    L = np.clip(np.floor(116.0 * fy) - 16.0, 0, 100)
    A = np.clip(np.floor(500.0 * (fx - fy)), -128, 127)
    B = np.clip(np.floor(200.0 * (fy - fz)), -128, 127)
    return np.stack([L, A, B], axis=-1).astype(np.int16)


_ALL565 = np.arange(65536, dtype=np.uint32).astype(np.uint16)
LAB_TABLE = _lab_of_rgb888(rgb565_to_rgb888(_ALL565))  # (65536, 3) int16: L, A, B
L_TABLE = np.ascontiguousarray(LAB_TABLE[:, 0])
A_TABLE = np.ascontiguousarray(LAB_TABLE[:, 1])
B_TABLE = np.ascontiguousarray(LAB_TABLE[:, 2])


def rgb_to_lab(rgb) -> tuple[int, int, int]:
    """``image.rgb_to_lab``: an RGB888 tuple, through RGB565 as the camera does."""
    px = rgb888_to_rgb565(np.array(rgb, dtype=np.uint8))
    L, A, B = LAB_TABLE[int(px)]
    return int(L), int(A), int(B)


# ---------------------------------------------------------------- thresholds
def parse_threshold(t, grayscale: bool) -> tuple[int, ...]:
    """A threshold tuple as ``py_helper_arg_to_thresholds`` reads it: missing values are the
    full range, values are clamped to the channel's range, and min/max are put in order."""
    vals = [int(v) for v in t]
    if grayscale:
        if len(vals) < 2 and len(vals) != 0:
            raise ValueError("a grayscale threshold needs (min, max)")
        lo, hi = (vals + [0, 255])[:2] if vals else (0, 255)
        lo, hi = max(0, min(lo, 255)), max(0, min(hi, 255))
        return (min(lo, hi), max(lo, hi))
    rng = [(0, 100), (0, 100), (-128, 127), (-128, 127), (-128, 127), (-128, 127)]
    full = [0, 100, -128, 127, -128, 127]
    out = []
    for i in range(6):
        v = vals[i] if i < len(vals) else full[i]
        lo, hi = rng[i]
        out.append(max(lo, min(v, hi)))
    for i in (0, 2, 4):
        a, b = out[i], out[i + 1]
        out[i], out[i + 1] = min(a, b), max(a, b)
    return tuple(out)


def threshold_mask(lab_or_gray, thr: tuple[int, ...], invert: bool) -> np.ndarray:
    if len(thr) == 2:
        g = lab_or_gray
        m = (g >= thr[0]) & (g <= thr[1])
    else:
        L, A, B = lab_or_gray
        m = ((L >= thr[0]) & (L <= thr[1]) & (A >= thr[2]) & (A <= thr[3])
             & (B >= thr[4]) & (B <= thr[5]))
    return ~m if invert else m


# ---------------------------------------------------------------- blobs
class BlobData:
    """The fields of imlib's ``find_blobs_list_lnk_data_t`` that the Python blob exposes."""

    __slots__ = ("x", "y", "w", "h", "pixels", "cxf", "cyf", "rotation", "code", "count",
                 "perimeter", "roundness", "_cx_acc", "_cy_acc", "_rot_x", "_rot_y", "_round_acc")

    def finish_accumulators(self):
        self._cx_acc = self.cxf * self.pixels
        self._cy_acc = self.cyf * self.pixels
        self._rot_x = math.cos(self.rotation) * self.pixels
        self._rot_y = math.sin(self.rotation) * self.pixels
        self._round_acc = self.roundness * self.pixels


def _roundness(a: float, b: float, c: float) -> float:
    div = math.sqrt(b * b + (a - c) * (a - c))
    s = b / div if div else 0.0
    co = (a - c) / div if div else 0.0
    add = (a + c) / 2
    cm = (a - c) / 2
    sm = b / 2
    r = [add + co * cm + s * sm, add + co * cm - s * sm, add - co * cm + s * sm, add - co * cm - s * sm]
    hi, lo = max(r), min(r)
    return lo / hi if hi else 0.0


def _round_half_even(v: float) -> int:
    return int(round(v))  # vcvtr under the default FPSCR mode is round-half-even, like round()


def _perimeter(comp: np.ndarray) -> int:
    """Pixels of the region with a 4-neighbour outside it (an edge-pixel count; imlib's own
    counter is a scanline heuristic of about the same size)."""
    p = np.pad(comp, 1)
    inner = p[1:-1, 1:-1] & p[:-2, 1:-1] & p[2:, 1:-1] & p[1:-1, :-2] & p[1:-1, 2:]
    return int(comp.sum() - inner.sum())


_LUT_CACHE: dict = {}


def match_lut(thresholds: tuple, invert: bool) -> np.ndarray:
    """(65536,) uint32: bit k set when an RGB565 value passes LAB threshold k (cached); the
    same test as :func:`threshold_mask` on the LAB table, done once per threshold set."""
    key = (thresholds, bool(invert))
    lut = _LUT_CACHE.get(key)
    if lut is None:
        lut = np.zeros(65536, dtype=np.uint32)
        for k, thr in enumerate(thresholds):
            m = threshold_mask((L_TABLE, A_TABLE, B_TABLE), thr, invert)
            lut |= m.astype(np.uint32) << np.uint32(k)
        if len(_LUT_CACHE) > 64:
            _LUT_CACHE.clear()
        _LUT_CACHE[key] = lut
    return lut


def find_blobs(channels, shape: tuple[int, int], thresholds, invert=False, roi=None, x_stride=2,
               y_stride=1, area_threshold=10, pixels_threshold=10, merge=False, margin=0,
               threshold_cb=None, merge_cb=None, make_blob=None, rgb565=None):
    """imlib_find_blobs. ``channels`` is ``(L, A, B)`` (int16 arrays) or a grayscale array;
    or give ``rgb565`` (the pixels) and ``channels=None`` to test through :func:`match_lut`.
    ``make_blob(BlobData)`` builds the Python object (for the callbacks and the result)."""
    h_img, w_img = shape
    grayscale = rgb565 is None and not isinstance(channels, tuple)
    if roi is None:
        rx, ry, rw, rh = 0, 0, w_img, h_img
    else:
        rx, ry, rw, rh = (int(v) for v in roi)
        x0, y0 = max(rx, 0), max(ry, 0)
        x1, y1 = min(rx + rw, w_img), min(ry + rh, h_img)
        if x1 <= x0 or y1 <= y0:
            raise ValueError("ROI does not overlap the image")
        rx, ry, rw, rh = x0, y0, x1 - x0, y1 - y0
    x_stride = int(x_stride)
    y_stride = int(y_stride)
    if x_stride < 1 or y_stride < 1:
        raise ValueError("x_stride and y_stride must be >= 1")
    thr_list = [parse_threshold(t, grayscale) for t in thresholds]
    if not thr_list:
        raise ValueError("thresholds must be a non-empty list of tuples")

    if len(thr_list) > 32:
        raise ValueError("at most 32 thresholds")
    sl = (slice(ry, ry + rh), slice(rx, rx + rw))
    bits = None
    if rgb565 is not None:
        bits = match_lut(tuple(thr_list), invert)[rgb565[sl]]
    elif grayscale:
        sub = channels[sl]
    else:
        sub = tuple(c[sl] for c in channels)
    ys = np.arange(ry, ry + rh)[:, None]
    xs = np.arange(rx, rx + rw)[None, :]
    grid = (((ys - ry) % y_stride) == 0) & (xs >= rx + (ys % x_stride)) & \
           (((xs - rx - (ys % x_stride)) % x_stride) == 0)
    visited = np.zeros((rh, rw), dtype=bool)
    out = []
    for code, thr in enumerate(thr_list):
        if bits is not None:
            mask = ((bits >> np.uint32(code)) & np.uint32(1)).astype(bool) & ~visited
        else:
            mask = threshold_mask(sub, thr, invert) & ~visited
        labels, n = ndimage.label(mask, structure=_FOUR)
        if n == 0:
            continue
        seeds = labels[grid & mask]  # raster order of the grid
        found, first = np.unique(seeds, return_index=True)
        order = found[np.argsort(first)]
        objs = ndimage.find_objects(labels)
        for lab in order:
            sy, sx = objs[lab - 1]
            comp = labels[sy, sx] == lab
            visited[sy, sx] |= comp
            bx, by = rx + sx.start, ry + sy.start
            bw, bh = sx.stop - sx.start, sy.stop - sy.start
            yy, xx = np.nonzero(comp)
            xx = xx.astype(np.int64) + bx
            yy = yy.astype(np.int64) + by
            pixels = int(xx.size)
            if bw * bh < area_threshold or pixels < pixels_threshold:
                continue
            sx1, sy1 = int(xx.sum()), int(yy.sum())
            a, b, c = int((xx * xx).sum()), int((xx * yy).sum()), int((yy * yy).sum())
            mx_f, my_f = sx1 / pixels, sy1 / pixels
            mx, my = _round_half_even(mx_f), _round_half_even(my_f)
            sa = a - 2 * mx * sx1 + pixels * mx * mx
            sb = b - (mx * sy1 + my * sx1) + pixels * mx * my
            sc = c - 2 * my * sy1 + pixels * my * my
            d = BlobData()
            d.x, d.y, d.w, d.h, d.pixels = bx, by, bw, bh, pixels
            d.cxf, d.cyf = mx_f, my_f
            d.rotation = math.atan2(2 * sb, sa - sc) / 2.0 if sa != sc else 0.0
            d.roundness = _roundness(sa, sb, sc)
            d.code, d.count = 1 << code, 1
            d.perimeter = _perimeter(comp)
            d.finish_accumulators()
            if threshold_cb is not None and not threshold_cb(make_blob(d)):
                continue
            out.append(d)
    if merge:
        out = _merge(out, int(margin), merge_cb, make_blob)
    return out


def _overlap(a, b) -> bool:
    return a[0] < b[0] + b[2] and a[1] < b[1] + b[3] and b[0] < a[0] + a[2] and b[1] < a[1] + a[3]


def _merge(blobs, margin, merge_cb, make_blob):
    while True:
        merged = False
        done = []
        queue = list(blobs)
        while queue:
            d = queue.pop(0)
            rest = []
            for t in queue:
                grown = (t.x - margin, t.y - margin, max(t.w + 2 * margin, 0), max(t.h + 2 * margin, 0))
                if _overlap((d.x, d.y, d.w, d.h), grown) and \
                        (merge_cb is None or merge_cb(make_blob(d), make_blob(t))):
                    x0, y0 = min(d.x, t.x), min(d.y, t.y)
                    x1, y1 = max(d.x + d.w, t.x + t.w), max(d.y + d.h, t.y + t.h)
                    d.x, d.y, d.w, d.h = x0, y0, x1 - x0, y1 - y0
                    d.pixels += t.pixels
                    d.perimeter += t.perimeter
                    d.code |= t.code
                    d.count += t.count
                    d._cx_acc += t._cx_acc
                    d._cy_acc += t._cy_acc
                    d._rot_x += t._rot_x
                    d._rot_y += t._rot_y
                    d._round_acc += t._round_acc
                    d.cxf = d._cx_acc / d.pixels
                    d.cyf = d._cy_acc / d.pixels
                    d.rotation = math.atan2(d._rot_y / d.pixels, d._rot_x / d.pixels)
                    d.roundness = d._round_acc / d.pixels
                    merged = True
                else:
                    rest.append(t)
            queue = rest
            done.append(d)
        blobs = done
        if not merged:
            return blobs
