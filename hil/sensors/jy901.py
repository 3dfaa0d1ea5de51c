"""WitMotion JY901 (9-axis IMU) on a UART, as the part behaves (SENSORS.md; WitMotion's
WitStandardProtocol_JY901 REG.h and wit_c_sdk.c).

Output: each cycle the packets of the content mask (default acceleration 0x51, angular rate
0x52, angle 0x53, magnetometer 0x54: 44 bytes), each ``0x55 TYPE D0..D7 SUM`` with SUM the low
byte of the sum of bytes 0..9 and four little-endian int16 words:
0x51 a / 16 g * 32768 and temperature * 100; 0x52 w / 2000 deg/s * 32768 and temperature;
0x53 roll, pitch, yaw / 180 deg * 32768 and a version word; 0x54 raw magnetometer counts.
Bytes leave at the line's byte rate (8N1: 10 bits a byte) and carry their send time; a cycle
whose predecessor is still on the line is skipped (the part lowers its rate itself when the
baud is too low for its content).

Configuration it understands on its RX, ``FF AA REG DATAL DATAH``: unlock 0x69 = 0xB588
(``FF AA 69 88 B5``; writes count for 10 s after it), RRATE 0x03 (0x01 0.2 Hz, 0x02 0.5,
0x03 1, 0x04 2, 0x05 5, 0x06 10, 0x07 20, 0x08 50, 0x09 100, 0x0B 200 Hz; REG.h, where the
brief's 0.1 Hz for 0x01 is 0.2 Hz), BAUD 0x04 (1 4800, 2 9600, 3 19200, 4 38400, 5 57600,
6 115200), RSW 0x02 (content mask), SAVE 0x00 (0x0000 save, 0x00FF restart with the saved
settings). Rate and baud take effect at once; the saved settings are what the part has after
a power cycle (:meth:`power_cycle`). The part is not reset with the AVR.

Mounting (fixed): the board's X axis forward, Y left, Z up (FLU), so body B (FRD) =
diag(1, -1, -1) * board. The board reports roll_board = roll_B, pitch_board = -pitch_B,
yaw_board = -yaw_B (ZYX), rates (p, -q, -r) and specific force (ax, -ay, -az): at rest and
level it reads az = +1 g. In 6-axis mode the yaw is relative to the heading at power-on.
Noise per sample: white, angle_sigma_deg / rate_sigma_dps / accel_sigma_mps2 per axis; the yaw
drifts at yaw_drift_dps (a bias growing linearly from power-on).
"""

from __future__ import annotations

import collections
import math
import struct

import numpy as np

__all__ = ["Jy901", "packet", "parse_packets", "RATE_CODES_HZ", "BAUD_CODES", "RSW_ACC", "RSW_GYRO",
           "RSW_ANGLE", "RSW_MAG", "G"]

G = 9.80665
RATE_CODES_HZ = {0x01: 0.2, 0x02: 0.5, 0x03: 1.0, 0x04: 2.0, 0x05: 5.0, 0x06: 10.0, 0x07: 20.0,
                 0x08: 50.0, 0x09: 100.0, 0x0B: 200.0}
BAUD_CODES = {0x01: 4800, 0x02: 9600, 0x03: 19200, 0x04: 38400, 0x05: 57600, 0x06: 115200}
RSW_ACC, RSW_GYRO, RSW_ANGLE, RSW_MAG = 0x02, 0x04, 0x08, 0x10
REG_SAVE, REG_RSW, REG_RRATE, REG_BAUD, REG_KEY = 0x00, 0x02, 0x03, 0x04, 0x69
KEY_UNLOCK = 0xB588
UNLOCK_S = 10.0
VERSION_WORD = 0x1000 + 59          # what the angle packet's 4th word holds (a firmware version)
MAG_FIELD_W = (0.20, 0.0, 0.40)     # Earth's field in W, gauss (north along +x, dip down)
MAG_COUNTS_PER_GAUSS = 1000.0


def _i16(v: float) -> int:
    return max(-32768, min(32767, int(round(v))))


_BODY = struct.Struct("<BB4h")


def packet(kind: int, words) -> bytes:
    """One 11-byte packet: 0x55, kind, four int16 little-endian, checksum."""
    w0, w1, w2, w3 = words
    body = _BODY.pack(0x55, kind, _i16(w0), _i16(w1), _i16(w2), _i16(w3))
    return body + bytes((sum(body) & 0xFF,))


def parse_packets(data: bytes) -> list[tuple[int, tuple[int, int, int, int]]]:
    """(kind, raw words) of every valid packet in a byte string (resynchronising on 0x55)."""
    out, i = [], 0
    while i + 11 <= len(data):
        if data[i] == 0x55 and (sum(data[i:i + 10]) & 0xFF) == data[i + 10]:
            out.append((data[i + 1], struct.unpack_from("<4h", data, i + 2)))
            i += 11
        else:
            i += 1
    return out


class Jy901:
    """The module. ``imu`` is the scenario's [sensors].imu (noise, saved baud and rate)."""

    def __init__(self, imu, seed: int, temp_c: float = 20.0):
        self.cfg = imu
        self.rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x901]))
        self.temp_c = temp_c
        rate_code = {v: k for k, v in RATE_CODES_HZ.items()}[float(imu.rate_hz)]
        baud_code = {v: k for k, v in BAUD_CODES.items()}[int(imu.baud)]
        self.saved = {"rate": rate_code, "baud": baud_code, "rsw": RSW_ACC | RSW_GYRO | RSW_ANGLE | RSW_MAG}
        self.silent = False
        self.power_cycle(0.0)

    # ---- life
    def power_cycle(self, t: float) -> None:
        """Power off and on at t: saved settings, yaw zero at the current heading, queue lost."""
        self.rate_code, self.baud_code, self.rsw = self.saved["rate"], self.saved["baud"], self.saved["rsw"]
        self.t_on = t
        self.yaw0 = None          # taken from the first sample's true heading
        self.unlocked_until = -1.0
        self.next_cycle = t
        self.queue: collections.deque = collections.deque()   # (send_end_time, byte)
        self.line_free = t
        self._rx = bytearray()
        self.commands: list[tuple[float, int, int]] = []      # (t, reg, value) accepted, for tests

    @property
    def baud(self) -> int:
        """The rate the part sends and listens at now."""
        return BAUD_CODES[self.baud_code]

    @property
    def rate_hz(self) -> float:
        return RATE_CODES_HZ[self.rate_code]

    def byte_time_s(self) -> float:
        return 10.0 / self.baud

    # ---- its RX
    def receive(self, data: bytes, t: float) -> None:
        """Bytes that reached the part's RX (already at its baud: the line model garbles the rest)."""
        self._rx += data
        while True:
            k = self._rx.find(b"\xff\xaa")
            if k < 0:
                del self._rx[:-1]
                return
            if len(self._rx) - k < 5:
                del self._rx[:k]
                return
            reg, lo, hi = self._rx[k + 2], self._rx[k + 3], self._rx[k + 4]
            del self._rx[:k + 5]
            self._write_reg(reg, lo | hi << 8, t)

    def _write_reg(self, reg: int, value: int, t: float) -> None:
        if reg == REG_KEY:
            if value == KEY_UNLOCK:
                self.unlocked_until = t + UNLOCK_S
                self.commands.append((t, reg, value))
            return
        if t > self.unlocked_until:
            return                                  # locked: the part ignores writes
        if reg == REG_RRATE and value in RATE_CODES_HZ:
            self.rate_code = value
            self.next_cycle = t + 1.0 / self.rate_hz
        elif reg == REG_BAUD and value in BAUD_CODES:
            self.baud_code = value
        elif reg == REG_RSW:
            self.rsw = value & 0x0FFF
        elif reg == REG_SAVE and value == 0x0000:
            self.saved = {"rate": self.rate_code, "baud": self.baud_code, "rsw": self.rsw}
        elif reg == REG_SAVE and value == 0x00FF:
            saved = dict(self.saved)
            self.power_cycle(t)
            self.saved = saved
        else:
            return
        self.commands.append((t, reg, value))

    # ---- its TX
    def _sample(self, truth, t: float) -> bytes:
        """The packets of one cycle from the true state: truth.euler_rad (roll, pitch, yaw of B
        in W), truth.rate_b (p, q, r) rad/s, truth.specific_force_b m/s^2."""
        cfg, rng = self.cfg, self.rng
        roll, pitch, yaw = truth.euler_rad
        if self.yaw0 is None:
            self.yaw0 = yaw
        p, q, r = truth.rate_b
        ax, ay, az = truth.specific_force_b
        out = b""
        temp = self.temp_c * 100
        # the noise of the cycle in one draw: the same numbers, in the same order, as one
        # standard_normal(3) per packet
        rsw = self.rsw
        blocks = [(RSW_ACC, cfg.accel_sigma_mps2), (RSW_GYRO, cfg.rate_sigma_dps), (RSW_ANGLE, cfg.angle_sigma_deg)]
        blocks = [sigma for bit, sigma in blocks if rsw & bit]
        draws = rng.standard_normal(3 * len(blocks)).tolist() if blocks else []
        noise = [[v * sigma for v in draws[3 * i:3 * i + 3]] for i, sigma in enumerate(blocks)]
        if rsw & RSW_ACC:
            n = noise.pop(0)
            s = 32768 / (16 * G)
            out += packet(0x51, ((ax + n[0]) * s, (-ay + n[1]) * s, (-az + n[2]) * s, temp))
        if rsw & RSW_GYRO:
            n = noise.pop(0)
            s = 32768 / 2000
            out += packet(0x52, ((math.degrees(p) + n[0]) * s, (-math.degrees(q) + n[1]) * s,
                                 (-math.degrees(r) + n[2]) * s, temp))
        if rsw & RSW_ANGLE:
            n = noise.pop(0)
            drift = cfg.yaw_drift_dps * (t - self.t_on)
            yb = -math.degrees(yaw - self.yaw0) + drift + n[2]
            yb = (yb + 180.0) % 360.0 - 180.0
            s = 32768 / 180
            out += packet(0x53, ((math.degrees(roll) + n[0]) * s, (-math.degrees(pitch) + n[1]) * s,
                                 yb * s, VERSION_WORD))
        if rsw & RSW_MAG:
            cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
            cy, sy = math.cos(yaw), math.sin(yaw)
            # R^T field with R = Rz(yaw) Ry(pitch) Rx(roll) (B -> W), in counts
            fx, fy, fz = MAG_FIELD_W
            m0 = (cy * cp * fx + sy * cp * fy - sp * fz) * MAG_COUNTS_PER_GAUSS
            m1 = ((cy * sp * sr - sy * cr) * fx + (sy * sp * sr + cy * cr) * fy + cp * sr * fz) * MAG_COUNTS_PER_GAUSS
            m2 = ((cy * sp * cr + sy * sr) * fx + (sy * sp * cr - cy * sr) * fy + cp * cr * fz) * MAG_COUNTS_PER_GAUSS
            out += packet(0x54, (m0, -m1, -m2, temp))
        return out

    def advance(self, t: float, truth) -> None:
        """Runs the part up to time t: the cycles due by then sample ``truth`` (the state now;
        the caller steps in slices far shorter than a cycle)."""
        if self.silent:
            return
        period = 1.0 / self.rate_hz
        while self.next_cycle <= t + 1e-12:
            tc = self.next_cycle
            self.next_cycle += period
            if self.line_free > tc:
                continue                                    # still sending the last cycle
            bt = self.byte_time_s()
            end = tc
            for b in self._sample(truth, tc):
                end += bt
                self.queue.append((end, b))
            self.line_free = end

    def take(self, t: float) -> bytes:
        """The bytes whose last bit left the part by time t."""
        out = bytearray()
        q = self.queue
        while q and q[0][0] <= t + 1e-12:
            out.append(q.popleft()[1])
        return bytes(out)

    def stop(self) -> None:
        """The part goes silent (fault imu_silent): nothing more leaves it."""
        self.silent = True
        self.queue.clear()
