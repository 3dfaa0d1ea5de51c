"""OpenMV's ``time`` (MicroPython ``time`` plus ``clock``) on the board's simulated clock.

``ticks_ms``/``ticks_us`` wrap at MicroPython's ticks period (2**30), as on the camera;
``ticks_diff``/``ticks_add`` do the modular arithmetic. ``sleep*`` advance simulated time.
``time()`` counts seconds from the board's start (the camera has no RTC set).
"""

from __future__ import annotations

from . import board as _board

TICKS_PERIOD = 1 << 30
_HALF = TICKS_PERIOD // 2


def ticks_ms():
    return (_board.current().time_us // 1000) % TICKS_PERIOD


def ticks_us():
    return _board.current().time_us % TICKS_PERIOD


def ticks_cpu():
    return ticks_us()


def ticks_diff(a, b):
    return ((a - b + _HALF) % TICKS_PERIOD) - _HALF


def ticks_add(t, delta):
    return (t + delta) % TICKS_PERIOD


def sleep_us(us):
    b = _board.current()
    b.wait_until(b.time_us + max(int(us), 0))


def sleep_ms(ms):
    sleep_us(int(ms) * 1000)


def sleep(s):
    sleep_us(int(s * 1e6))


def time():
    return _board.current().time_us // 1000000


def time_ns():
    return _board.current().time_us * 1000


class clock:
    """``time.clock()``: ``tick()`` marks a frame start, ``fps()`` the rate since."""

    def __init__(self):
        self._t0 = None
        self._fps = 0.0

    def tick(self):
        now = _board.current().time_us
        if self._t0 is not None and now > self._t0:
            self._fps = 1e6 / (now - self._t0)
        self._t0 = now

    def fps(self):
        return self._fps

    def avg(self):
        return 1000.0 / self._fps if self._fps else 0.0
