"""The core's sensor parsers, PID and mixer, called directly (hil.core_units): the JY901
packets and their scaling, the MS5837 CRC-4 and the datasheet's compensation example, the
PID's anti-windup and derivative, and the mixer against its frame table (hypothesis)."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hil.core_units import load
from hil.sensors import jy901 as jy
from hil.sensors import ms5837 as ms

U = load()
ffi, lib = U.ffi, U.lib
G = 9.80665


def _feed(j, data: bytes) -> int:
    got = 0
    for k in range(0, len(data), 200):
        chunk = data[k:k + 200]
        got |= lib.jy901_feed(j, chunk, len(chunk))
    return got


def _parser():
    j = ffi.new("jy901_t *")
    lib.jy901_init(j)
    return j


def test_jy901_acceleration_rate_and_angle_with_their_scaling_and_the_mounting():
    j = _parser()
    # board frame (FLU) values: a = (0.5, -0.25, 1.0) g, w = (10, -20, 30) deg/s, angles (5, -10, 170) deg
    acc = jy.packet(0x51, [round(0.5 / 16 * 32768), round(-0.25 / 16 * 32768), round(1.0 / 16 * 32768), 2150])
    rate = jy.packet(0x52, [round(10 / 2000 * 32768), round(-20 / 2000 * 32768), round(30 / 2000 * 32768), 2150])
    ang = jy.packet(0x53, [round(5 / 180 * 32768), round(-10 / 180 * 32768), round(170 / 180 * 32768), 0])
    assert _feed(j, acc + rate + ang) == 0x07
    # body frame B (FRD) = diag(1, -1, -1) * board (jy901.h)
    assert list(j.accel_mps2) == pytest.approx([0.5 * G, 0.25 * G, -1.0 * G], abs=16 * G / 32768)
    assert list(j.rate_rps) == pytest.approx([math.radians(v) for v in (10, 20, -30)], abs=math.radians(2000 / 32768))
    assert list(j.euler_rad) == pytest.approx([math.radians(v) for v in (5, 10, -170)], abs=math.radians(180 / 32768))
    assert j.temp_c == pytest.approx(21.5)
    assert (j.good, j.bad) == (3, 0)


def test_jy901_bad_checksum_is_dropped_and_the_parser_resynchronises_after_garbage():
    j = _parser()
    good = jy.packet(0x53, [1000, 2000, 3000, 0])
    bad = bytearray(good)
    bad[-1] ^= 0x01
    rng = random.Random(50)
    garbage = bytes(rng.randrange(256) for _ in range(97)) + b"\x55\x53\x01"  # a false start, too
    got = _feed(j, bytes(bad) + garbage + good)
    assert got == 0x04 and j.good == 1 and j.bad >= 1
    assert j.euler_rad[2] == pytest.approx(-math.radians(3000 * 180 / 32768), abs=1e-6)


def test_jy901_setup_commands_are_the_documented_ones():
    out = ffi.new("uint8_t[5]")
    cmds = []
    for i in range(5):
        lib.jy901_setup_cmd(i, out)
        cmds.append(bytes(out))
    assert cmds == [bytes.fromhex(h) for h in ("ffaa6988b5", "ffaa030800", "ffaa020e00", "ffaa040400", "ffaa000000")]


def test_ms5837_crc4_of_the_prom_and_the_datasheet_compensation_example():
    prom = ms.prom_words()
    words = ffi.new("uint16_t[8]", prom)
    assert lib.ms5837_crc4(words) == prom[0] >> 12 == ms.crc4(prom)
    broken = list(prom)
    broken[3] ^= 0x0100
    assert lib.ms5837_crc4(ffi.new("uint16_t[8]", broken)) != prom[0] >> 12
    t, p = ffi.new("int32_t *"), ffi.new("int32_t *")
    lib.ms5837_compensate(words, 4958179, 6815414, t, p)
    assert (t[0], p[0]) == (1981, 39998)  # floor divisions: TEMP 1981, P 3999.8 mbar


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 1.0), st.floats(-2.0, 35.0))
def test_ms5837_compensation_matches_the_python_model_across_depth_and_temperature(depth_m, temp_c):
    d1, d2 = ms.raw_for(ms.pressure_pa(depth_m), temp_c)
    t, p = ffi.new("int32_t *"), ffi.new("int32_t *")
    lib.ms5837_compensate(ffi.new("uint16_t[8]", ms.prom_words()), d1, d2, t, p)
    assert (t[0], p[0]) == ms.compensate(d1, d2)


@settings(max_examples=500, deadline=None)
@given(st.integers(0, (1 << 24) - 1), st.integers(0, (1 << 24) - 1),
       st.tuples(*[st.integers(0, 0xFFFF)] * 6))
def test_ms5837_compensation_matches_the_python_model_for_any_raw_values_and_calibration(d1, d2, c):
    """Every 24-bit D1, D2 and 16-bit C1..C6, so every branch (below 20 and -15 degC) and the
    widest intermediates: the firmware keeps dT and TEMP in 32 bits and widens their products."""
    t, p = ffi.new("int32_t *"), ffi.new("int32_t *")
    lib.ms5837_compensate(ffi.new("uint16_t[8]", [0, *c, 0]), d1, d2, t, p)
    assert (t[0], p[0]) == ms.compensate(d1, d2, c)


def _pid(kp=1.0, ki=0.0, kd=0.0, d_hz=0.0, i_max=10.0, out_max=100.0, wrap=False):
    p = ffi.new("pid_loop_t *")
    lib.pid_init(p, kp, ki, kd, d_hz, i_max, out_max, wrap)
    return p


def test_pid_integrator_does_not_wind_up_while_the_actuator_saturates():
    p = _pid(kp=0.0, ki=1.0)
    for _ in range(50):
        lib.pid_update(p, 1.0, 0.0, 0.02, 0)
    i0 = p.integ
    assert i0 == pytest.approx(1.0, rel=1e-5)  # 1 s of error 1 at ki 1
    for _ in range(100):
        lib.pid_update(p, 1.0, 0.0, 0.02, +1)  # saturated in the direction it integrates
    assert p.integ == pytest.approx(i0)
    lib.pid_update(p, -1.0, 0.0, 0.02, +1)      # but it may come back
    assert p.integ < i0
    for _ in range(1000):
        lib.pid_update(p, 5.0, 0.0, 0.02, 0)
    assert p.integ == pytest.approx(10.0)       # i_max


def test_pid_derivative_acts_on_the_measurement_not_on_a_setpoint_step():
    p = _pid(kp=0.0, kd=1.0)
    lib.pid_update(p, 0.0, 0.0, 0.02, 0)
    assert lib.pid_update(p, 5.0, 0.0, 0.02, 0) == 0.0    # setpoint kick: none
    assert lib.pid_update(p, 5.0, 0.1, 0.02, 0) == pytest.approx(-5.0)  # d(meas)/dt = 0.1 / 0.02


def test_pid_wraps_an_angle_error_and_rejects_non_finite_input():
    p = _pid(kp=1.0, wrap=True)
    assert lib.pid_update(p, math.radians(179), math.radians(-179), 0.02, 0) == pytest.approx(math.radians(-2), abs=1e-5)
    q = _pid(kp=1.0, ki=1.0)
    lib.pid_update(q, 1.0, 0.0, 0.02, 0)
    i0 = q.integ
    assert lib.pid_update(q, float("nan"), 0.0, 0.02, 0) == 0.0
    assert lib.pid_update(q, 1.0, float("inf"), 0.02, 0) == 0.0
    assert q.integ == i0


def _mixer(tmax=2.0):
    m = ffi.new("mix_t *")
    assert lib.mix_init(m, tmax) == 0
    return m


def _frame_b():
    """B from the frame table as mix.h defines it, computed here independently."""
    b = np.zeros((6, 8))
    u = ffi.new("mix_unit_t *")
    for i in range(4):
        lib.mix_frame(i, u)
        s, c = math.sin(u.azimuth_rad), math.cos(u.azimuth_rad)
        r = np.array([u.r_m * c, u.r_m * s, u.h_m])
        for j, f in ((2 * i, np.array([-s, c, 0.0])), (2 * i + 1, np.array([0.0, 0.0, 1.0]))):
            b[:3, j] = f
            b[3:, j] = np.cross(r, f)
    return b


def _run_mixer(m, w):
    pulses = ffi.new("uint16_t[8]")
    lib.mix_update(m, ffi.new("float[6]", list(w)), pulses)
    u = np.array([v for i in range(4) for v in (m.unit_ft[i], m.unit_fz[i])])
    return u, list(pulses)


def test_mixer_frame_table_is_sur_iv_and_its_matrix_matches():
    m = _mixer()
    u = ffi.new("mix_unit_t *")
    az = []
    for i in range(4):
        lib.mix_frame(i, u)
        az.append(round(math.degrees(u.azimuth_rad)))
        assert (u.r_m, u.h_m) == pytest.approx((0.16, 0.08))
    assert az == [45, 135, 225, 315]
    assert np.array([[m.b[r][c] for c in range(8)] for r in range(6)]) == pytest.approx(_frame_b(), abs=1e-6)


def test_mixer_generated_table_is_the_pseudo_inverse_of_the_frame():
    """The table mix_init loaded (tools/gen_mix.py's, through the native build) is numpy's
    pinv of B from the frame, to float32 precision, and B M is the 6 x 6 identity."""
    m = _mixer()
    got = np.zeros((8, 6))
    e0 = g0 = 0
    for c in range(6):  # mix.h's encoding: row in bits 0-2, magnitude in 3-5, 0x80 negative
        for e in range(e0, m.nz_end[c]):
            r = m.nz_row[e]
            g = g0 + (r >> 3 & 7)
            assert g < m.nz_gend[c]
            got[r & 7, c] = -m.nz_val[g] if r & 0x80 else m.nz_val[g]
        e0, g0 = m.nz_end[c], m.nz_gend[c]
    b = _frame_b()
    want = np.linalg.pinv(b)
    assert m.nz_end[5] == np.count_nonzero(np.abs(want) > 1e-6 * np.abs(want).max()) == 32
    assert got == pytest.approx(want, rel=2e-7, abs=1e-9)  # float32: 2^-24 = 6e-8 relative
    assert b @ got == pytest.approx(np.eye(6), abs=1e-5)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6))
def test_mixer_reproduces_any_feasible_wrench(parts):
    """A wrench made by feasible unit forces (thrust within T_max, nozzles pushing down) is
    reproduced exactly by the mixer's unit forces (B u = w), with no saturation flagged."""
    b = _frame_b()
    rng = np.random.default_rng(abs(hash(tuple(parts))) % (2 ** 32))
    t = rng.uniform(0.0, 0.45, 4)          # small enough that the min-norm solution stays feasible
    a = rng.uniform(0.3, math.pi - 0.3, 4)  # nozzles pointing down (f_z > 0)
    u_feasible = np.ravel(np.column_stack([t * np.cos(a), t * np.sin(a)]))
    w = b @ u_feasible
    m = _mixer()
    u, pulses = _run_mixer(m, w)
    if (m.sat_pos | m.sat_neg) == 0:
        assert b @ u == pytest.approx(w, abs=2e-4)
        assert all(1000 <= p <= 2000 for p in pulses)
    else:  # (about 1 in 10) the minimum-norm split needed an upward nozzle: flagged, not silent
        assert (m.sat_pos | m.sat_neg) & 0b11100
        assert all(u[1::2] >= 0.0)


def test_mixer_surge_wrench_gives_forward_thrust_with_no_yaw_moment():
    m = _mixer()
    u, pulses = _run_mixer(m, [2.0, 0, 3.0, 0, 0, 0])
    w = _frame_b() @ u
    assert w == pytest.approx([2.0, 0.0, 3.0, 0.0, 0.0, 0.0], abs=1e-4)
    assert (m.sat_pos, m.sat_neg) == (0, 0)


@pytest.mark.parametrize("w", [[8.0, 0, 12.0, 0, 0, 0], [0, 0, 3.0, 0, 0, 4.0], [-6.0, 0, 10.0, 0.3, 0, -1.0]])
def test_mixer_saturation_keeps_the_wrench_direction_and_flags_the_axes(w):
    m = _mixer(tmax=2.0)
    u, pulses = _run_mixer(m, w)
    got = _frame_b() @ u
    w = np.array(w)
    scale = got @ w / (w @ w)
    assert 0.0 < scale < 1.0
    assert got == pytest.approx(scale * w, abs=1e-3)                  # same direction, shorter
    assert max(math.hypot(u[2 * i], u[2 * i + 1]) for i in range(4)) == pytest.approx(2.0, rel=1e-4)
    flagged_pos = {k for k in range(6) if m.sat_pos >> k & 1}
    flagged_neg = {k for k in range(6) if m.sat_neg >> k & 1}
    assert flagged_pos == {k for k in range(6) if w[k] > 0}
    assert flagged_neg == {k for k in range(6) if w[k] < 0}
    assert max(pulses[4:]) == 2000                                   # a motor at full command


def test_mixer_cannot_push_up_and_says_so():
    m = _mixer()
    u, _ = _run_mixer(m, [0, 0, -1.0, 0, 0, 0])  # an upward force: the robot rises on its buoyancy
    assert all(u[1::2] == 0.0)
    assert m.sat_neg & (1 << 2)
