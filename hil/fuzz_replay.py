"""Replay a libFuzzer input of tests/fuzz/ through the plain native build (cffi), byte for
byte as tests/fuzz/fuzz_drive.h drives the core, and encode real traffic as such inputs.

    replay(uart, data)                  # power on, feed, run; raises nothing on success
    encode_raw([(t_s, bytes), ...])     # RAW-mode input from timed sends
    encode_framed([(t_s, bytes), ...])  # FRAMED-mode input (MAVLink 2 frames, sel/len/payload)

Keep this module and fuzz_drive.h in step: the regression tests replay committed crash
inputs through it, so a fixed crash stays fixed in the build the robot's tests use.
"""

from __future__ import annotations

import hashlib
import struct

from hil.backends.native import NativeSim

STEPS_US = (0, 100, 1000, 5000, 20000, 100000, 300000, 1000000)
CHUNKS = (0, 1, 2, 4, 16, 32, 64, 255)  # 0: a record of time only
#: mav.c's receive table in fuzz_drive.h's order (ids; None: SUR_OBSTACLE), SETUP_SIGNING last
MSGIDS = (0, 20, 21, 23, 39, 40, 41, 43, 44, 45, 47, 51, 73, 76, None, 256)
SETUP_SIGNING = 256
SYSIDS = (255, 1, 0, 42)
#: byte 0: bit 0 FRAMED, bit 1 the long budget (waits capped per input, then the tail)
BUDGET_US, BUDGET_LONG_US = 2_000_000, 20_000_000
TAIL_US, TAIL_LONG_US = 300_000, 2_000_000
LONG = 2


def _msgids(mav) -> tuple:
    return tuple(mav.MAVLINK_MSG_ID_SUR_OBSTACLE if m is None else m for m in MSGIDS)


class Replayer:
    """One native robot that inputs are replayed on (power-on before each)."""

    def __init__(self, sim: NativeSim | None = None):
        self.sim = sim or NativeSim()
        self._lib, self._ffi = self.sim._lib, self.sim._ffi
        from sur import dialect
        self.mav = dialect.load()
        self.ids = _msgids(self.mav)
        self._sink = self._ffi.new("uint8_t[]", 4096)
        self.sent = bytearray()  # what the robot sent on the fed UART during the last replay

    def _drain(self, uart: int) -> None:
        for u in range(3):
            while True:
                n = self._lib.native_take(u, self._sink, 4096)
                if u == uart:
                    self.sent += bytes(self._ffi.buffer(self._sink, n))
                if n < 4096:
                    break

    def _run(self, uart: int, us: int) -> None:
        while us:
            n = min(us, 100000)
            self._lib.native_run_us(n)
            self._drain(uart)
            us -= n

    def _feed(self, uart: int, data: bytes) -> None:
        while data:
            k = self._lib.native_feed(uart, data, len(data))
            data = data[k:]
            if data:
                self._run(uart, 10000)

    def _frame(self, msgid: int, sysid: int, compid: int, seq: int, payload: bytes, bad_crc: bool,
               sign: int = 0) -> bytes:
        """sign: 0 unsigned, 1 signed with a new timestamp, 2 with the last one again."""
        from pymavlink.generator.mavcrc import x25crc
        head = bytes([0xFD, len(payload), 1 if sign else 0, 0, seq, sysid, compid]) + struct.pack("<I", msgid)[:3]
        crc = x25crc(head[1:] + payload)
        cls = self.mav.mavlink_map.get(msgid)
        crc.accumulate(bytes([cls.crc_extra if cls is not None else 0]))
        c = crc.crc ^ (0x0100 if bad_crc else 0)
        frame = head + payload + struct.pack("<H", c)
        if sign:
            if sign == 1:
                self._ts += 1
            block = bytes([0]) + (self._ts & (2**48 - 1)).to_bytes(6, "little")
            frame += block + hashlib.sha256(self._key + frame + block).digest()[:6]
        return frame

    def _setup_signing(self, payload: bytes) -> None:
        p = payload[:42].ljust(42, b"\0")
        self._ts = int.from_bytes(p[:8], "little")
        self._key = p[10:42]

    def _wait(self, uart: int, us: int) -> None:
        us = min(us, self._budget)
        self._budget -= us
        self._run(uart, us)

    def replay_twi(self, script: bytes) -> None:
        """tests/fuzz/fuzz_ms5837.c's run: the MS5837's answers from script, then 0.3 s of NACKs."""
        lib = self._lib
        self.sent = bytearray()
        lib.native_eeprom_cut(-1, lib.NATIVE_TEAR_NONE)
        lib.native_power_on(1)
        lib.native_tx_wake(0)
        buf = self._ffi.new("uint8_t[]", bytes(script) or b"\0")
        lib.native_twi_script(buf, len(script))
        t = 0
        while t < 5_000_000 and lib.native_twi_script_left():
            self._run(0, 50_000)
            t += 50_000
        self._run(0, 300_000)
        lib.native_twi_script(self._ffi.NULL, 0)

    def replay(self, uart: int | None, data: bytes) -> None:
        """An input of the harness that feeds uart (None: the MS5837 harness)."""
        if uart is None:
            self.replay_twi(data)
            return
        lib = self._lib
        self.sent = bytearray()
        lib.native_eeprom_cut(-1, lib.NATIVE_TEAR_NONE)
        lib.native_power_on(1)
        lib.native_tx_wake(0)
        if not data:
            self._run(uart, 20000)
            return
        framed = data[0] & 1
        long_run = bool(data[0] & LONG)
        self._budget = BUDGET_LONG_US if long_run else BUDGET_US
        self._key, self._ts = bytes(32), 0
        i, seq = 1, 0
        while i < len(data):
            ctl = data[i]
            i += 1
            if not framed:
                n = min(CHUNKS[ctl & 7], len(data) - i)
                self._feed(uart, data[i:i + n])
                i += n
                self._wait(uart, STEPS_US[(ctl >> 3) & 7])
                continue
            sel = data[i] if i < len(data) else 0
            i += 1 if i < len(data) else 0
            ln = data[i] if i < len(data) else 0
            i += 1 if i < len(data) else 0
            ln = min(ln, len(data) - i)
            payload = data[i:i + ln]
            if ctl & 0x40:
                self._feed(uart, payload)
            elif uart == 2:
                pkt = bytes([0x55, 0x50 + (sel & 15)]) + payload[:8].ljust(8, b"\0")
                s = sum(pkt) & 0xFF
                self._feed(uart, pkt + bytes([(~s & 0xFF) if ctl & 0x80 else s]))
            else:
                msgid = self.ids[sel & 15]
                sign = (2 if ctl & 0x10 else 1) if ctl & 0x08 else 0
                self._feed(uart, self._frame(msgid, SYSIDS[(sel >> 4) & 3], 1 if sel & 0x40 else 190,
                                             seq & 0xFF, payload, bool(ctl & 0x80), sign))
                seq += 1
                if msgid == SETUP_SIGNING:
                    self._setup_signing(payload)
            i += ln
            self._wait(uart, STEPS_US[ctl & 7])
        self._run(uart, TAIL_LONG_US if long_run else TAIL_US)


def _steps(gap_s: float) -> list[int]:
    """Step indexes whose times add up to gap_s (to 100 us), largest first (at least one)."""
    left = round(gap_s * 1e6)
    out = []
    for k in range(len(STEPS_US) - 1, 0, -1):
        while left >= STEPS_US[k]:
            out.append(k)
            left -= STEPS_US[k]
    return out or [0]


def _chunks(n: int) -> list[int]:
    """Chunk sizes from CHUNKS adding up to n (n >= 1), largest first."""
    sizes = []
    while n:
        size = max(c for c in CHUNKS if c <= n)
        sizes.append(size)
        n -= size
    return sizes


def _mode(framed: int, sends: list[tuple[float, bytes]]) -> int:
    """Byte 0: the mode, and the long budget when the recorded session waits longer than 2 s."""
    span = sends[-1][0] - sends[0][0] if sends else 0.0
    return framed | (LONG if span * 1e6 > BUDGET_US else 0)


def encode_raw(sends: list[tuple[float, bytes]]) -> bytes:
    """A RAW-mode input: each send as chunks with no time between them (a frame's bytes come
    back to back), then the time to the next send in records of time only."""
    out = bytearray([_mode(0, sends)])
    for k, (t, data) in enumerate(sends):
        gap = sends[k + 1][0] - t if k + 1 < len(sends) else 0.0
        data = bytes(data)
        steps = _steps(gap)
        pos = 0
        sizes = _chunks(len(data)) if data else []
        for j, size in enumerate(sizes):
            step = steps[0] if j == len(sizes) - 1 else 0
            out.append(CHUNKS.index(size) | (step << 3))
            out += data[pos:pos + size]
            pos += size
        for extra in (steps[1:] if sizes else steps):
            out.append(CHUNKS.index(0) | (extra << 3))
    return bytes(out)


def encode_framed(sends: list[tuple[float, bytes]], mav=None) -> bytes:
    """A FRAMED-mode input from MAVLink 2 frames (others are sent as raw records)."""
    if mav is None:
        from sur import dialect
        mav = dialect.load()
    ids = _msgids(mav)
    out = bytearray([_mode(1, sends)])
    last_ts = -1
    for k, (t, data) in enumerate(sends):
        gap = sends[k + 1][0] - t if k + 1 < len(sends) else 0.0
        steps = _steps(gap)
        step = steps[0]
        data = bytes(data)
        msgid = int.from_bytes(data[7:10], "little") if len(data) >= 12 and data[0] == 0xFD else None
        ok = msgid in ids and data[5] in SYSIDS and data[6] in (1, 190)
        if ok and data[2] == 0 and len(data) == 12 + data[1]:
            sel = ids.index(msgid) | (SYSIDS.index(data[5]) << 4) | (0x40 if data[6] == 1 else 0)
            out += bytes([step, sel, data[1]]) + data[10:10 + data[1]]
        elif ok and data[2] == 1 and len(data) == 25 + data[1]:
            # Signed: the harness signs it again with the key its SETUP_SIGNING gave and its
            # own timestamps; a timestamp not above the last one recorded is a replay.
            ts = int.from_bytes(data[13 + data[1]:19 + data[1]], "little")
            sel = ids.index(msgid) | (SYSIDS.index(data[5]) << 4) | (0x40 if data[6] == 1 else 0)
            out += bytes([step | 0x08 | (0x10 if ts <= last_ts else 0), sel, data[1]]) + data[10:10 + data[1]]
            last_ts = max(last_ts, ts)
        else:
            for j in range(0, len(data), 255):
                part = data[j:j + 255]
                out += bytes([0x40 | (step if j + 255 >= len(data) else 0), 0, len(part)]) + part
        for extra in steps[1:]:  # the rest of the gap: records of time only
            out += bytes([0x40 | extra, 0, 0])
    return bytes(out)
