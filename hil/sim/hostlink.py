"""The host link in simulated time: a serial-like object for ``sur.link.Link.from_serial`` whose
``read()`` advances the simulation instead of sleeping, the .tlog writer, and a tap that sees
every packet both ways.

``sur.link.Link.recv`` takes its deadlines from ``time.monotonic()``: against a simulation
that runs faster than the wall clock that would make the simulated time a host timeout
covers depend on the machine. :class:`SimClockLink` is ``Link`` with the same ``recv`` on
the simulated clock (host/sur is not changed here; the clean change there is an injectable
``clock`` argument of ``Link``, see the report).
"""

from __future__ import annotations

import struct

from sur import dialect
from sur.link import Link

__all__ = ["SimSerial", "SimClockLink", "TlogWriter", "read_tlog", "PacketTap"]


class TlogWriter:
    """MAVProxy's .tlog layout: each packet after an 8-byte big-endian timestamp in µs."""

    def __init__(self, path):
        self.f = open(path, "wb")
        self.packets = 0

    def write(self, t_s: float, packet: bytes) -> None:
        self.f.write(struct.pack(">Q", max(0, int(round(t_s * 1e6)))) + packet)
        self.packets += 1

    def close(self) -> None:
        if not self.f.closed:
            self.f.close()


def read_tlog(path):
    """The messages of a .tlog that :class:`TlogWriter` wrote, with the project dialect:
    (t_s, message) in file order (each record is one whole MAVLink 1 or 2 packet)."""
    parser = dialect.load().MAVLink(None)
    parser.robust_parsing = True
    with open(path, "rb") as f:
        data = f.read()
    i = 0
    while i + 8 < len(data):
        t_s = struct.unpack_from(">Q", data, i)[0] / 1e6
        i += 8
        if i + 3 > len(data):
            break                      # a record cut off (a recorder stopped mid-write)
        n = data[i + 1] + (12 + (13 if data[i + 2] & 1 else 0) if data[i] == 0xFD else 8)
        for m in parser.parse_buffer(data[i:i + n]) or []:
            yield t_s, m
        i += n


class PacketTap:
    """Parses one direction of a byte stream into MAVLink packets; each complete packet goes to
    the tlog (if any) and to ``on_message(t_s, msg)``."""

    def __init__(self, tlog: TlogWriter | None, on_message=None):
        mav = dialect.load()
        self.parser = mav.MAVLink(None)
        self.parser.robust_parsing = True
        self.tlog = tlog
        self.on_message = on_message
        self.bad = 0

    def feed(self, t_s: float, data: bytes) -> None:
        if not data:
            return
        for m in self.parser.parse_buffer(data) or []:
            if m.get_type() == "BAD_DATA":
                self.bad += 1
                continue
            if self.tlog is not None:
                self.tlog.write(t_s, bytes(m.get_msgbuf()))
            if self.on_message is not None:
                self.on_message(t_s, m)


class SimSerial:
    """What the host tool's Link reads and writes. ``world`` provides ``time_s``,
    ``host_write(bytes)`` and ``advance_host(timeout_s, until)`` (runs the simulation in its
    lock-step slices until ``until()`` or the timeout); the world puts the robot's bytes into
    :attr:`rx` as they leave its USART0."""

    name = "sim://usart0"

    def __init__(self, world, timeout: float = 0.02):
        self.world = world
        self.timeout = timeout
        self.rx = bytearray()
        self.is_open = True

    @property
    def in_waiting(self) -> int:
        return len(self.rx)

    def write(self, data: bytes) -> int:
        self.world.host_write(bytes(data))
        return len(data)

    def flush(self) -> None:
        pass

    def read(self, n: int = 1) -> bytes:
        if not self.rx:
            self.world.advance_host(self.timeout, lambda: bool(self.rx))
        out = bytes(self.rx[:n])
        del self.rx[:n]
        return out

    def reset_input_buffer(self) -> None:
        self.rx.clear()

    def close(self) -> None:
        self.is_open = False


class SimClockLink(Link):
    """sur.link.Link with its receive deadline on the simulated clock ``clock()``."""

    clock = None  # set after from_serial()

    @classmethod
    def over(cls, ser: SimSerial, clock) -> "SimClockLink":
        link = cls.from_serial(ser, name=ser.name)
        link.clock = clock
        return link

    def recv(self, types, timeout_s, pred=None):
        # Link.recv with self.clock() for time.monotonic(); same semantics otherwise
        if self.ser is None:
            from sur.errors import LinkError
            raise LinkError(f"{self.name}: link is closed")
        wanted = {types} if isinstance(types, str) else set(types)
        deadline = self.clock() + timeout_s
        while True:
            while self._pending:
                msg = self._pending.popleft()
                if msg.get_type() in wanted and self._from_robot(msg) and (pred is None or pred(msg)):
                    return msg
            if self.clock() >= deadline:
                return None
            self._read_some()
