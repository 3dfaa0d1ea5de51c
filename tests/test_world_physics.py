"""The pool model (hil.world) against numbers worked out by hand from its parameter table."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from hil.scenario import Disturbance
from hil.world import G, PoolEnv, RobotModel, RobotParams, RobotState, quat_from_euler, thruster_geometry

P = RobotParams()
DT = 0.002
FORWARD_SERVO_US = [2000.0, 2000.0, 1000.0, 1000.0]   # units 0,1 at a = pi, units 2,3 at a = 0


def run(model, state, seconds, t0=0.0):
    t = t0
    for _ in range(round(seconds / DT)):
        model.step(state, t, DT)
        t += DT
    return t


def test_parameter_table_holds_the_brief_numbers():
    assert (P.mass_kg, P.hull_radius_m, P.net_buoyancy_n, P.cg_below_cb_m) == (7.9, 0.125, 0.8, 0.02)
    assert (P.thruster_radius_m, P.thruster_below_m, P.thrust_max_n) == (0.16, 0.08, 2.0)
    assert (P.motor_tau_s, P.servo_tau_s, P.servo_rate_max_rps) == (0.15, 0.05, 6.0)
    # added mass 0.5 rho V: 0.5 * 997 * 4/3 pi 0.125^3 = 4.078 kg
    assert P.added_mass_kg == pytest.approx(4.0783, abs=1e-3)
    # 0.5 rho Cd pi r^2 = 0.5 * 997 * 0.8 * pi * 0.04 = 50.11 N/(m/s)^2
    assert P.drag_quad_n_per_mps2 == pytest.approx(50.115, abs=1e-2)


def test_mixer_geometry_forward_configuration_is_pure_surge():
    m = RobotModel(P)
    f, tq = m.thrust_wrench(np.array([math.pi, math.pi, 0.0, 0.0]), np.full(4, 1.0))
    # each unit gives cos 45 deg = 0.7071 N along +x: 2.828 N in all, nothing sideways or vertical
    assert f == pytest.approx([2 * math.sqrt(2), 0.0, 0.0], abs=1e-12)
    # zero roll and yaw moment; the pitch moment is the jets' depth below the centre times Fx
    assert tq[0] == pytest.approx(0.0, abs=1e-12) and tq[2] == pytest.approx(0.0, abs=1e-12)
    assert tq[1] == pytest.approx(0.08 * 2 * math.sqrt(2), abs=1e-12)


def test_thruster_table_positions_and_directions():
    r, t = thruster_geometry(P)
    c = 0.16 / math.sqrt(2)
    assert r == pytest.approx(np.array([[c, c, 0.08], [-c, c, 0.08], [-c, -c, 0.08], [c, -c, 0.08]]))
    assert t[0] == pytest.approx([-1 / math.sqrt(2), 1 / math.sqrt(2), 0.0])
    m = RobotModel(P)
    # all four nozzles straight down (a = pi/2): 4 N per N of thrust along +z_B, no moment
    f, tq = m.thrust_wrench(np.full(4, math.pi / 2), np.full(4, 1.0))
    assert f == pytest.approx([0.0, 0.0, 4.0], abs=1e-12) and tq == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    # all four at a = 0 (along +t_i): a pure yaw moment 4 * R = 0.64 N m per N, positive
    f, tq = m.thrust_wrench(np.zeros(4), np.full(4, 1.0))
    assert f == pytest.approx([0.0, 0.0, 0.0], abs=1e-12) and tq == pytest.approx([0.0, 0.0, 0.64], abs=1e-12)


def test_pulses_map_to_nozzle_angle_and_thrust_with_their_lags():
    m = RobotModel(P)
    s = RobotState()
    m.set_pulses([1500.0, 900.0, 2500.0, 0.0], [1500.0, 999.0, 2600.0, 0.0])
    assert m.servo_cmd == pytest.approx([math.pi / 2, 0.0, math.pi, math.pi / 2])
    assert m.thrust_cmd == pytest.approx([1.0, 0.0, 2.0, 0.0])
    run(m, s, 0.15)
    # first-order lag: 1 - e^-1 = 63.2 % of the command after one time constant
    assert s.thrust_n[2] == pytest.approx(2.0 * (1 - math.exp(-1)), rel=1e-3)
    # the servo slews at 6 rad/s at most: pi/2 rad from the middle to 0 needs >= 0.262 s
    m2 = RobotModel(P)
    s2 = RobotState()
    m2.set_pulses([1000.0] * 4, [0.0] * 4)
    run(m2, s2, 0.2)
    assert s2.nozzle_rad[0] == pytest.approx(math.pi / 2 - 6.0 * 0.2, abs=1e-9)
    run(m2, s2, 0.5)
    assert s2.nozzle_rad[0] == pytest.approx(0.0, abs=1e-4)


def test_at_rest_with_thrusters_off_it_floats_up_to_float_depth():
    m = RobotModel(P)
    s = RobotState(p=np.array([0.0, 0.0, 0.40]))
    # fully submerged the net force is +0.8 N up: a = -0.8 / (7.9 + 4.078) m/s^2
    assert m.specific_force_b(s, 0.0)[2] == pytest.approx(-G - 0.8 / (7.9 + P.added_mass_kg), rel=1e-9)
    run(m, s, 40.0)
    assert s.p[2] == pytest.approx(0.05, abs=0.001)
    assert abs(s.v[2]) < 0.001
    # out of the water it falls with g * m / (m + m_a) (added mass kept constant, documented)
    s3 = RobotState(p=np.array([0.0, 0.0, -0.3]))
    assert m.buoyancy_n(-0.3) == 0.0
    assert m.specific_force_b(s3, 0.0)[2] == pytest.approx(-G + G * 7.9 / (7.9 + P.added_mass_kg), rel=1e-9)


def test_float_depth_follows_the_parameter():
    p = RobotParams(float_depth_m=-0.02)
    m = RobotModel(p)
    assert m.buoyancy_n(-0.02) == pytest.approx(p.weight_n, rel=1e-9)
    s = RobotState(p=np.array([0.0, 0.0, 0.05]))
    run(m, s, 30.0)
    assert s.p[2] == pytest.approx(-0.02, abs=0.001)


def test_roll_disturbance_decays_by_the_restoring_moment():
    m = RobotModel(P)
    s = RobotState(p=np.array([0.0, 0.0, 0.3]), q=quat_from_euler(0.3, 0.0, 0.0))
    rolls = []
    t = 0.0
    for _ in range(round(8.0 / DT)):
        m.step(s, t, DT)
        t += DT
        rolls.append(s.euler()[0])
    rolls = np.array(rolls)
    # restoring stiffness k = m g 0.02 = 1.55 N m/rad on I = 0.06 kg m^2: w = 5.08 rad/s; the
    # linear damping 0.15 N m s gives zeta = 0.15 / (2 sqrt(k I)) = 0.246. Released from rest,
    # a damped oscillator first crosses zero at (pi - atan(w_d / (zeta w))) / w_d = 0.371 s
    k, inertia = 7.9 * G * 0.02, 0.06
    w = math.sqrt(k / inertia)
    zeta = 0.15 / (2 * math.sqrt(k * inertia))
    wd = w * math.sqrt(1 - zeta ** 2)
    first_zero = np.argmax(rolls < 0) * DT
    assert first_zero == pytest.approx((math.pi - math.atan(wd / (zeta * w))) / wd, rel=0.05)
    assert rolls.min() < -0.05                       # it overshoots: an oscillation,
    assert abs(rolls[-round(1.0 / DT):]).max() < 0.01   # which dies down within 8 s


def test_full_forward_thrust_reaches_the_terminal_speed_of_the_drag_law():
    m = RobotModel(P)
    s = RobotState(p=np.array([0.0, 0.0, 0.3]))
    m.set_pulses(FORWARD_SERVO_US, [2000.0] * 4)
    run(m, s, 30.0)
    # the jets' pitch couple tilts the robot nose up; the horizontal thrust in W is what the
    # drag balances: 50.11 v^2 + 2 v = F
    R_fx = m.thrust_wrench(s.nozzle_rad, s.thrust_n)[0]
    pitch = s.euler()[1]
    f_x_w = R_fx[0] * math.cos(pitch) + R_fx[2] * math.sin(pitch)
    assert s.v[0] == pytest.approx(P.terminal_speed_mps(f_x_w), rel=0.01)
    # 5.66 N level would give 0.317 m/s; the nose-up trim (m g 0.02 sin th = 0.08 F cos th) costs a little
    assert 0.29 < s.v[0] < 0.317
    assert pitch == pytest.approx(math.asin(0.08 * 4 * 2.0 * math.cos(math.pi / 4) / (7.9 * G * 0.02)), abs=0.01)
    assert abs(s.v[1]) < 1e-9 and abs(s.euler()[2]) < 1e-9


def _env(force=(0.0, 0.0, 0.0), sigma=0.0, seed=1, current=(0.0, 0.0, 0.0)):
    d = Disturbance(force_n=force, force_sigma_n=sigma, current_mps=current, tau_s=1.0)
    return PoolEnv(((-0.5, 3.1), (-0.5, 2.1), (0.0, 1.0)), P.collision_radius_m, d, seed, DT)


def test_a_wall_is_hard_and_each_touch_counts_once():
    env = _env(force=(3.0, 0.0, 0.0))                     # pushed along +x into the far wall
    m = RobotModel(P, env)
    s = RobotState(p=np.array([2.5, 0.0, 0.3]))
    t = 0.0
    for _ in range(round(20.0 / DT)):
        m.step(s, t, DT)
        t += DT
        env.advance(t, s.p)
    # 3 N on a 2000 N/m spring: 1.5 mm into the wall at x = 3.1 - 0.27 (critically damped: one touch)
    assert s.p[0] == pytest.approx(3.1 - 0.27 + 3.0 / 2000.0, abs=2e-4)
    assert env.contacts == 1 and env.contacts_by_surface["x_max"] == 1


def test_current_carries_the_robot_at_the_water_speed():
    env = _env(current=(0.05, 0.0, 0.0))
    m = RobotModel(P, env)
    s = RobotState(p=np.array([0.0, 0.0, 0.3]))
    run(m, s, 30.0)
    assert s.v[0] == pytest.approx(0.05, rel=0.01)


def test_random_disturbance_is_seeded_and_has_its_sigma():
    a, b, c = _env(sigma=0.5, seed=7), _env(sigma=0.5, seed=7), _env(sigma=0.5, seed=8)
    xs = []
    for k in range(20000):
        for e in (a, b, c):
            e.advance(k * DT, (0.0, 0.0, 0.3))
        assert np.array_equal(a.rf, b.rf)
        xs.append(a.rf.copy())
    assert not np.array_equal(a.rf, c.rf)
    xs = np.array(xs)
    # stationary Gauss-Markov with tau 1 s over 40 s: the sample std is within ~20 % of 0.5 N
    assert xs.std() == pytest.approx(0.5, rel=0.25)


def test_obstacle_solids_distance_and_motion():
    from hil.scenario import Obstacle
    from hil.world import ObstacleTrack, clearance_to_solid
    c = np.array([1.0, 1.0, 0.3])
    assert clearance_to_solid("sphere", c, 0.1, 0.2, (1.5, 1.0, 0.3)) == pytest.approx(0.4)
    # hemisphere, flat face up at z = 0.3 (z down): above the face the disc is closest
    assert clearance_to_solid("hemisphere", c, 0.1, 0.1, (1.0, 1.0, 0.1)) == pytest.approx(0.2)
    assert clearance_to_solid("hemisphere", c, 0.1, 0.1, (1.3, 1.0, 0.0)) == pytest.approx(math.hypot(0.2, 0.3))
    assert clearance_to_solid("hemisphere", c, 0.1, 0.1, (1.0, 1.0, 0.6)) == pytest.approx(0.2)
    # vertical cylinder of height 0.2 centred on c: side, top, inside
    assert clearance_to_solid("cylinder", c, 0.1, 0.2, (1.5, 1.0, 0.35)) == pytest.approx(0.4)
    assert clearance_to_solid("cylinder", c, 0.1, 0.2, (1.0, 1.0, 0.0)) == pytest.approx(0.2)
    assert clearance_to_solid("cylinder", c, 0.1, 0.2, (1.05, 1.0, 0.3)) == 0.0
    # a full-depth cylinder ignores z; a path is linear between points and then held
    cyl = ObstacleTrack(Obstacle(shape="cylinder", position_m=(1.0, 1.0, 0.9)), pool_depth_m=1.0)
    assert cyl.height_m == 1.0 and cyl.position(5.0)[2] == 0.5
    mov = ObstacleTrack(Obstacle(path=((0.0, 0.0, 1.5, 0.2), (20.0, 1.5, 1.0, 0.2))), pool_depth_m=1.0)
    assert mov.position(10.0) == pytest.approx([0.75, 1.25, 0.2])
    assert mov.position(99.0) == pytest.approx([1.5, 1.0, 0.2])
    assert mov.velocity(10.0) == pytest.approx([0.075, -0.025, 0.0]) and mov.velocity(30.0) == pytest.approx([0, 0, 0])
    lin = ObstacleTrack(Obstacle(position_m=(1.5, 0.0, 0.2), velocity_mps=(0.0, 0.1, 0.0)), pool_depth_m=1.0)
    assert lin.position(3.0) == pytest.approx([1.5, 0.3, 0.2]) and lin.height_m == 0.25
