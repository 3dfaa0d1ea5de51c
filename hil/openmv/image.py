"""OpenMV's ``image`` module (firmware 4.8) for what the camera scripts use.

An :class:`Image` holds RGB565 (uint16) or GRAYSCALE (uint8) pixels in a numpy array.
``Image(path)`` loads binary or ASCII PPM/PGM (P6, P3, P5, P2) and uncompressed 24/32-bit or
8-bit-grey BMP files, converting colour to RGB565 as the camera does. ``find_blobs`` is
imlib's (see :mod:`hil.openmv.imlib`); blobs have the OpenMV blob object's methods.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import imlib

BINARY = 1
GRAYSCALE = 2
RGB565 = 3

rgb_to_lab = imlib.rgb_to_lab


class ImageError(OSError):
    """A file that is not an image this module reads (the camera raises OSError)."""


def _read_pnm(data: bytes, path) -> tuple[np.ndarray, int]:
    magic = data[:2]
    if magic not in (b"P6", b"P3", b"P5", b"P2"):
        raise ImageError(f"{path}: not a PPM/PGM file (magic {magic!r})")
    tokens, pos = [], 2
    while len(tokens) < 3:
        while pos < len(data) and data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            while pos < len(data) and data[pos:pos + 1] not in (b"\n", b"\r"):
                pos += 1
            continue
        start = pos
        while pos < len(data) and not data[pos:pos + 1].isspace():
            pos += 1
        if start == pos:
            raise ImageError(f"{path}: truncated header")
        tokens.append(int(data[start:pos]))
    w, h, maxval = tokens
    if w <= 0 or h <= 0 or not 0 < maxval < 256:
        raise ImageError(f"{path}: unsupported size {w}x{h} or maxval {maxval}")
    chans = 3 if magic in (b"P6", b"P3") else 1
    if magic in (b"P6", b"P5"):
        pos += 1  # the single whitespace after maxval
        raw = np.frombuffer(data, dtype=np.uint8, count=w * h * chans, offset=pos)
    else:
        raw = np.array(data[pos:].split()[: w * h * chans], dtype=np.int64).astype(np.uint8)
    if raw.size != w * h * chans:
        raise ImageError(f"{path}: pixel data truncated")
    if maxval != 255:
        raw = (raw.astype(np.uint32) * 255 // maxval).astype(np.uint8)
    if chans == 3:
        return imlib.rgb888_to_rgb565(raw.reshape(h, w, 3)), RGB565
    return raw.reshape(h, w).copy(), GRAYSCALE


def _read_bmp(data: bytes, path) -> tuple[np.ndarray, int]:
    if data[:2] != b"BM" or len(data) < 54:
        raise ImageError(f"{path}: not a BMP file")
    off = int.from_bytes(data[10:14], "little")
    w = int.from_bytes(data[18:22], "little", signed=True)
    h = int.from_bytes(data[22:26], "little", signed=True)
    bpp = int.from_bytes(data[28:30], "little")
    comp = int.from_bytes(data[30:34], "little")
    if comp not in (0, 3) or bpp not in (8, 24, 32) or w <= 0 or h == 0:
        raise ImageError(f"{path}: unsupported BMP ({bpp} bpp, compression {comp})")
    flip = h > 0
    h = abs(h)
    row = ((w * bpp + 31) // 32) * 4
    need = off + row * h
    if len(data) < need:
        raise ImageError(f"{path}: pixel data truncated")
    rows = np.frombuffer(data, dtype=np.uint8, count=row * h, offset=off).reshape(h, row)
    if flip:
        rows = rows[::-1]
    if bpp == 8:
        return rows[:, :w].copy(), GRAYSCALE
    n = bpp // 8
    px = rows[:, : w * n].reshape(h, w, n)
    rgb = px[..., 2::-1] if n == 3 else px[..., [2, 1, 0]]
    return imlib.rgb888_to_rgb565(rgb), RGB565


class Blob:
    """OpenMV's blob object: a value with accessor methods and tuple-like indexing
    (``[0..9]`` = x, y, w, h, pixels, cx, cy, rotation, code, count)."""

    def __init__(self, d: imlib.BlobData):
        self._d = d

    def rect(self):
        d = self._d
        return (d.x, d.y, d.w, d.h)

    def x(self):
        return self._d.x

    def y(self):
        return self._d.y

    def w(self):
        return self._d.w

    def h(self):
        return self._d.h

    def pixels(self):
        return self._d.pixels

    def cx(self):
        return int(round(self._d.cxf))

    def cy(self):
        return int(round(self._d.cyf))

    def cxf(self):
        return float(self._d.cxf)

    def cyf(self):
        return float(self._d.cyf)

    def rotation(self):
        return float(self._d.rotation)

    rotation_rad = rotation

    def rotation_deg(self):
        return int(round(math.degrees(self._d.rotation)))

    def code(self):
        return self._d.code

    def count(self):
        return self._d.count

    def perimeter(self):
        return self._d.perimeter

    def roundness(self):
        return float(self._d.roundness)

    def elongation(self):
        return 1.0 - float(self._d.roundness)

    def area(self):
        return self._d.w * self._d.h

    def density(self):
        return self._d.pixels / float(self._d.w * self._d.h)

    extent = density

    def compactness(self):
        p = self._d.perimeter
        return (4.0 * math.pi * self._d.pixels) / float(p * p) if p else 0.0

    def __getitem__(self, i):
        d = self._d
        return (d.x, d.y, d.w, d.h, d.pixels, self.cx(), self.cy(), self.rotation(), d.code, d.count)[i]

    def __len__(self):
        return 10

    def __repr__(self):
        d = self._d
        return (f'{{"x":{d.x}, "y":{d.y}, "w":{d.w}, "h":{d.h}, "pixels":{d.pixels}, '
                f'"cx":{self.cx()}, "cy":{self.cy()}, "rotation":{d.rotation:f}, "code":{d.code}, '
                f'"count":{d.count}, "perimeter":{d.perimeter}, "roundness":{d.roundness:f}}}')


class Image:
    """An image: ``Image(path)`` loads a file; ``Image(w, h, fmt)`` a blank one; the
    emulated sensor builds them from arrays with :meth:`from_array`."""

    def __init__(self, arg, height=None, pixformat=RGB565, copy_to_fb=False):
        if isinstance(arg, (str, Path)):
            data = Path(arg).read_bytes()
            if data[:2] == b"BM":
                self._px, self._fmt = _read_bmp(data, arg)
            else:
                self._px, self._fmt = _read_pnm(data, arg)
        elif isinstance(arg, int) and isinstance(height, int):
            if pixformat not in (RGB565, GRAYSCALE):
                raise ValueError("pixformat must be image.RGB565 or image.GRAYSCALE")
            dtype = np.uint16 if pixformat == RGB565 else np.uint8
            self._px, self._fmt = np.zeros((height, arg), dtype=dtype), pixformat
        else:
            raise TypeError("Image(path) or Image(width, height, pixformat)")
        self._lab = None

    @classmethod
    def from_array(cls, px: np.ndarray) -> "Image":
        img = cls.__new__(cls)
        img._px = px
        img._fmt = RGB565 if px.dtype == np.uint16 else GRAYSCALE
        img._lab = None
        return img

    # ---- geometry
    def width(self):
        return int(self._px.shape[1])

    def height(self):
        return int(self._px.shape[0])

    def format(self):
        return self._fmt

    def size(self):
        return int(self._px.nbytes)

    def bytearray(self):
        return bytearray(self._px.tobytes())

    @property
    def array(self) -> np.ndarray:
        """The pixels (numpy; not an OpenMV API, for tests and the renderer)."""
        return self._px

    # ---- pixels
    def get_pixel(self, x, y, rgbtuple=True):
        if not (0 <= x < self.width() and 0 <= y < self.height()):
            return None
        v = int(self._px[y, x])
        if self._fmt == GRAYSCALE:
            return v
        if not rgbtuple:
            return v
        r, g, b = imlib.rgb565_to_rgb888(np.uint16(v))
        return (int(r), int(g), int(b))

    def set_pixel(self, x, y, color):
        if 0 <= x < self.width() and 0 <= y < self.height():
            self._px[y, x] = self._color(color)
            self._lab = None
        return self

    def _color(self, color):
        if self._fmt == GRAYSCALE:
            return int(color if isinstance(color, int) else color[0])
        if isinstance(color, int):
            return color
        return int(imlib.rgb888_to_rgb565(np.array(color, dtype=np.uint8)))

    def draw_rectangle(self, x, y=None, w=None, h=None, color=(255, 255, 255), thickness=1, fill=False):
        if y is None:
            x, y, w, h = x
        c = self._color(color)
        x0, y0 = max(int(x), 0), max(int(y), 0)
        x1, y1 = min(int(x + w), self.width()), min(int(y + h), self.height())
        if x1 <= x0 or y1 <= y0:
            return self
        if fill:
            self._px[y0:y1, x0:x1] = c
        else:
            t = max(int(thickness), 1)
            self._px[y0:min(y0 + t, y1), x0:x1] = c
            self._px[max(y1 - t, y0):y1, x0:x1] = c
            self._px[y0:y1, x0:min(x0 + t, x1)] = c
            self._px[y0:y1, max(x1 - t, x0):x1] = c
        self._lab = None
        return self

    def draw_cross(self, x, y=None, color=(255, 255, 255), size=5, thickness=1):
        if y is None:
            x, y = x
        c = self._color(color)
        x, y, s = int(x), int(y), int(size)
        if 0 <= y < self.height():
            self._px[y, max(x - s, 0):min(x + s + 1, self.width())] = c
        if 0 <= x < self.width():
            self._px[max(y - s, 0):min(y + s + 1, self.height()), x] = c
        self._lab = None
        return self

    def copy(self):
        return Image.from_array(self._px.copy())

    def save(self, path):
        """Writes a PPM (RGB565 expanded) or PGM."""
        h, w = self._px.shape
        if self._fmt == GRAYSCALE:
            Path(path).write_bytes(b"P5\n%d %d\n255\n" % (w, h) + self._px.tobytes())
        else:
            rgb = imlib.rgb565_to_rgb888(self._px)
            Path(path).write_bytes(b"P6\n%d %d\n255\n" % (w, h) + rgb.astype(np.uint8).tobytes())
        return self

    # ---- blobs
    def _channels(self):
        if self._fmt == GRAYSCALE:
            return self._px
        if self._lab is None:
            px = self._px
            self._lab = (imlib.L_TABLE[px], imlib.A_TABLE[px], imlib.B_TABLE[px])
        return self._lab

    def find_blobs(self, thresholds, invert=False, roi=None, x_stride=2, y_stride=1,
                   area_threshold=10, pixels_threshold=10, merge=False, margin=0,
                   threshold_cb=None, merge_cb=None, x_hist_bins_max=0, y_hist_bins_max=0):
        rgb = self._fmt == RGB565
        found = imlib.find_blobs(None if rgb else self._channels(), self._px.shape, thresholds, invert=invert,
                                 roi=roi, x_stride=x_stride, y_stride=y_stride,
                                 area_threshold=area_threshold, pixels_threshold=pixels_threshold,
                                 merge=merge, margin=margin, threshold_cb=threshold_cb,
                                 merge_cb=merge_cb, make_blob=Blob, rgb565=self._px if rgb else None)
        return [Blob(d) for d in found]
