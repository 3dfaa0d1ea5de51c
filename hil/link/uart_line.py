"""An asynchronous serial line, bit by bit: what an ATmega2560 USART receives when the sender
runs at another rate than the receiver.

The sender puts out 10 bits a byte (start 0, eight data bits LSB first, stop 1) at its own
bit time; bytes follow back to back, so the bit after the stop bit is the next start bit.
The receiver (ATmega2560 datasheet, "Asynchronous Data Reception") finds the start edge at
its first low sample, one oversampling tick (1/16 bit, 1/8 in U2X mode) of uncertainty, then
takes each bit as the majority of three samples in its middle: samples 8, 9, 10 of 16
(U2X: 4, 5, 6 of 8), all counted in its own bit time. A start bit that does not read low is
a false start (the byte is lost); a stop bit that does not read high is a framing error
(the byte is kept, with FE set). Real edges are not instants: a sample within ``edge_ui`` of
a transition (rise/fall time, noise, the sender's own jitter; 5 % of a bit by default) reads
either level at random. With a matched rate nothing is ever garbled; the datasheet's
recommended receiver error for U2X, 8 data bits, is +-1.5 %; at 2.1 % (an exact 115200
sender into the Mega's 117647) some bytes fail, and the further off the more.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

__all__ = ["UartLine", "receive", "avr_rate"]

F_CPU_HZ = 16_000_000


def avr_rate(baud: float, u2x: bool = True, f_cpu: int = F_CPU_HZ) -> float:
    """The rate an ATmega2560 USART really runs at for a nominal baud (UBRR rounded)."""
    div = 8 if u2x else 16
    ubrr = int((f_cpu + div * baud / 2) // (div * baud)) - 1
    return f_cpu / (div * (ubrr + 1))


@dataclass
class UartLine:
    """One direction of a wire. ``tx_baud``: the sender's real rate; ``rx_baud``: the
    receiver's; ``u2x``: the receiver samples 8 times a bit instead of 16."""

    tx_baud: float
    rx_baud: float
    u2x: bool = True
    edge_ui: float = 0.05
    seed: int = 0

    def __post_init__(self):
        self._rng = random.Random(self.seed)
        self.framing_errors = 0
        self.lost = 0

    def _level(self, frame: int, t_ui: float) -> int:
        """The sender's line level t_ui bit times after its start edge (frame: 10 bits)."""
        j = int(t_ui // 1.0)
        level = (frame >> j) & 1 if j < 10 else 0  # back to back: the next start bit
        frac = t_ui - j
        if frac < self.edge_ui or frac > 1.0 - self.edge_ui:
            # Near a transition: the neighbouring bit is as likely, if it differs.
            k = j - 1 if frac < self.edge_ui else j + 1
            other = 1 if k < 0 else ((frame >> k) & 1 if k < 10 else 0)
            if other != level and self._rng.random() < 0.5:
                return other
        return level

    def byte(self, value: int) -> tuple[int | None, bool]:
        """(received byte or None when lost, framing error) for one byte sent."""
        frame = (value << 1) | (1 << 9)  # start 0, data LSB first, stop 1
        n = 8 if self.u2x else 16
        picks = (3, 4, 5) if self.u2x else (7, 8, 9)  # samples 4-6 of 8 / 8-10 of 16, from 0
        ratio = self.tx_baud / self.rx_baud          # receiver bit time in sender bit times
        t0 = self._rng.random() / n * ratio           # first low sample after the edge
        bits = []
        for k in range(10):
            votes = sum(self._level(frame, t0 + (k * n + s) / n * ratio) for s in picks)
            bits.append(1 if votes >= 2 else 0)
        if bits[0] != 0:
            self.lost += 1
            return None, False
        data = sum(b << i for i, b in enumerate(bits[1:9]))
        fe = bits[9] != 1
        if fe:
            self.framing_errors += 1
        return data, fe

    def carry_fe(self, data: bytes) -> tuple[bytes, bytes]:
        """(bytes received, one framing-error flag 0/1 per received byte)."""
        if self.tx_baud == self.rx_baud:
            return bytes(data), bytes(len(data))
        out, fes = bytearray(), bytearray()
        for b in data:
            v, fe = self.byte(b)
            if v is not None:
                out.append(v)
                fes.append(1 if fe else 0)
        return bytes(out), bytes(fes)

    def carry(self, data: bytes) -> bytes:
        """What the receiver gets for data sent (lost bytes left out, framing errors kept)."""
        if self.tx_baud == self.rx_baud:
            return bytes(data)
        out = bytearray()
        for b in data:
            v, _fe = self.byte(b)
            if v is not None:
                out.append(v)
        return bytes(out)


def receive(data: bytes, tx_baud: float, rx_baud: float, u2x: bool = True, seed: int = 0) -> bytes:
    """One-shot :meth:`UartLine.carry`."""
    return UartLine(tx_baud, rx_baud, u2x, seed=seed).carry(data)
