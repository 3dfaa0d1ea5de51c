"""Sensor models: the JY901 byte stream and configuration, the MS5837-30BA's numbers and its C
I2C slave (through a small cffi build under build/parts/)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest
from hypothesis import given, settings, strategies as st

from hil.parts import build as parts_build
from hil.scenario import Imu
from hil.sensors import jy901 as J
from hil.sensors.ms5837 import C_DATASHEET, _raw_for_bisect, compensate, crc4, pressure_pa, prom_words, raw_for

QUIET = Imu(angle_sigma_deg=0.0, rate_sigma_dps=0.0, accel_sigma_mps2=0.0, yaw_drift_dps=0.0)


def level(yaw=0.0, roll=0.0, pitch=0.0, rate=(0.0, 0.0, 0.0), sf=(0.0, 0.0, -J.G)):
    return SimpleNamespace(euler_rad=(roll, pitch, yaw), rate_b=rate, specific_force_b=sf)


def packets_by_kind(data):
    return {k: w for k, w in J.parse_packets(data)}


# ---------------------------------------------------------------------- JY901
def test_packet_layout_and_checksum():
    p = J.packet(0x53, (100, -2, 32767, 0x1234))
    assert len(p) == 11 and p[0] == 0x55 and p[1] == 0x53
    assert p[2:4] == b"\x64\x00" and p[4:6] == b"\xfe\xff" and p[8:10] == b"\x34\x12"
    assert p[10] == sum(p[:10]) & 0xFF
    assert J.parse_packets(b"\x00\x55" + p + p[:5]) == [(0x53, (100, -2, 32767, 0x1234))]


def test_level_at_rest_reads_plus_one_g_on_the_board_z_axis():
    imu = J.Jy901(QUIET, seed=1)
    imu.advance(0.0, level())
    k = packets_by_kind(imu.take(1.0))
    assert sorted(k) == [0x51, 0x52, 0x53, 0x54]
    assert k[0x51][:3] == (0, 0, 2048)            # 1 g / 16 g * 32768
    assert k[0x51][3] == 2000                      # 20.00 degC
    assert k[0x52][:3] == (0, 0, 0) and k[0x53][:3] == (0, 0, 0)


def test_mounting_flu_signs_and_yaw_relative_to_power_on():
    imu = J.Jy901(QUIET, seed=1)
    imu.advance(0.0, level(yaw=1.0))               # power-on heading: 1 rad
    imu.take(1.0)
    imu.advance(0.1, level(yaw=1.5, roll=0.1, pitch=0.2, rate=(0.1, 0.2, 0.3), sf=(1.0, 2.0, -9.0)))
    k = packets_by_kind(imu.take(1.0))
    s_ang, s_rate, s_acc = 32768 / 180, 32768 / 2000, 32768 / (16 * J.G)
    assert k[0x53][0] == round(math.degrees(0.1) * s_ang)       # roll_board = roll_B
    assert k[0x53][1] == round(-math.degrees(0.2) * s_ang)      # pitch_board = -pitch_B
    assert k[0x53][2] == round(-math.degrees(0.5) * s_ang)      # yaw_board = -(yaw_B - yaw at power-on)
    assert k[0x52][:3] == tuple(round(v * s_rate) for v in (math.degrees(0.1), -math.degrees(0.2), -math.degrees(0.3)))
    assert k[0x51][:3] == tuple(round(v * s_acc) for v in (1.0, -2.0, 9.0))


def test_factory_default_is_10_hz_at_9600_baud_bytes_at_the_line_rate():
    imu = J.Jy901(QUIET, seed=1)
    assert imu.baud == 9600 and imu.rate_hz == 10.0
    imu.advance(1.0, level())                      # cycles at 0.0, 0.1, ..., 1.0
    assert len(imu.queue) == 11 * 44
    first_end, last_end = imu.queue[0][0], imu.queue[43][0]
    assert first_end == pytest.approx(10 / 9600) and last_end == pytest.approx(44 * 10 / 9600)
    assert len(imu.take(44 * 10 / 9600)) == 44     # one cycle has left the part 45.8 ms after it began
    assert len(imu.take(0.1)) == 0


def cmd(reg, value):
    return bytes([0xFF, 0xAA, reg, value & 0xFF, value >> 8])


def test_configuration_needs_the_unlock_and_saved_settings_survive_a_power_cycle():
    imu = J.Jy901(QUIET, seed=1)
    imu.receive(cmd(0x03, 0x08), 0.0)              # locked: ignored
    assert imu.rate_hz == 10.0
    imu.receive(b"\x00" + cmd(0x69, 0xB588) + cmd(0x04, 0x06) + cmd(0x03, 0x08), 0.5)
    assert imu.baud == 115200 and imu.rate_hz == 50.0
    imu.power_cycle(1.0)                           # not saved: factory settings again
    assert imu.baud == 9600 and imu.rate_hz == 10.0
    imu.receive(cmd(0x69, 0xB588) + cmd(0x04, 0x05) + cmd(0x03, 0x08), 2.0)
    imu.receive(cmd(0x00, 0x0000)[:3], 2.0)       # a command split across two reads
    imu.receive(cmd(0x00, 0x0000)[3:], 2.0)
    imu.power_cycle(3.0)
    assert imu.baud == 57600 and imu.rate_hz == 50.0
    imu.receive(cmd(0x03, 0x09), 20.0)             # the unlock lasted 10 s
    assert imu.rate_hz == 50.0


def test_50_hz_does_not_fit_9600_baud_so_the_part_lowers_its_rate():
    imu = J.Jy901(QUIET, seed=1)
    imu.receive(cmd(0x69, 0xB588) + cmd(0x03, 0x08), 0.0)
    imu.advance(10.0, level())
    # 44 bytes take 45.8 ms at 9600 baud: of the 20 ms cycles only every third one starts (60 ms)
    assert len(imu.queue) // 44 == pytest.approx(10.0 / 0.06, abs=2)
    imu2 = J.Jy901(QUIET, seed=1)
    imu2.receive(cmd(0x69, 0xB588) + cmd(0x04, 0x06) + cmd(0x03, 0x08), 0.0)
    imu2.advance(10.0, level())
    assert len(imu2.queue) // 44 == 500


def test_noise_is_seeded_and_yaw_drifts_at_its_rate():
    cfg = Imu(angle_sigma_deg=0.0, rate_sigma_dps=0.5, accel_sigma_mps2=0.0, yaw_drift_dps=0.5)
    a, b = J.Jy901(cfg, seed=3), J.Jy901(cfg, seed=3)
    for t in (0.0, 20.0):
        a.advance(t, level())
        b.advance(t, level())
    da, db = a.take(100.0), b.take(100.0)
    assert da == db
    yaws = [w[2] for k, w in J.parse_packets(da) if k == 0x53]
    assert yaws[-1] * 180 / 32768 == pytest.approx(0.5 * 20.0, abs=0.01)
    rates = [w[0] * 2000 / 32768 for k, w in J.parse_packets(da) if k == 0x52]
    assert 0.2 < (sum(r * r for r in rates) / len(rates)) ** 0.5 < 0.8


def test_silent_imu_sends_nothing():
    imu = J.Jy901(QUIET, seed=1)
    imu.advance(0.5, level())
    imu.stop()
    imu.advance(2.0, level())
    assert imu.take(5.0) == b""


# ---------------------------------------------------------------------- MS5837 numbers
def test_datasheet_example_first_and_second_order():
    assert compensate(4958179, 6815414, second_order=False) == (1981, 39998)
    assert compensate(4958179, 6815414) == (1981, 39998)


def test_prom_has_a_valid_crc4_and_the_30ba_version():
    w = prom_words()
    assert w[1:7] == list(C_DATASHEET) and w[7] == 0
    assert w[0] >> 12 == crc4(w) and (w[0] >> 5) & 0x7F == 0x1A
    bad = list(w)
    bad[3] ^= 0x0001
    assert crc4(bad) != w[0] >> 12


@settings(max_examples=60, deadline=None, derandomize=True)
@given(depth=st.floats(0.0, 1.0), temp=st.floats(0.0, 35.0))
def test_forward_of_inverse_is_within_one_lsb(depth, temp):
    p = pressure_pa(depth)
    d1, d2 = raw_for(p, temp)
    t_out, p_out = compensate(d1, d2)
    assert abs(t_out - round(temp * 100)) <= 1
    assert abs(p_out - round(p / 10)) <= 1



@settings(max_examples=300, deadline=None, derandomize=True)
@given(p=st.one_of(st.floats(90000.0, 115000.0), st.floats(-1e5, 4e6)), temp=st.floats(-45.0, 85.0))
def test_closed_form_inverse_gives_the_bisections_numbers(p, temp):
    # raw_for inverts the compensation in integers; the two bisections are the reference
    assert raw_for(p, temp) == _raw_for_bisect(p, temp)


# ---------------------------------------------------------------------- MS5837 C slave
@pytest.fixture(scope="module")
def part():
    return parts_build.load()


def new_slave(part):
    s = part.ffi.new("ms5837_slave_t *")
    part.lib.ms5837_slave_init(s, prom_words())
    return s


def command(lib, s, byte, now):
    assert lib.ms5837_slave_start(s, 0x76, False, now)
    ack = lib.ms5837_slave_write(s, byte, now)
    lib.ms5837_slave_stop(s)
    return ack


def read_n(lib, s, n, now):
    assert lib.ms5837_slave_start(s, 0x76, True, now)
    out = [lib.ms5837_slave_read(s, now) for _ in range(n)]
    lib.ms5837_slave_stop(s)
    return out


def test_slave_address_and_presence(part):
    lib, s = part.lib, new_slave(part)
    assert not lib.ms5837_slave_start(s, 0x77, False, 0)
    assert lib.ms5837_slave_start(s, 0x76, False, 0)
    lib.ms5837_slave_stop(s)
    lib.ms5837_slave_set_present(s, False)
    assert not lib.ms5837_slave_start(s, 0x76, False, 0)


def test_slave_reset_makes_it_busy_then_prom_reads_msb_first(part):
    lib, s = part.lib, new_slave(part)
    assert command(lib, s, 0x1E, 1000)
    assert not lib.ms5837_slave_start(s, 0x76, False, 1000 + 2799)      # still reloading
    words = []
    for i in range(8):
        command(lib, s, 0xA0 + 2 * i, 1000 + 2800 + i)
        hi, lo = read_n(lib, s, 2, 1000 + 2800 + i)
        words.append(hi << 8 | lo)
    assert words == prom_words()


def test_slave_conversion_time_and_read_once(part):
    lib, s = part.lib, new_slave(part)
    lib.ms5837_slave_set_raw(s, 4958179, 6815414)
    t = 10_000
    command(lib, s, 0x4A, t)                       # D1 at OSR 8192: 18.08 ms
    command(lib, s, 0x00, t + 18_000)              # too early: 0
    assert read_n(lib, s, 3, t + 18_000) == [0, 0, 0]
    command(lib, s, 0x4A, t + 20_000)
    command(lib, s, 0x00, t + 20_000 + 18_080)
    b = read_n(lib, s, 3, t + 20_000 + 18_080)
    assert b[0] << 16 | b[1] << 8 | b[2] == 4958179
    command(lib, s, 0x00, t + 60_000)              # a second read of the same result: 0
    assert read_n(lib, s, 3, t + 60_000) == [0, 0, 0]
    command(lib, s, 0x50, t + 70_000)              # D2 at OSR 256: 0.60 ms
    command(lib, s, 0x00, t + 70_600)
    b = read_n(lib, s, 3, t + 70_600)
    assert b[0] << 16 | b[1] << 8 | b[2] == 6815414
    assert [lib.ms5837_slave_conversion_us(i) for i in range(6)] == [600, 1170, 2280, 4540, 9040, 18080]


class SlaveReference:
    """The slave's documented rules, in Python, for the property test below."""

    CONV = (600, 1170, 2280, 4540, 9040, 18080)

    def __init__(self, prom):
        self.prom, self.d1, self.d2 = prom, 0, 0
        self.busy_until = 0
        self.conv = None            # (value, done_us)
        self.valid = None
        self.out = []

    def command(self, cmd, now):
        if now < self.busy_until:
            return None             # NACK on the address
        if self.conv is not None and now >= self.conv[1]:
            self.valid, self.conv = self.conv[0], None
        if cmd == 0x1E:
            self.busy_until, self.conv, self.valid, self.out = now + 2800, None, None, []
        elif 0xA0 <= cmd <= 0xAE and cmd % 2 == 0:
            w = self.prom[(cmd - 0xA0) // 2]
            self.out = [w >> 8, w & 0xFF]
        elif (0x40 <= cmd <= 0x4A or 0x50 <= cmd <= 0x5A) and cmd % 2 == 0:
            self.conv = (self.d1 if cmd < 0x50 else self.d2, now + self.CONV[(cmd & 0x0F) >> 1])
            self.valid, self.out = None, []
        elif cmd == 0x00:
            v = self.valid if self.valid is not None else 0
            self.valid = None
            self.out = [v >> 16 & 0xFF, v >> 8 & 0xFF, v & 0xFF]
        return True

    def read(self, n):
        out = (self.out + [0] * n)[:n]
        self.out = []
        return out


commands = st.sampled_from([0x1E, 0x00, 0x40, 0x44, 0x48, 0x4A, 0x50, 0x52, 0x58, 0x5A, 0xA0, 0xA6, 0xAE, 0x37])


@settings(max_examples=80, deadline=None, derandomize=True)
@given(st.lists(st.tuples(commands, st.integers(0, 25_000), st.integers(0, 3)), min_size=1, max_size=25),
       st.integers(0, 2 ** 24 - 1), st.integers(0, 2 ** 24 - 1))
def test_slave_follows_its_rules_for_any_command_sequence(part, seq, d1, d2):
    lib = part.lib
    s = new_slave(part)
    lib.ms5837_slave_set_raw(s, d1, d2)
    ref = SlaveReference(prom_words())
    ref.d1, ref.d2 = d1, d2
    now = 0
    for cmd, gap_us, n_read in seq:
        now += gap_us
        want = ref.command(cmd, now)
        ack = lib.ms5837_slave_start(s, 0x76, False, now)
        assert ack == (want is not None)
        if not ack:
            continue
        assert lib.ms5837_slave_write(s, cmd, now)
        lib.ms5837_slave_stop(s)
        if n_read:
            ack = lib.ms5837_slave_start(s, 0x76, True, now)
            assert ack == (now >= ref.busy_until)      # right after a reset: busy, no ACK
            if ack:
                got = [lib.ms5837_slave_read(s, now) for _ in range(n_read)]
                lib.ms5837_slave_stop(s)
                assert got == ref.read(n_read)
