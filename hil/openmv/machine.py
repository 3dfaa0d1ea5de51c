"""OpenMV's ``machine``: ``UART`` (same line as :class:`pyb.UART`), ``reset``."""

from __future__ import annotations

from . import pyb as _pyb


class UART(_pyb.UART):
    def __init__(self, id, baudrate=115200, bits=8, parity=None, stop=1, timeout=0,
                 timeout_char=0, **kw):
        super().__init__(id, baudrate, bits, parity, stop, timeout=timeout,
                         timeout_char=timeout_char)


class ResetRequested(BaseException):
    """``machine.reset()`` in the emulation: the script ends (the board reports it)."""


def reset():
    raise ResetRequested("machine.reset()")
