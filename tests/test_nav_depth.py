"""The dead reckoning's vertical channel (nav.h, nav_depth), the core's nav called directly
(hil.core_units): vz from the pressure sensor's readings over their real interval, low-passed,
and the drag on the speed through the water with it. A dive's vz must come out right whether
the readings arrive every 21 ms (the driver polled often, the native build) or every ~84 ms
(the AVR image, which polls it once a wake), the readings' noise must be smoothed away, and a
dive must slow the modelled surge as it slows the robot's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil.core_units import load
from hil.sim.why import firmware_constants
from test_nav_contact import K_LIN, K_QUAD
from test_nav_contact import _cfg as _swim_cfg

U = load()
ffi, lib = U.ffi, U.lib
TAU = firmware_constants("nav.h", "NAV_")["NAV_TAU_VZ_S"]


def _cfg():
    """test_nav_contact's point robot (its drag law), the sensor 5 cm above the centre."""
    c = _swim_cfg()
    c.depth_ofs_m, c.z_sigma_m = 0.05, 0.01
    return c


def _dive(interval_ms, t0_ms=1000, seconds=8.0, rate=0.05, noise_m=0.003, quantum_m=0.001, seed=1):
    """Readings of a dive at `rate` m/s from 2 s on, each with white noise and the driver's
    1 mm (10 Pa) resolution; returns (t_s, vz, raw differences / interval) after each reading."""
    rng = np.random.default_rng(seed)
    c, n = _cfg(), ffi.new("nav_t *")
    lib.nav_init(n)
    out, last = [], None
    for k in range(int(seconds * 1000 / interval_ms)):
        t_s = k * interval_ms / 1000.0
        depth = rate * max(0.0, t_s - 2.0) + 0.1 + rng.normal(0.0, noise_m)
        depth = round(depth / quantum_m) * quantum_m if quantum_m else depth
        lib.nav_depth(n, c, depth, (t0_ms + k * interval_ms) & 0xFFFFFFFF)
        raw = (depth - last) / (interval_ms / 1000.0) if last is not None else 0.0
        last = depth
        out.append((t_s, n.vz, raw))
        assert n.z == pytest.approx(depth + 0.05, abs=1e-6)
    return np.array(out)


@pytest.mark.parametrize("interval_ms", [21, 84])
def test_vz_follows_a_dive_at_the_readings_real_interval_and_smooths_their_noise(interval_ms):
    d = _dive(interval_ms)
    t, vz, raw = d[:, 0], d[:, 1], d[:, 2]
    still, diving = (t > 0.5) & (t < 2.0), t > 2.0 + 4 * TAU
    # the raw differences are mostly noise: 3 mm over 21 ms is 0.2 m/s rms against 0.05
    assert np.sqrt(np.mean(raw[diving] ** 2)) > (0.15 if interval_ms == 21 else 0.06)
    assert abs(np.mean(vz[diving]) - 0.05) < 0.004          # the dive's rate, at either interval
    assert np.sqrt(np.mean((vz[diving] - 0.05) ** 2)) < 0.02
    assert np.sqrt(np.mean(vz[still] ** 2)) < 0.02


@pytest.mark.parametrize("interval_ms", [21, 84])
def test_vz_lags_a_dive_by_its_time_constant(interval_ms):
    """Exact readings: a first-order lag, 1 - (TAU / (TAU + dt))^m of the rate m readings
    after the dive began (the discrete form of 1 - exp(-t / TAU), slower by < 1 %)."""
    d = _dive(interval_ms, noise_m=0.0, quantum_m=0.0)
    t, vz = d[:, 0], d[:, 1]
    dt = interval_ms / 1000.0
    for after in (TAU, 3 * TAU):
        k = np.searchsorted(t, 2.0 + after)
        m = k - np.searchsorted(t, 2.0, side="right") + 1       # readings since the onset
        want = [(1 - (TAU / (TAU + dt)) ** j) * 0.05 for j in (m - 1, m)]
        assert want[0] <= vz[k] <= want[1] and vz[k] >= (1 - math.exp(-(after - dt) / TAU)) * 0.05 * 0.99
    assert np.all(vz[t <= 2.0] == 0.0)


def test_vz_is_the_same_across_the_millisecond_clocks_wrap():
    a = _dive(84, t0_ms=1000)
    b = _dive(84, t0_ms=(1 << 32) - 3000)        # the clock wraps 3 s into the dive's readings
    assert np.array_equal(a[:, 1], b[:, 1])


def test_the_first_reading_sets_depth_only_and_a_non_finite_one_is_ignored():
    c, n = _cfg(), ffi.new("nav_t *")
    lib.nav_init(n)
    lib.nav_depth(n, c, 0.3, 5000)
    assert (n.z, n.vz, n.have_depth) == (pytest.approx(0.35), 0.0, True)
    lib.nav_depth(n, c, math.nan, 5084)
    lib.nav_depth(n, c, math.inf, 5168)
    assert (n.z, n.vz) == (pytest.approx(0.35), 0.0)
    lib.nav_depth(n, c, 0.3, 5168)               # the same depth 168 ms later: still 0
    assert n.vz == 0.0
    lib.nav_depth(n, c, 0.3, 5168)               # no time between two readings: no division
    assert n.vz == 0.0 and math.isfinite(n.z)


@pytest.mark.parametrize("vz", [0.0, 0.1, -0.1])
def test_a_dive_slows_the_modelled_surge_as_a_spheres_drag_does(vz):
    """The quadratic drag acts on the speed through the water: at a steady surge force F the
    surge settles where F = (k_l + k_q sqrt(u^2 + vz^2)) u."""
    c, n = _cfg(), ffi.new("nav_t *")
    lib.nav_init(n)
    lib.nav_reset_origin(n, c)
    n.vz = vz
    b = ffi.new("float[3][8]")
    b[0][0] = 1.0
    ft, fz = ffi.new("float[4]", [0.6, 0, 0, 0]), ffi.new("float[4]")
    for _ in range(2000):
        lib.nav_propagate(n, c, ft, fz, b, 0.02)
    u = n.u
    assert 0.6 == pytest.approx((K_LIN + K_QUAD * math.hypot(u, vz)) * u, rel=1e-3)
    free = (-K_LIN + math.sqrt(K_LIN ** 2 + 4 * K_QUAD * 0.6)) / (2 * K_QUAD)   # vz = 0
    assert (u < free - 0.01) if vz else u == pytest.approx(free, rel=1e-3)
