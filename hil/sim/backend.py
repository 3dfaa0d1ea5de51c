"""The firmware backend as the world sees it: one small adaptor over hil.backends.native.NativeSim and
hil.backends.avr.AvrSim, so that the methods the world needs and a backend does not have yet are easy
to see (``missing``) instead of failing deep inside a run.

What the world calls (the lead provides the NEW ones on both backends):
    run_seconds(s), time_s, feed(uart, data), take(uart)              exist today
    actuators() -> (servo_us: list[float] x4, motor_us: list[float] x4)  NEW: last complete
                                                            pulse width per channel, 0.0 if none
    ms5837(d1: int, d2: int, present: bool)                  NEW: raw values the emulated
                                                            MS5837 returns next (hil/parts/ms5837_slave.c)
    inject_hang()                                            NEW: the main loop stops
    uart_baud(uart) -> float                                 NEW: the rate USART uart is set to
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["Backend", "open_backend", "UART_HOST", "UART_CAMERA", "UART_IMU", "REPO_ROOT"]

UART_HOST, UART_CAMERA, UART_IMU = 0, 1, 2
REPO_ROOT = Path(__file__).resolve().parents[2]
NEW_METHODS = ("actuators", "ms5837", "inject_hang", "uart_baud")


class Backend:
    """Wraps a firmware simulator object (anything with the methods above)."""

    def __init__(self, fw, name: str):
        self.fw = fw
        self.name = name
        self.missing = sorted(m for m in NEW_METHODS if not callable(getattr(fw, m, None)))
        self.dropped = [0] * 4      # bytes a full receive queue refused (lost on the line)
        self._no_actuators = "actuators" in self.missing

    def run_seconds(self, s: float) -> None:
        self.fw.run_seconds(s)

    @property
    def time_s(self) -> float:
        return float(self.fw.time_s)

    def feed(self, uart: int, data: bytes) -> None:
        """Bytes onto a USART's RX line. When the backend's receive queue is full (a firmware
        that stopped reading), the bytes are lost as on a real line and counted in dropped."""
        if not data:
            return
        try:
            self.fw.feed(uart, data)
        except RuntimeError as e:          # NativeError / AvrError: "wire full" / "queue full"
            if "full" not in str(e):
                raise
            self.dropped[uart] += len(data)

    def take(self, uart: int) -> bytes:
        return self.fw.take(uart)

    def actuators(self) -> tuple[list[float], list[float]]:
        if self._no_actuators:
            return [0.0] * 4, [0.0] * 4
        servo, motor = self.fw.actuators()
        return [float(v) for v in servo], [float(v) for v in motor]

    def ms5837(self, d1: int, d2: int, present: bool) -> None:
        if "ms5837" not in self.missing:
            self.fw.ms5837(int(d1), int(d2), bool(present))

    def inject_hang(self) -> bool:
        """True when the backend could hang the firmware."""
        if "inject_hang" in self.missing:
            return False
        self.fw.inject_hang()
        return True

    def uart_baud(self, uart: int) -> float | None:
        """The firmware's configured rate of a USART, None when the backend cannot say."""
        if "uart_baud" in self.missing:
            return None
        b = self.fw.uart_baud(uart)
        return float(b) if b else None

    def close(self) -> None:
        close = getattr(self.fw, "close", None)
        if close is not None:
            close()


def open_backend(kind: str, elf: Path | None = None) -> Backend:
    """Power on the firmware: ``native`` (the core through cffi, EEPROM erased) or ``avr``
    (build/avr/sur.elf in simavr)."""
    if kind == "native":
        from hil.backends.native import NativeSim
        return Backend(NativeSim(), "native")
    if kind == "avr":
        from hil.backends.avr import AvrSim
        return Backend(AvrSim(str(elf or REPO_ROOT / "build" / "avr" / "sur.elf")), "avr")
    raise ValueError(f"unknown backend {kind!r}")
