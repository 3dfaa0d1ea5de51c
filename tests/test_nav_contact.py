"""Dead reckoning against the pool's walls (nav.h, "Contacts"), the core's nav called directly
(hil.core_units): a point robot with the firmware's drag law swims into a hard wall (the pool
model's spring-damper), its accelerometer (specific force in B, noise, tilt) fed to nav_accel
as the JY901 would. The estimate must stop at the wall with the robot, slide along it, leave
it, and never see a wall in open water."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil.core_units import load

U = load()
ffi, lib = U.ffi, U.lib
G = 9.80665
DT = 0.02
M, K_LIN, K_QUAD = 12.0, 2.0, 50.0
WALL_X = 1.0                      # the centre's contact limit
K_WALL, C_WALL = 2000.0, 300.0   # the pool model's contact spring-damper


def _cfg():
    c = ffi.new("nav_cfg_t *")
    c.m_eff_kg, c.k_lin, c.k_quad, c.tau_thrust_s = M, K_LIN, K_QUAD, 0.0
    c.inv_m_eff = 1.0 / M
    c.dr_err, c.dr_err0 = 0.015, 0.02
    return c


def _rot(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


class Swim:
    """The truth (a point robot, the firmware's drag law, a wall at x = WALL_X) and the core's
    estimate, stepped together at 50 Hz."""

    def __init__(self, seed=1, accel=True, noise=0.02, wall_y=None):
        self.rng = np.random.default_rng(seed)
        self.accel, self.noise, self.wall_y = accel, noise, wall_y
        self.c = _cfg()
        self.n = ffi.new("nav_t *")
        lib.nav_init(self.n)
        lib.nav_reset_origin(self.n, self.c)
        self.p = np.zeros(2)
        self.v = np.zeros(2)
        self.b = ffi.new("float[3][8]")
        self.b[0][0] = 1.0   # unit 0's tangential force: body x
        self.b[1][2] = 1.0   # unit 1's: body y
        self.walls = 0       # steps the estimate held a wall
        self.yaw = 0.0

    def step(self, fx_b, fy_b, yaw=0.0, roll=0.0, pitch=0.0, r=0.0):
        self.yaw = yaw
        cy, sy = math.cos(yaw), math.sin(yaw)
        f_w = np.array([fx_b * cy - fy_b * sy, fx_b * sy + fy_b * cy])
        sp = float(np.hypot(*self.v))
        a = (f_w - (K_LIN + K_QUAD * sp) * self.v) / M
        pen = self.p[0] - WALL_X
        if pen > 0.0:
            a[0] -= (K_WALL * pen + C_WALL * max(self.v[0], 0.0)) / M
        if self.wall_y is not None and self.p[1] > self.wall_y:
            a[1] -= (K_WALL * (self.p[1] - self.wall_y) + C_WALL * max(self.v[1], 0.0)) / M
        # the accelerometer: R^T (a - g), z down, plus white noise
        f_b = _rot(roll, pitch, yaw).T @ np.array([a[0], a[1], -G]) + self.noise * self.rng.standard_normal(3)
        lib.nav_attitude(self.n, self.c, [roll, pitch, yaw], [0.0, 0.0, r])
        if self.accel:
            lib.nav_accel(self.n, [float(f_b[0]), float(f_b[1]), float(f_b[2])])
        lib.nav_propagate(self.n, self.c, [fx_b, fy_b, 0.0, 0.0], [0.0] * 4, self.b, DT)
        self.v = self.v + a * DT
        self.p = self.p + self.v * DT
        self.walls += bool(self.n.wall)

    def turn(self, yaw_to, fx_b, rate=0.5):
        """Turns at rate rad/s (the gyro's r given to the core) from the heading now."""
        n = int(math.ceil(abs(yaw_to - self.yaw) / (rate * DT)))
        r = (yaw_to - self.yaw) / (n * DT)
        for _ in range(n):
            self.step(fx_b, 0.0, yaw=self.yaw + r * DT, r=r)

    def run(self, seconds, *args, **kw):
        for _ in range(int(round(seconds / DT))):
            self.step(*args, **kw)

    def err(self):
        return np.array([self.n.x - self.p[0], self.n.y - self.p[1]])


F_CRUISE = K_LIN * 0.15 + K_QUAD * 0.15 ** 2    # the force that holds 0.15 m/s


def test_the_estimate_stops_at_the_wall_with_the_robot_and_without_the_accelerometer_it_runs_on():
    s, blind = Swim(), Swim(accel=False)
    for sw in (s, blind):
        sw.run(8.0, F_CRUISE, 0.0)            # 1.2 m at 0.15 m/s: into the wall at 1.0 m
        sw.run(20.0, F_CRUISE, 0.0)           # and pressing on it
    assert abs(s.p[0] - WALL_X) < 0.01        # the truth: against the wall
    assert s.n.wall == 1 and not s.n.wall_out   # the x wall only, the pool on its - side
    assert np.abs(s.err()).max() < 0.03, s.err()
    assert blind.err()[0] > 2.5               # the speed model alone swims on through it


def test_sliding_along_the_wall_and_leaving_it():
    s = Swim(seed=2)
    s.turn(math.radians(35), 0.0)
    s.run(10.0, F_CRUISE, 0.0, yaw=math.radians(35))   # hits the wall at an angle, slides along +y
    slid = s.p[1]
    s.run(10.0, F_CRUISE, 0.0, yaw=math.radians(35))
    assert s.p[1] - slid > 0.5                          # the truth slid on
    assert np.abs(s.err()).max() < 0.05, s.err()
    assert s.n.wall
    s.turn(math.radians(180), F_CRUISE)                 # turns away at 0.5 rad/s ...
    s.run(8.0, F_CRUISE, 0.0, yaw=math.radians(180))    # ... and leaves the wall
    assert s.p[0] < WALL_X - 0.5
    assert not s.n.wall
    assert np.abs(s.err()).max() < 0.06, s.err()


def test_in_a_corner_both_walls_hold():
    s = Swim(seed=6, wall_y=0.8)
    s.turn(math.radians(30), 0.0)
    s.run(30.0, F_CRUISE, 0.0, yaw=math.radians(30))    # into the x wall, along it into the y wall
    s.turn(math.radians(60), F_CRUISE)                  # pressing into the corner, turning
    s.run(20.0, F_CRUISE, 0.0, yaw=math.radians(60))
    assert abs(s.p[0] - WALL_X) < 0.01 and abs(s.p[1] - 0.8) < 0.01
    assert s.n.wall == 3 and s.n.wall_out == 0           # both walls, the pool on their - sides
    assert np.abs(s.err()).max() < 0.05, s.err()


@pytest.mark.parametrize("seed", [3, 4, 5])
def test_no_wall_in_open_water_through_starts_stops_turns_and_tilt(seed):
    """Full thrust on and off, reversals, turns, +-3 deg of roll and pitch, noise 0.04 m/s^2
    (twice the simulator's): the accelerometer agrees with the model, no contact is seen."""
    s = Swim(seed=seed, noise=0.04)
    s.p[0] = s.n.x = -50.0               # far from the wall
    rng = np.random.default_rng(seed)
    yaw = 0.0
    for k in range(60):                  # 60 s, a new command every second
        f = float(rng.choice([-1.0, 0.0, 0.5, 1.0])) * 2.0 * F_CRUISE
        r = float(rng.uniform(-0.5, 0.5))          # turning at up to 0.5 rad/s
        roll, pitch = (float(x) for x in rng.uniform(-0.05, 0.05, 2))
        for _ in range(50):
            yaw += r * DT
            s.step(f, 0.0, yaw=yaw, roll=roll, pitch=pitch, r=r)
    assert s.walls == 0
    assert np.abs(s.err()).max() < 0.05, s.err()
