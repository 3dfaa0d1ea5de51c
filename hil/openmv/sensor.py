"""OpenMV's ``sensor`` module: frames come from the board's frame source.

``snapshot()`` waits (in simulated time) for the sensor's next frame at the board's fps and
returns it as an RGB565 :class:`image.Image` (GRAYSCALE when set so: the luma of OpenMV's
YUV conversion). Settings are recorded in ``board.sensor_state`` for tests to check.
"""

from __future__ import annotations

import numpy as np

from . import board as _board
from . import image as _image
from . import imlib as _imlib

BINARY = _image.BINARY
GRAYSCALE = _image.GRAYSCALE
RGB565 = _image.RGB565

QQVGA = 5
QVGA = 8
VGA = 11
_SIZES = {QQVGA: (160, 120), QVGA: (320, 240), VGA: (640, 480)}


def _state():
    return _board.current().sensor_state


def reset():
    s = _state()
    s.clear()
    s.update(pixformat=RGB565, framesize=QVGA, auto_gain=True, auto_whitebal=True,
             auto_exposure=True, reset=True)


def set_pixformat(fmt):
    if fmt not in (RGB565, GRAYSCALE):
        raise ValueError("the emulated sensor gives RGB565 or GRAYSCALE")
    _state()["pixformat"] = fmt


def set_framesize(size):
    if size not in _SIZES:
        raise ValueError("the emulated sensor gives QQVGA, QVGA or VGA")
    _state()["framesize"] = size


def get_framesize():
    return _state().get("framesize", QVGA)


def width():
    return _SIZES[get_framesize()][0]


def height():
    return _SIZES[get_framesize()][1]


def set_auto_gain(enable, gain_db=None, gain_db_ceiling=None):
    _state()["auto_gain"] = bool(enable)


def set_auto_whitebal(enable, rgb_gain_db=None):
    _state()["auto_whitebal"] = bool(enable)


def set_auto_exposure(enable, exposure_us=None):
    _state()["auto_exposure"] = bool(enable)


def skip_frames(n=None, time=None):
    b = _board.current()
    if n is None and time is None:
        n = 10
    if time is not None:
        end = b.time_us + int(time) * 1000
        while b.next_frame_us() <= end:
            b.snapshot_array()
    else:
        for _ in range(int(n)):
            b.snapshot_array()


def snapshot():
    b = _board.current()
    if not b.sensor_state.get("reset"):
        raise RuntimeError("Sensor Timeout!! (sensor.reset() was not called)")
    px = b.snapshot_array()
    w, h = width(), height()
    if px.shape != (h, w):
        raise RuntimeError(f"frame source gave {px.shape[1]}x{px.shape[0]}, sensor is {w}x{h}")
    if b.sensor_state.get("pixformat") == GRAYSCALE:
        rgb = _imlib.rgb565_to_rgb888(px).astype(np.float32)
        y = np.floor(rgb[..., 0] * 0.299 + rgb[..., 1] * 0.587 + rgb[..., 2] * 0.114)
        return _image.Image.from_array(y.astype(np.uint8))
    return _image.Image.from_array(px)
