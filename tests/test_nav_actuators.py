"""The dead reckoning's model of the jets (nav_actuators, nav.h "Speed"), the core's nav called
directly (hil.core_units), against the pool model's actuators (hil.world.robot: the servo's
rate-limited lag, the motor's lag, DESIGN.md) driven by the same commands as pulses: each unit's
nozzle angle, thrust and its tangential and vertical force must follow the plant's. A nozzle
that reverses its tangential force swings through the vertical at the servo's 6 rad/s for half
a second; a lag on the commanded force, the model before, is far off there (the test shows by
how much), and it made the estimate 20 % slow in the avoidance's fast turns."""

from __future__ import annotations

import math

import numpy as np

from hil.core_units import load
from hil.sim.why import firmware_constants
from hil.world.robot import RobotModel, RobotState

U = load()
ffi, lib = U.ffi, U.lib
DT = 0.02                 # the firmware's step
PLANT_DT = 0.002          # the pool model's (sim.step_s)
TAU_T = 0.15              # NAV_TAU_T, the motor's lag (DESIGN.md)
NAV = firmware_constants("nav.h", "NAV_")   # the servo's figures are DESIGN.md's


def _cfg(tmax=2.0):
    """The per-step values ctl.c derives for the 50 Hz step (nav.h's nav_cfg_t)."""
    c = ffi.new("nav_cfg_t *")
    c.tau_thrust_s = TAU_T
    c.lag_q16 = int(DT / (TAU_T + 0.5 * DT) * 65536)           # 1 - exp(-dt / tau), 2nd order
    c.srv_k_q16 = int(DT / NAV["NAV_SERVO_TAU_S"] * 65536 + 0.5)
    c.srv_step = int(DT * NAV["NAV_SERVO_RPS"] * 32000 / math.pi + 0.5)
    c.ft_n_lsb = tmax / (32000 * 4096)
    c.fz_n_lsb = tmax / (32000 * 16384)
    return c


def _pulses(alpha, thrust):
    """The mixer's pulses (mix.c, rounded to the microsecond): the nozzle's [0, pi] on
    1000-2000 us, the thrust's 0-2 N on 1000-2000 us."""
    return ([int(round(1000.0 + a / math.pi * 1000.0)) for a in alpha],
            [int(round(1000.0 + t / 2.0 * 1000.0)) for t in thrust])


def _script():
    """(seconds, alpha[4], thrust[4]): a yaw reversal (every unit's tangential force from + to
    -, full thrust), a surge while two units reverse, small nozzle steps, thrust steps."""
    half = math.pi / 2
    return [(1.0, [0.0] * 4, [1.0] * 4),
            (1.0, [math.pi] * 4, [1.0] * 4),          # reversal: 0 -> pi through the vertical
            (1.0, [0.0, math.pi, 0.3, 2.8], [1.5, 0.5, 1.0, 0.2]),
            (0.5, [0.35, math.pi - 0.05, 0.25, 2.9], [1.5, 0.5, 1.0, 0.2]),   # small steps
            (1.0, [half] * 4, [0.4, 1.8, 0.0, 1.0]),  # thrust steps, nozzles vertical
            (1.0, [0.2] * 4, [2.0] * 4)]


def _run():
    model = RobotModel()
    s = RobotState()
    n = ffi.new("nav_t *")
    lib.nav_init(n)
    c = _cfg()
    ft, fz = ffi.new("float[4]"), ffi.new("float[4]")
    lag = np.zeros(4)                     # the old model: the commanded ft, lagged by TAU_T
    g = DT / (TAU_T + DT)
    rows = []
    for seconds, alpha, thrust in _script():
        servo, motor = _pulses(alpha, thrust)
        cmd_ft = np.array(thrust) * np.cos(alpha)
        for _ in range(int(round(seconds / DT))):
            lib.nav_actuators(n, c, servo, motor, ft, fz)
            lag += g * (cmd_ft - lag)
            model.set_pulses(servo, motor)
            for _ in range(int(round(DT / PLANT_DT))):
                model._advance_actuators(s, PLANT_DT)
            rows.append((list(n.unit_x), list(s.nozzle_rad), list(n.unit_tq), list(s.thrust_n),
                         list(ft), list(s.thrust_n * np.cos(s.nozzle_rad)),
                         list(fz), list(s.thrust_n * np.sin(s.nozzle_rad)), list(lag)))
    x, a_pool, tq, t_pool, ft_nav, ft_pool, fz_nav, fz_pool, ft_lag = (np.array(col) for col in zip(*rows))
    # the states in radians and newtons: 1/32 us of pulse (1 us = pi/1000 rad, 2 N / 1000 us)
    return (math.pi / 2 + x / 32.0 * math.pi / 1000.0, a_pool, tq / 32.0 * 2.0 / 1000.0, t_pool,
            ft_nav, ft_pool, fz_nav, fz_pool, ft_lag)


def test_the_jets_model_follows_the_pool_models_servos_and_motors():
    a_nav, a_pool, t_nav, t_pool, ft_nav, ft_pool, fz_nav, fz_pool, ft_lag = _run()
    # the nozzle: the same 6 rad/s swing; the 20 ms Euler step of the 0.05 s lag against the
    # plant's 2 ms one differs most right after a small step
    assert np.abs(a_nav - a_pool).max() < 0.03
    # the motor: dt / (tau + dt) against the plant's exact exp(-dt / tau)
    assert np.abs(t_nav - t_pool).max() < 0.03
    assert np.abs(ft_nav - ft_pool).max() < 0.05        # N, of 2 N at full thrust
    assert np.abs(fz_nav - fz_pool).max() < 0.05
    assert np.abs(ft_nav - ft_pool).mean() < 0.005


def test_a_lag_on_the_commanded_force_is_far_off_in_a_reversal():
    """What the model replaced: in the reversal (1-2 s) a plain lag crosses zero in 0.1 s, the
    nozzle in 0.26 s, and the lag's force is off by most of a newton."""
    _, _, _, _, ft_nav, ft_pool, _, _, ft_lag = _run()
    rev = slice(int(1.0 / DT), int(2.0 / DT))
    assert np.abs(ft_lag[rev] - ft_pool[rev]).max() > 0.5
    assert np.abs(ft_nav[rev] - ft_pool[rev]).max() < 0.05
    # the integral over the reversal (what the speed estimate sees): the lag's is off by more
    # than 0.1 N s per unit, the model's within a hundredth of that
    assert np.abs((ft_lag[rev] - ft_pool[rev]).sum(axis=0) * DT).min() > 0.1
    assert np.abs((ft_nav[rev] - ft_pool[rev]).sum(axis=0) * DT).max() < 0.01


def test_the_extreme_pulses_stay_in_range():
    """Full thrust with the nozzle swinging end to end (1000 <-> 2000 us, the integers' widest
    error): the forces stay within the unit's T_max and the angle within [0, pi]."""
    n = ffi.new("nav_t *")
    lib.nav_init(n)
    c = _cfg()
    ft, fz = ffi.new("float[4]"), ffi.new("float[4]")
    for k in range(400):
        servo = [1000, 2000, 1000, 2000] if (k // 50) % 2 else [2000, 1000, 2000, 1000]
        lib.nav_actuators(n, c, servo, [2000] * 4, ft, fz)
        assert all(-16000 <= x <= 16000 for x in n.unit_x)
        assert all(math.hypot(a, b) <= 2.0 * 1.001 for a, b in zip(ft, fz))
        assert all(b >= -1e-3 for b in fz)                 # the nozzles push down only
    lib.nav_actuators(n, c, [1000] * 4, [1000] * 4, ft, fz)
    for _ in range(100):
        lib.nav_actuators(n, c, [1000] * 4, [1000] * 4, ft, fz)
    assert list(n.unit_x) == [-16000] * 4 and list(n.unit_tq) == [0] * 4 and list(ft) == [0.0] * 4
