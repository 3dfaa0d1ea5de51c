"""The firmware's velocity-obstacle core (core/avoid.c) against brute-force geometry and a
numerical simulation of the turn, through cffi on the native build's objects."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil import core_units


@pytest.fixture(scope="module")
def u():
    return core_units.load()


def brute_conflict(px, py, vx, vy, r):
    """The relative ray {v t, t >= 0} comes within r of p (closest approach on the ray)."""
    v2 = vx * vx + vy * vy
    t = max(0.0, (px * vx + py * vy) / v2) if v2 > 0 else 0.0
    return math.hypot(px - vx * t, py - vy * t) < r


def brute_inflated(px, py, vx, vy, r, rv, n=720):
    """Some velocity within rv of v conflicts (the disc sampled on its rim and centre: the
    cone is convex, so the disc meets it iff its rim or centre does when rv > 0)."""
    if brute_conflict(px, py, vx, vy, r):
        return True
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    for k in range(n):
        if brute_conflict(px, py, vx + rv * math.cos(a[k]), vy + rv * math.sin(a[k]), r):
            return True
    return False


def margin_to_boundary(px, py, vx, vy, r):
    """How far the closest approach is from the zone's rim (to skip knife-edge cases)."""
    v2 = vx * vx + vy * vy
    t = max(0.0, (px * vx + py * vy) / v2)
    return abs(math.hypot(px - vx * t, py - vy * t) - r)


def test_conflict_matches_brute_force_geometry(u):
    rng = np.random.default_rng(7)
    agree = checked = 0
    for _ in range(3000):
        px, py = rng.uniform(-3, 3, 2)
        vx, vy = rng.uniform(-0.3, 0.3, 2)
        r = rng.uniform(0.3, 0.8)
        if math.hypot(px, py) <= r or margin_to_boundary(px, py, vx, vy, r) < 1e-4:
            continue
        checked += 1
        agree += bool(u.lib.avoid_conflict(px, py, vx, vy, r, 0.0)) == brute_conflict(px, py, vx, vy, r)
    assert checked > 2500
    assert agree == checked


def test_inflated_conflict_matches_minkowski_sum(u):
    rng = np.random.default_rng(11)
    mismatches = checked = conflicts = 0
    for _ in range(400):
        px, py = rng.uniform(-3, 3, 2)
        vx, vy = rng.uniform(-0.3, 0.3, 2)
        r = rng.uniform(0.3, 0.8)
        rv = rng.uniform(0.0, 0.1)
        if math.hypot(px, py) <= r:
            continue
        fw = bool(u.lib.avoid_conflict(px, py, vx, vy, r, rv))
        bf = brute_inflated(px, py, vx, vy, r, rv)
        if fw != bf:
            # only where the disc grazes the cone: a 0.5 % larger or smaller disc agrees
            lo = brute_inflated(px, py, vx, vy, r, rv * 0.995)
            hi = brute_inflated(px, py, vx, vy, r, rv * 1.005)
            mismatches += not (lo != hi)
        checked += 1
        conflicts += bf
    assert checked > 350
    assert 0.1 * checked < conflicts < 0.9 * checked  # both outcomes well represented
    assert mismatches == 0


def test_time_to_zone_against_stepping(u):
    rng = np.random.default_rng(3)
    for _ in range(300):
        px, py = rng.uniform(1.0, 3.0), rng.uniform(-0.5, 0.5)
        vx, vy = rng.uniform(0.05, 0.3), rng.uniform(-0.05, 0.05)
        r = 0.5
        if not brute_conflict(px, py, vx, vy, r) or margin_to_boundary(px, py, vx, vy, r) < 1e-3:
            continue
        t_fw = u.lib.avoid_time_to_zone(px, py, vx, vy, r)
        t = np.arange(0.0, 60.0, 1e-3)
        d = np.hypot(px - vx * t, py - vy * t)
        t_bf = t[np.argmax(d <= r)]
        assert abs(t_fw - t_bf) < 2e-3 + 1e-4 * t_bf


@pytest.mark.parametrize("side", [-1, 1])
def test_boundary_velocity_lies_on_the_inflated_boundary(u, side):
    rng = np.random.default_rng(5 + side)
    ffi = u.ffi
    vx, vy = ffi.new("float *"), ffi.new("float *")
    found = 0
    for _ in range(500):
        px, py = rng.uniform(0.8, 3.0), rng.uniform(-1.0, 1.0)
        r, rv = rng.uniform(0.3, 0.6), rng.uniform(0.0, 0.08)
        ox, oy = rng.uniform(-0.1, 0.1, 2)
        s = 0.15
        if math.hypot(px, py) <= r or not u.lib.avoid_boundary_velocity(px, py, r, rv, ox, oy, s, side, vx, vy):
            continue
        found += 1
        assert math.hypot(vx[0], vy[0]) == pytest.approx(s, rel=1e-4)
        rx, ry = vx[0] - ox, vy[0] - oy
        assert not u.lib.avoid_conflict(px, py, rx, ry, r, rv)          # just outside the inflated cone
        assert u.lib.avoid_conflict(px, py, rx, ry, r, rv + 0.02)       # ... by the 0.01 m/s aimed for
        cross = px * ry - py * rx                                        # on the side asked for
        assert (cross > 0) == (side > 0)
    assert found > 200


def simulate_turn(dpsi, w0, w_max, a_max, dt=1e-4):
    """Heading under the rate limit and angular acceleration: the first time it has turned dpsi."""
    sgn = 1.0 if dpsi >= 0 else -1.0
    w, th, t = sgn * w0, 0.0, 0.0
    while th < abs(dpsi):
        w = min(w + a_max * dt, w_max) if w < w_max else w
        th += w * dt
        t += dt
        if t > 100:
            return math.inf
    return t


def test_turn_time_against_numerical_turn(u):
    rng = np.random.default_rng(9)
    for _ in range(60):
        dpsi = rng.uniform(-2.5, 2.5)
        w0 = rng.uniform(-0.4, 0.4)
        w_max, a_max = rng.uniform(0.3, 0.8), rng.uniform(0.5, 3.0)
        assert u.lib.avoid_turn_time(dpsi, w0, w_max, a_max) == pytest.approx(
            simulate_turn(dpsi, w0, w_max, a_max), abs=2e-3)


def cfg(u, mode=1, k=1.5):
    c = u.ffi.new("avoid_cfg_t *")
    c.mode, c.k_timing, c.k_sigma, c.margin_m = mode, k, 2.0, 0.10
    c.w_max, c.a_max, c.hold_s, c.speed_mps = 0.5, 1.0, 1.0, 0.15
    c.x_min, c.x_max, c.y_min, c.y_max, c.z_min, c.z_max = -5, 5, -5, 5, 0.0, 0.6
    return c


def put_obstacle(tab, i, x, y, z, vx, vy, r=0.125, hh=0.125, sv=0.0, t_ms=0, oid=0, flags=None, n=255):
    """flags: SUR_OBSTACLE_FLAGS (1 = DYNAMIC); by default DYNAMIC when it moves. n: the
    track's reports (by default a mature track)."""
    o = tab.o[i]
    o.p = [x, y, z]
    o.v = [vx, vy, 0.0]
    o.radius_m, o.half_height_m, o.sigma_pos_m, o.sigma_vel_mps = r, hh, 0.0, sv
    o.t_ms, o.id, o.used, o.n = t_ms, oid, True, n
    o.flags = (1 if math.hypot(vx, vy) > 0.0 else 0) if flags is None else flags


def test_tangent_times_against_a_simulated_turn(u):
    """t_L / t_R (the heading-turn closed form at the present geometry) against a simulated
    robot that turns with the same limits while it and the obstacle move: the time at which
    its relative velocity really leaves the cone."""
    ffi = u.ffi
    rng = np.random.default_rng(21)
    errs = []
    for _ in range(40):
        tab = ffi.new("obst_table_t *")
        u.lib.obst_init(tab)
        ox, oy = rng.uniform(1.8, 2.6), rng.uniform(-0.15, 0.15)
        ovx, ovy = rng.uniform(-0.05, 0.02), rng.uniform(-0.05, 0.05)  # zone within the 20 s horizon
        put_obstacle(tab, 0, ox, oy, 0.2, ovx, ovy)
        a = ffi.new("avoid_t *")
        u.lib.avoid_init(a)
        c = cfg(u, mode=2)
        r = ffi.new("avoid_robot_t *", {"x": 0, "y": 0, "z": 0.2, "yaw": 0, "yaw_rate": 0,
                                         "des_x": 1, "des_y": 0, "des_yaw": 0, "des_speed": 0.15})
        zr = 0.27 + 0.125 + 0.10
        if not brute_conflict(ox, oy, 0.15 - ovx, -ovy, zr):
            continue
        u.lib.avoid_update(a, c, tab, r, 3.0, 0.0, 0.2, 0.2, 0, 0.08)
        assert a.active and math.isfinite(a.t_left) and math.isfinite(a.t_right)
        for side, t_fw in ((-1, a.t_left), (1, a.t_right)):
            x = y = psi = w = t = 0.0
            px, py = ox, oy
            dt = 1e-3
            while t < 10:
                vx, vy = 0.15 * math.cos(psi), 0.15 * math.sin(psi)
                if not u.lib.avoid_conflict(px - x, py - y, vx - ovx, vy - ovy, zr, 0.0):
                    break
                w = min(w + c.a_max * dt, c.w_max)
                psi += side * w * dt
                x, y, px, py = x + vx * dt, y + vy * dt, px + ovx * dt, py + ovy * dt
                t += dt
            errs.append(t_fw - t)
    errs = np.array(errs)
    assert len(errs) > 40
    # the closed form aims 0.01 m/s beyond the inflated boundary and ignores the motion during
    # the turn (which opens the cone): it is conservative by a fraction of a second
    assert np.all(errs > -0.05)
    assert np.all(errs < 0.6)
    assert np.median(errs) < 0.3


def test_side_hysteresis_under_noisy_obstacle_velocity(u):
    """A static obstacle dead ahead, its velocity reported with 0.03 m/s noise per axis: the
    manoeuvre's side never flips, though the better side of each single update does."""
    ffi = u.ffi
    rng = np.random.default_rng(4)
    c = cfg(u, mode=2)
    a = ffi.new("avoid_t *")
    u.lib.avoid_init(a)
    x = y = psi = 0.0
    sides, fresh_sides = [], []
    for k in range(40):
        tab = ffi.new("obst_table_t *")
        u.lib.obst_init(tab)
        nvx, nvy = rng.normal(0, 0.03, 2)
        put_obstacle(tab, 0, 1.6, 0.0, 0.2, nvx, nvy, sv=0.03, t_ms=k * 80)
        d = math.hypot(3.0 - x, 0.0 - y)
        r = ffi.new("avoid_robot_t *", {"x": x, "y": y, "z": 0.2, "yaw": psi, "yaw_rate": 0,
                                         "des_x": (3.0 - x) / d, "des_y": -y / d,
                                         "des_yaw": math.atan2(-y, 3.0 - x), "des_speed": 0.15})
        u.lib.avoid_update(a, c, tab, r, 3.0, 0.0, 0.2, 0.2, k * 80, 0.08)
        f = ffi.new("avoid_t *")
        u.lib.avoid_init(f)
        u.lib.avoid_update(f, c, tab, r, 3.0, 0.0, 0.2, 0.2, k * 80, 0.08)
        if a.active:
            sides.append(a.side)
            fresh_sides.append(f.side)
            psi += max(-0.04, min(0.04, a.yaw_cmd - psi))  # the robot turns at 0.5 rad/s
        x, y = x + 0.15 * 0.08 * math.cos(psi), y + 0.15 * 0.08 * math.sin(psi)
    assert len(sides) > 10
    assert len(set(sides)) == 1                     # the manoeuvre keeps its side
    assert len(set(fresh_sides)) == 2               # the noise alone would have flipped it


def test_a_side_taken_on_a_young_track_is_revised_once_behind_a_crossing_obstacle(u):
    """Crossing at 90 degrees at 0.05 m/s (sigma_v 0.02): the side was taken on a track of
    3-11 reports whose velocity said still (0.00-0.02 m/s across), nearer the course: ahead of
    the obstacle. The robot lost it from view, its entry was held where it was seen (0.03 m/s
    is within twice sigma_v) and the robot met it on the way back (20 of the 22 collisions of
    2,700 trials at 0.05 m/s). A side taken on a track of fewer than AVOID_SIDE_N reports is
    revised once, while the track has AVOID_MATURE_N to AVOID_SIDE_N reports: behind the
    obstacle when it crosses the course faster than AVOID_CROSS_SIDE_MPS (0.015 m/s) and both
    sides are free, in a manoeuvre that is not an emergency, on the track the side was taken
    against; when it changes the side (a revision that agrees is not spent), and not a side
    taken behind an obstacle crossing faster than the cone's velocity inflation."""
    ffi = u.ffi
    c = cfg(u, mode=2)
    r = ffi.new("avoid_robot_t *", {"x": 0, "y": 0, "z": 0.2, "des_x": 1.0, "des_y": 0.0, "des_yaw": 0.0,
                                     "des_speed": 0.15})

    def updates(reports, at=(1.5, -0.3), y_min=-5.0, wall_first=None):
        """(n, vy) or (n, vy, camera id) per update, the obstacle at `at` (by default 1.5 m
        ahead and 0.3 m to the left of the course; +y is right, avoid.h), flagged static:
        (active, state, side) after each update. y_min: the work volume's edge on the left,
        wall_first: in the first update only."""
        a = ffi.new("avoid_t *")
        u.lib.avoid_init(a)
        got = []
        for k, (n, vy, *oid) in enumerate(reports):
            c.y_min = wall_first if wall_first is not None and k == 0 else y_min
            tab = ffi.new("obst_table_t *")
            u.lib.obst_init(tab)
            put_obstacle(tab, 0, at[0], at[1], 0.2, 0.0, vy, sv=0.02, t_ms=k * 80, n=n, flags=0,
                         oid=oid[0] if oid else 0)
            u.lib.avoid_update(a, c, tab, r, 3.0, 0.0, 0.2, 0.2, k * 80, 0.08)
            got.append((a.active, a.state, a.side))
        return got

    def swim(reports, **kw):
        """The sides of a manoeuvre (state avoid) on those reports."""
        got = updates(reports, **kw)
        assert all(act and st == 2 for act, st, _ in got)
        return [sd for _, _, sd in got]

    # still at first (5 reports): the side nearer the course, right of it (+1, towards +yaw),
    # where the obstacle goes
    young = [(5, 0.0), (8, 0.005)]
    assert swim(young) == [1, 1]
    # the track matures, 0.025 m/s across to the right: behind it (left, -1), at the first
    # update that says so, and kept after, whatever the velocity does
    later = [(11, 0.025), (14, 0.025), (17, -0.03), (20, -0.03), (23, -0.03), (26, 0.0), (29, 0.04), (45, -0.04)]
    assert swim(young + later) == [1, 1, -1, -1, -1, -1, -1, -1, -1, -1]
    # the revision is spent on a change only: a track that first says the side taken is
    # behind it (0.025 m/s to the left, under AVOID_CROSS_MPS), then the other way, is revised
    # at the first update that says so (cross90_right at sigma_v 0.05, seeds 30 and 184)
    agree = [(11, -0.025), (14, -0.02), (17, 0.025), (20, -0.03), (23, 0.0)]
    assert swim(young + agree) == [1, 1, 1, 1, -1, -1, -1]
    # a side taken behind an obstacle crossing faster than the cone's inflation (0.06 m/s,
    # r_v = 2 x 0.02) is known, not a guess: kept when noise says the other way
    # (cross90_left at sigma_v 0.05, seed 226: taken at 0.21 m/s across, turned ahead of it)
    assert swim([(10, 0.06), (12, -0.03), (15, -0.03), (18, -0.03)]) == [-1] * 4
    # ... but a side taken ahead of it (behind it blocked then: the work volume's edge 0.2 m
    # to the left) is still a guess, revised behind it when both sides are free
    assert swim([(10, 0.06), (12, 0.06), (15, 0.06)], wall_first=-0.2) == [1, -1, -1]
    # slower across than AVOID_CROSS_SIDE_MPS while the track has 10-39 reports: kept
    slow = [(n, 0.01) for n in range(10, 40, 3)] + [(45, 0.04), (50, 0.04)]
    assert set(swim(young + slow)) == {1}
    # a side taken on a track of AVOID_SIDE_N reports or more is the usual hysteresis's: kept
    assert set(swim([(40, 0.0), (43, 0.025), (46, 0.04), (49, 0.04)])) == {1}
    # only on the track the side was taken against: the camera re-tracked the obstacle (a
    # new id, a young track) and the new track's velocity noise said crossing (S1 of Figs.
    # 32-33, seeds 51 and 52; head-on at sigma_v 0.05, seeds 8 and 282): kept
    assert set(swim(young + [(n, vy, 9) for n, vy in later])) == {1}
    # only with both sides free: a wall on the left, behind the obstacle (the work volume's
    # edge 0.2 m away)
    assert set(swim(young + later[:3], y_min=-0.2)) == {1}
    # not in an emergency (no time for second thoughts): the obstacle 0.45 m ahead
    assert [(st, sd) for _, st, sd in updates(young + later[:3], at=(0.45, -0.15))] == [(3, 1)] * 5


def test_in_an_emergency_a_moving_obstacle_is_escaped_on_the_side_taken(u):
    """turning at 0.15 m/s: the obstacle turned at the robot at the robot's own speed, 1.1 m
    away. The robot took a side in an emergency and turned to it; that side's boundary then
    went out of reach (an obstacle as fast as the robot), the other was free, and after
    AVOID_FLIP_N updates the hysteresis turned the robot back, through the obstacle's path,
    where it was caught (11 of 16 collisions read). In an emergency with a moving (DYNAMIC)
    obstacle the side taken against it is kept; elsewhere the hysteresis is as before."""
    ffi = u.ffi

    def sides(x0, flags, n=8, first=None):
        """Head-on at the robot's speed from x0 (0.05 m off the course): the side of the first
        update, then a wall on that side (the work volume's edge 0.05 m away: that side
        blocked, the other free): (state, side) after each update. first: (id, flags) of the
        obstacle in the first update when it is another one than the rest's (id 0)."""
        c = cfg(u, mode=2)
        a = ffi.new("avoid_t *")
        u.lib.avoid_init(a)
        r = ffi.new("avoid_robot_t *", {"x": 0, "y": 0, "z": 0.2, "des_x": 1.0, "des_y": 0.0, "des_yaw": 0.0,
                                         "des_speed": 0.15})
        got = []
        for k in range(n):
            tab = ffi.new("obst_table_t *")
            u.lib.obst_init(tab)
            oid, fl = first if first and k == 0 else (0, flags)
            put_obstacle(tab, 0, x0, 0.05, 0.2, -0.15, 0.0, sv=0.02, t_ms=k * 80, oid=oid, flags=fl)
            u.lib.avoid_update(a, c, tab, r, 3.0, 0.0, 0.2, 0.2, k * 80, 0.08)
            got.append((a.state, a.side))
            if k == 0:
                assert a.w.s_t[0] >= 20.0 and a.w.s_t[1] >= 20.0   # both sides free at first
                c.y_min, c.y_max = (-0.05, 5.0) if a.side < 0 else (-5.0, 0.05)
        return got

    # 1.0 m away, 1.7 s to the zone, a turn of 3.0 s: an emergency; the side taken first is
    # left (-1), away from the obstacle's 0.05 m offset
    assert sides(1.0, flags=1) == [(3, -1)] * 8                       # moving: kept
    assert sides(1.0, flags=0) == [(3, -1)] * 3 + [(3, 1)] * 5         # flagged static: flipped
    # 2.5 m away, not an emergency: the moving one's side flips after AVOID_FLIP_N updates
    assert sides(2.5, flags=1) == [(2, -1)] * 3 + [(2, 1)] * 5
    # the side was taken against another obstacle (a static one, id 7; Figs. 32-33: S1, then
    # D3 in an emergency): the usual hysteresis
    assert sides(1.0, flags=1, first=(7, 0)) == [(3, -1)] * 3 + [(3, 1)] * 5


def test_occupied_target_is_skipped_after_confirmation(u):
    ffi = u.ffi
    c = cfg(u)
    a = ffi.new("avoid_t *")
    u.lib.avoid_init(a)
    tab = ffi.new("obst_table_t *")
    u.lib.obst_init(tab)
    put_obstacle(tab, 0, 2.0, 1.0, 0.2, 0.0, 0.0, oid=3)
    far = ffi.new("avoid_robot_t *", {"x": 0, "y": 0, "z": 0.2, "des_x": 0.894, "des_y": 0.447,
                                       "des_yaw": math.atan2(1, 2), "des_speed": 0.15})
    # seen from 2.3 m away it is not confirmed (the camera ranges it roughly from there)
    assert not any(u.lib.avoid_update(a, c, tab, far, 2.05, 1.0, 0.2, 0.2, k * 80, 0.08) for k in range(20))
    u.lib.avoid_init(a)
    r = ffi.new("avoid_robot_t *", {"x": 1.2, "y": 0.55, "z": 0.2, "des_x": 0.884, "des_y": 0.468,
                                     "des_yaw": math.atan2(0.45, 0.85), "des_speed": 0.15})
    skips = [bool(u.lib.avoid_update(a, c, tab, r, 2.05, 1.0, 0.2, 0.2, k * 80, 0.08)) for k in range(20)]
    assert skips.index(True) == 12                  # confirmed after AVOID_SKIP_S = 1 s (13 x 0.08 s)
    assert a.occ_id == 3
    u.lib.avoid_init(a)                             # a moving obstacle on the target: no skip
    put_obstacle(tab, 0, 2.0, 1.0, 0.2, 0.1, 0.0, oid=3)
    assert not any(u.lib.avoid_update(a, c, tab, r, 2.05, 1.0, 0.2, 0.2, k * 80, 0.08) for k in range(20))
    # a static one (the table's DYNAMIC flag clear) whose young track's velocity is noisy,
    # 0.06 m/s (the Figs. 32-33 cylinder's): skipped all the same
    u.lib.avoid_init(a)
    put_obstacle(tab, 0, 2.0, 1.0, 0.2, 0.05, -0.035, oid=3, flags=0)
    skips = [bool(u.lib.avoid_update(a, c, tab, r, 2.05, 1.0, 0.2, 0.2, k * 80, 0.08)) for k in range(20)]
    assert skips.index(True) == 12
    # a static one 0.60 m from the target (R_B + R_O = 0.395 m), seen 10 s ago, its filtered
    # velocity 0.021 m/s of camera noise towards the target: it is where it was seen, and the
    # target is free (moved on for 10 s it stood 0.39 m from it: the demo skipped two targets)
    u.lib.avoid_init(a)
    put_obstacle(tab, 0, 2.05 - 0.60, 1.0, 0.2, 0.021, 0.0, oid=3, flags=0, t_ms=0)
    assert not any(u.lib.avoid_update(a, c, tab, r, 2.05, 1.0, 0.2, 0.2, 10000 + k * 80, 0.08) for k in range(20))


def test_modes_and_depth_relevance(u):
    ffi = u.ffi
    tab = ffi.new("obst_table_t *")
    u.lib.obst_init(tab)
    put_obstacle(tab, 0, 2.0, 0.0, 0.2, 0.0, 0.0)
    r = ffi.new("avoid_robot_t *", {"x": 0, "y": 0, "z": 0.2, "des_x": 1, "des_y": 0, "des_yaw": 0, "des_speed": 0.15})
    states = {}
    for mode in (0, 1, 2):
        a = ffi.new("avoid_t *")
        u.lib.avoid_init(a)
        u.lib.avoid_update(a, cfg(u, mode=mode), tab, r, 3.0, 0.0, 0.2, 0.2, 0, 0.08)
        states[mode] = (a.state, a.active, a.t_zone)
    assert states[0][:2] == (0, False)              # none: ignored
    assert states[1][:2] == (1, False)              # timing: 10 s to the zone is only watched
    assert states[2][:2] == (2, True)               # immediate: avoiding at once
    assert states[1][2] == pytest.approx((2.0 - 0.495) / 0.15, rel=1e-4)
    # an obstacle 0.6 m below the robot is not in the way (0.27 + 0.125 + 0.10 < 0.6)
    put_obstacle(tab, 0, 2.0, 0.0, 0.8, 0.0, 0.0)
    a = ffi.new("avoid_t *")
    u.lib.avoid_init(a)
    u.lib.avoid_update(a, cfg(u, mode=2), tab, r, 3.0, 0.0, 0.2, 0.2, 0, 0.08)
    assert (a.state, a.active) == (0, False)


def test_an_old_entry_swells_at_most_by_the_cap_and_one_outside_the_pool_is_no_obstacle(u):
    """The Figs. 32-33 run's failure: a track born while the view swept (sigma_v 0.14 m/s)
    kept 15 s out of view; its zone grew by sigma_v x age to 2.1 m and swallowed the robot
    2.3 m away (an emergency steering into a wall and the static S1). A moving obstacle's
    growth is capped at AVOID_INFL_MAX_M = 0.40 m; a static one (DYNAMIC clear) does not
    grow while unseen; and a report 0.57 m (AVOID_OUT_M) or more
    outside the work volume is no obstacle of the pool."""
    ffi = u.ffi
    c = cfg(u, mode=2)
    c.x_min, c.x_max, c.y_min, c.y_max = -0.23, 2.83, -0.23, 1.83
    r = ffi.new("avoid_robot_t *", {"x": 0.3, "y": 1.5, "z": 0.3, "des_x": 1, "des_y": 0, "des_yaw": 0,
                                     "des_speed": 0.15})
    tab = ffi.new("obst_table_t *")
    u.lib.obst_init(tab)
    zone = 0.10 + 0.27 + 0.125                        # margin + R_B + R_O
    for flags, vx, grown in ((1, 0.0, 0.40), (0, 0.0, 0.10)):
        put_obstacle(tab, 0, 2.6, 1.5, 0.3, vx, 0.0, sv=0.14, t_ms=0, flags=flags)  # 2.3 m ahead, 15 s old
        tab.o[0].sigma_pos_m = 0.1
        a = ffi.new("avoid_t *")
        u.lib.avoid_init(a)
        u.lib.avoid_update(a, c, tab, r, 2.5, 1.5, 0.3, 0.3, 15000, 0.08)
        assert a.state == 2 and a.active, flags       # avoiding (immediate mode), not an emergency
        assert a.t_zone == pytest.approx((2.3 - zone - grown) / (0.15 - vx), rel=1e-3), flags
    # the same entry 0.6 m beyond the x_max side of the work volume: ignored
    put_obstacle(tab, 0, 2.83 + 0.60, 1.5, 0.3, 0.0, 0.0, t_ms=15000, flags=0)
    u.lib.avoid_init(a)
    u.lib.avoid_update(a, c, tab, r, 2.5, 1.5, 0.3, 0.3, 15000, 0.08)
    assert (a.state, a.active, a.t_zone) == (0, False, math.inf)
    put_obstacle(tab, 0, 2.83 + 0.50, 1.5, 0.3, 0.0, 0.0, t_ms=15000, flags=0)  # 0.5 m: in the pool
    u.lib.avoid_init(a)
    # (a target at the volume's edge: the zone, 2.84 m on, is met before the robot is there)
    u.lib.avoid_update(a, c, tab, r, 2.83, 1.5, 0.3, 0.3, 15000, 0.08)
    assert a.active and a.t_zone < 20.0


def test_a_depth_change_is_taken_when_it_leaves_the_shorter_turns_time_to_spare(u):
    """Head-on, 0.20 m deeper (the encounter campaign's head_on_deep): going over the obstacle
    (R_B + half-height + margin = 0.495 m above it, z 0.005) takes 2.95 s at AVOID_V_DIVE
    from z 0.30, longer than either turn (1.05-1.8 s). It was taken only when quicker than
    the shorter turn, so the timing, which acts later, when the robot has dived to its
    cruise depth, turned where immediate, still near the surface, went over (73 against 115
    of 300 runs at the straight path's length, 0.10 m more path on average). Now it is
    taken when it is done before the zone with the shorter turn's time to spare: should it
    fail, the turn is left."""
    got = {}
    for x in (1.5, 1.8, 2.5):                       # t_zone 4.02, 5.22, 8.02 s
        tab = u.ffi.new("obst_table_t *")
        u.lib.obst_init(tab)
        put_obstacle(tab, 0, x, 0.0, 0.5, -0.10, 0.0)
        a = _decide(u, tab, z=0.3)
        tmin = min(a.t_left, a.t_right)
        assert 1.0 < tmin < 2.95, x
        got[x] = (a.state, round(a.depth_cmd, 3), a.t_zone > 2.95 + tmin)
    assert got[1.5] == (2, 0.3, False)              # no time to spare: the turn
    assert got[1.8] == got[2.5] == (4, 0.005, True)  # over it
    # a static obstacle is not dived over (the camera sees only part of what stands)
    put_obstacle(tab, 0, 2.5, 0.0, 0.5, 0.0, 0.0)
    assert _decide(u, tab, z=0.3).state == 2
    # no turn reachable (a large obstacle at 0.3 m/s, 1.6 m ahead: the cone holds every heading
    # at the cruise speed): none to spare, the depth change only has to be done before the
    # zone, 1.62 s away: from z 0.10 (0.95 s) it is, from z 0.30 (2.95 s) not
    for z, state in ((0.1, 4), (0.3, 2)):
        put_obstacle(tab, 0, 1.6, 0.0, 0.5, -0.30, 0.0, r=0.5)
        a = _decide(u, tab, z=z)
        assert (a.t_left, a.t_right) == (math.inf, math.inf)
        assert a.t_zone == pytest.approx((1.6 - 0.87) / 0.45, rel=1e-4)
        assert a.state == state, z


def _decide(u, tab, mode=2, k=1.5, des=(1.0, 0.0), z=0.2):
    a = u.ffi.new("avoid_t *")
    u.lib.avoid_init(a)
    r = u.ffi.new("avoid_robot_t *", {"x": 0, "y": 0, "z": z, "des_x": des[0], "des_y": des[1],
                                       "des_yaw": math.atan2(des[1], des[0]), "des_speed": 0.15})
    u.lib.avoid_update(a, cfg(u, mode=mode, k=k), tab, r, 3.0, 0.0, z, z, 0, 0.08)
    return a


def test_a_young_track_starts_no_manoeuvre_but_an_emergency(u):
    """The crossing-at-90 collisions: a manoeuvre decided on a track of 3-6 reports took the
    camera's first velocity guess (-0.06, 0.02 m/s for a true 0, 0.10), passed ahead of the
    obstacle, lost it from view and rejoined the track across its path. A moving track (over
    AVOID_STILL_MPS, 0.03 m/s) of fewer than AVOID_MATURE_N = 10 reports (0.5 s at 20 Hz) is only
    watched, by both methods; an emergency is acted on at once."""
    ffi = u.ffi
    tab = ffi.new("obst_table_t *")
    u.lib.obst_init(tab)
    for mode in (1, 2):                             # timing (k large: it would act now), immediate
        got = {}
        for n in (1, 9, 10):
            put_obstacle(tab, 0, 1.5, 0.0, 0.2, -0.05, 0.0, n=n)
            a = _decide(u, tab, mode=mode, k=10.0)
            got[n] = (a.state, a.active)
        assert got[1] == got[9] == (1, False)       # watched
        assert got[10] == (2, True)                 # avoided
    put_obstacle(tab, 0, 0.75, 0.0, 0.2, -0.05, 0.0, n=1)   # 0.355 m to the zone, 2 s
    a = _decide(u, tab, mode=1, k=1.5)
    assert (a.state, a.active) == (3, True)         # emergency: at once, young or not
    # a still young track (the rendered camera re-tracks a static sphere often: Fig. 30
    # collided when each new track was waited on) is acted on at once
    put_obstacle(tab, 0, 1.5, 0.0, 0.2, 0.02, 0.0, n=1)
    a = _decide(u, tab, mode=2)
    assert (a.state, a.active) == (2, True)


@pytest.mark.parametrize("vy", [0.10, -0.10, 0.05])
def test_a_crossing_obstacle_is_passed_behind(u, vy):
    """Both sides free: an obstacle crossing the course (faster than AVOID_CROSS_MPS = 0.03 m/s
    across it) is passed on the side it comes from, behind it, where it stays in view; one on
    the course (head-on) on the side nearer the desired heading."""
    ffi = u.ffi
    tab = ffi.new("obst_table_t *")
    u.lib.obst_init(tab)
    y0 = -0.85 if vy > 0 else 0.85                  # it comes from -y moving +y, or the mirror
    put_obstacle(tab, 0, 1.25, y0, 0.2, 0.0, vy)
    a = _decide(u, tab)
    assert a.active and a.state == 2
    assert a.side == (-1 if vy > 0 else 1)          # towards where it comes from
    assert (a.yaw_cmd < 0) == (vy > 0)
    # the nearer side alone would have passed ahead of it: that boundary turns less
    t_behind, t_ahead = (a.t_left, a.t_right) if vy > 0 else (a.t_right, a.t_left)
    assert t_ahead < t_behind
    # head-on, 0.1 m off the course, crossing at 0.02 m/s: the nearer side (away from it)
    put_obstacle(tab, 0, 1.3, 0.1, 0.2, -0.1, 0.02)
    a = _decide(u, tab)
    assert a.active and a.side == -1 and a.yaw_cmd < 0


def test_a_velocity_sigma_beyond_the_speed_still_leaves_a_boundary_to_turn_to(u):
    """A young track's sigma_v reaches 0.12 m/s: inflated by k_sigma sigma_v = 0.24 m/s, the
    cone held every velocity at the cruise speed of 0.15 m/s, fleeing too, and the robot fled
    (its heading straight away from the obstacle) into the work volume's corners. The inflation
    is capped at AVOID_RV_FRAC = 0.5 of the cruise speed: the robot turns to a boundary of the
    capped cone, the same one as at a sigma at the cap."""
    ffi = u.ffi
    tab = ffi.new("obst_table_t *")
    u.lib.obst_init(tab)
    got = {}
    for sv in (0.0375, 0.12):                       # k_sigma sv: at the cap, and far beyond it
        put_obstacle(tab, 0, 1.2, 0.05, 0.2, 0.0, 0.0, sv=sv)
        a = _decide(u, tab)
        assert a.active and a.state in (2, 3)
        assert math.isfinite(a.t_left) and math.isfinite(a.t_right)  # both boundaries exist
        assert abs(a.yaw_cmd) < math.radians(70)    # a turn off the course, not away (180 deg)
        got[sv] = a.yaw_cmd
    assert got[0.12] == pytest.approx(got[0.0375], abs=1e-6)


def test_a_crossing_obstacle_whose_behind_side_is_blocked_is_given_way_to(u):
    """D1 of Figs. 32-33: it crosses the course from the side the robot cannot pass behind (a
    second obstacle stands there), and passing ahead of it runs the robot along its path. The
    robot gives way: it holds still (SUR_AVOID_STATE_GIVE_WAY, 5; the surge set to 0 in ctl.c)
    facing it, as long as stopping is out of its nominal cone. Where it would run over the
    stopped robot it does not; with the behind side free it is passed behind as before. A
    conflict further off than AVOID_FREE_S (10 s) does not block a side."""
    ffi = u.ffi
    tab = ffi.new("obst_table_t *")

    def decide(obstacles):
        u.lib.obst_init(tab)
        for i, o in enumerate(obstacles):
            put_obstacle(tab, i, *o, oid=i + 1)
        return _decide(u, tab, mode=1, k=10.0)      # timing, k large: it acts now

    d1 = (1.0, 0.55, 0.2, 0.0, -0.1)                # crossing from +y: behind it is +y
    a = decide([d1])
    assert a.active and a.state == 2 and a.side == 1 and a.yaw_cmd > 0   # behind, as before
    for s1 in ((0.75, 1.0), (0.6, 0.9), (0.9, 1.1)):  # a static one near on the behind side
        a = decide([d1, (*s1, 0.2, 0.0, 0.0)])
        assert a.active and a.state == 5 and a.side == 0, s1
        assert a.yaw_cmd == pytest.approx(math.atan2(0.55, 1.0), abs=5e-3)  # facing D1 (f_atan2)
    # the static one 2.6 m off along the way behind: its zone is 14 s away on it, past
    # AVOID_FREE_S (10 s) though within the 20 s horizon: behind is free
    a = decide([d1, (2.6 * math.cos(0.62), 2.6 * math.sin(0.62), 0.2, 0.0, 0.0)])
    assert a.state == 2 and a.side == 1
    # blocked, but the crossing one's path runs over the stopped robot: no giving way
    a = decide([(0.5, 0.6, 0.2, 0.0, -0.1), (0.75, 1.0, 0.2, 0.0, 0.0)])
    assert a.active and a.state in (2, 3)


def test_a_tangent_whose_passage_is_beyond_the_wall_is_not_free(u):
    """Figs. 32-33, S1 and S2 beside the y_max wall: the tangent nearer the course passed the
    obstacle between it and the wall, where the zone reaches beyond the work volume; the
    robot went into the gap and touched. The passage (the closest approach, on the zone's
    boundary) must lie in the volume: the other side is taken."""
    ffi = u.ffi
    c = cfg(u, mode=2)
    c.y_max = 1.83
    tab = ffi.new("obst_table_t *")
    u.lib.obst_init(tab)
    put_obstacle(tab, 0, 1.2, 1.40, 0.3, 0.0, 0.0, flags=0)      # static, 0.10 m south of the course
    r = ffi.new("avoid_robot_t *", {"x": 0.0, "y": 1.5, "z": 0.3, "des_x": 1, "des_y": 0, "des_yaw": 0,
                                     "des_speed": 0.15})
    a = ffi.new("avoid_t *")
    u.lib.avoid_init(a)
    u.lib.avoid_update(a, c, tab, r, 2.5, 1.5, 0.3, 0.3, 0, 0.08)
    assert a.state == 2 and a.active
    assert a.yaw_cmd < -0.2                                         # south, away from the wall
    # with the wall far away the nearer tangent, north, is taken
    c.y_max = 5.0
    u.lib.avoid_init(a)
    u.lib.avoid_update(a, c, tab, r, 2.5, 1.5, 0.3, 0.3, 0, 0.08)
    assert a.state == 2 and a.yaw_cmd > 0.2


def test_a_zone_beyond_the_target_is_no_conflict_of_the_leg(u):
    """A conflict that would begin after the robot reached its target (time at the desired
    speed, plus AVOID_GOAL_SLACK_S = 2 s) is not one: a static obstacle on the course 1 m
    beyond the target starts nothing, the same obstacle before the target does."""
    ffi = u.ffi
    c = cfg(u, mode=2)
    r = ffi.new("avoid_robot_t *", {"x": 0, "y": 0, "z": 0.3, "des_x": 1, "des_y": 0, "des_yaw": 0, "des_speed": 0.15})
    tab = ffi.new("obst_table_t *")
    for ox, conflict in ((2.0 + 1.0 + 0.495, False), (1.5, True)):   # the zone's edge 1 m beyond / before
        u.lib.obst_init(tab)
        put_obstacle(tab, 0, ox, 0.0, 0.3, 0.0, 0.0, flags=0)
        a = ffi.new("avoid_t *")
        u.lib.avoid_init(a)
        u.lib.avoid_update(a, c, tab, r, 2.0, 0.0, 0.3, 0.3, 1000, 0.08)
        assert bool(a.active) == conflict, ox
        assert (a.t_zone < 20.0) == conflict


def test_a_zone_beyond_the_target_leaves_the_side_towards_it_free(u):
    """Figs. 32-33, main with the jets' model, seed 8 at 50 s (`sur-sim why`): the robot south
    of S1 on its way to target G (1.25, 1.5) 0.5 m off, S1 in conflict; the side left of S1,
    towards G, met S2's entry 1.3 m on, beyond G, and was 'blocked', so the robot turned
    147 degrees away, and came back, for 150 s. With the target's horizon the left side is
    free and taken; with the target beyond S2 it is blocked again and the robot turns away."""
    ffi = u.ffi
    c = cfg(u, mode=2)
    c.x_min, c.x_max, c.y_min, c.y_max = -0.23, 2.83, -0.23, 1.83
    des = math.radians(56.0)
    r = ffi.new("avoid_robot_t *", {"x": 0.97, "y": 1.09, "z": 0.31, "yaw": math.radians(173.0),
                                     "des_x": math.cos(des), "des_y": math.sin(des), "des_yaw": des,
                                     "des_speed": 0.15})
    tab = ffi.new("obst_table_t *")
    u.lib.obst_init(tab)
    put_obstacle(tab, 0, 0.65, 1.61, 0.3, 0.0, 0.0, sv=0.03, t_ms=48900, oid=40, flags=0)    # S1's entry
    put_obstacle(tab, 1, 2.48, 1.86, 0.3, 0.0, 0.0, r=0.10, hh=0.5, sv=0.037, t_ms=43600, oid=39, flags=0)  # S2's
    for target, toward in (((1.25, 1.5), True), ((2.6, 2.4), False)):
        a = ffi.new("avoid_t *")
        u.lib.avoid_init(a)
        u.lib.avoid_update(a, c, tab, r, target[0], target[1], 0.3, 0.3, 50000, 0.08)
        assert a.active and a.obst_id == 40
        off = abs(math.degrees(math.remainder(a.yaw_cmd - des, 2 * math.pi)))
        assert (off < 45.0) == toward, (target, math.degrees(a.yaw_cmd))
