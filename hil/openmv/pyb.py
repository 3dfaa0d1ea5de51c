"""OpenMV's ``pyb`` for what the scripts use: ``UART``, ``LED``, ``millis``, ``delay``.

The board has one serial line to the autopilot: ``UART(3, baud, timeout_char=...)`` reads
the board's rx buffer (bytes the outside delivered) and appends writes to its tx buffer.
Reads never wait: data that is not there yet is not there (``read()`` returns None when
nothing is buffered, like pyb's UART after its timeout).
"""

from __future__ import annotations

from . import board as _board
from . import time as _time


class UART:
    def __init__(self, bus, baudrate=None, bits=8, parity=None, stop=1, timeout=0,
                 timeout_char=0, flow=0, read_buf_len=64):
        if bus not in (1, 3):
            raise ValueError(f"UART({bus}) doesn't exist on the OpenMV4 H7 (1 or 3)")
        self._board = _board.current()
        self.bus = bus
        if baudrate is not None:
            self.init(baudrate, bits, parity, stop, timeout=timeout, timeout_char=timeout_char)

    def init(self, baudrate, bits=8, parity=None, stop=1, timeout=0, timeout_char=0, **kw):
        self._board.uart_config = dict(bus=self.bus, baudrate=int(baudrate), bits=bits,
                                       parity=parity, stop=stop, timeout=timeout,
                                       timeout_char=timeout_char)

    def any(self):
        return len(self._board.uart_rx)

    def read(self, nbytes=None):
        rx = self._board.uart_rx
        if not rx:
            return None
        n = len(rx) if nbytes is None else min(int(nbytes), len(rx))
        data = bytes(rx[:n])
        del rx[:n]
        return data

    def readinto(self, buf, nbytes=None):
        data = self.read(len(buf) if nbytes is None else nbytes)
        if data is None:
            return None
        buf[: len(data)] = data
        return len(data)

    def write(self, buf):
        self._board.uart_tx.extend(bytes(buf))
        return len(buf)

    def deinit(self):
        self._board.uart_config = None


class LED:
    def __init__(self, n):
        self.n = n
        self.state = False

    def on(self):
        self.state = True

    def off(self):
        self.state = False

    def toggle(self):
        self.state = not self.state


def millis():
    return _time.ticks_ms()


def delay(ms):
    _time.sleep_ms(ms)
