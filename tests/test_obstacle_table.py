"""The autopilot's obstacle table, seen on the host link (SUR_TRACK), against the truth: the
camera script on rendered frames, its SUR_OBSTACLE reports over USART1 at 250000 baud, the
firmware's table in W. Native build and AVR image."""

from __future__ import annotations

import csv
import math
import struct
from pathlib import Path

import numpy as np
import pytest

from hil.scenario import load
from hil.sim import belief
from hil.sim.run import run_scenario
from sur import dialect

DATA = Path(__file__).resolve().parent / "data"
TRUTH = {"sphere": (1.5, 0.0, 0.2)}


def _tracks(path):
    mav = dialect.load()
    p = mav.MAVLink(None)
    p.robust_parsing = True
    data, i, out = Path(path).read_bytes(), 0, []
    while i + 8 <= len(data):
        t = struct.unpack(">Q", data[i:i + 8])[0] / 1e6
        i += 8
        n = data[i + 1] + 12 + (13 if data[i + 2] & 1 else 0)
        for m in p.parse_buffer(data[i:i + n]) or []:
            if m.get_type() == "SUR_TRACK":
                out.append((t, m))
        i += n
    return out


@pytest.mark.parametrize("backend", [pytest.param("native", marks=pytest.mark.native),
                                     pytest.param("avr", marks=pytest.mark.avr)])
def test_the_table_matches_the_truth(tmp_path, backend):
    rep = run_scenario(load(DATA / "camera_table.toml", [f'sim.backend="{backend}"']), tmp_path)
    assert rep["tlog_packets"]["camera"] > 50
    tracks = [(t, m) for t, m in _tracks(tmp_path / "host.tlog") if t >= 6.0]  # settled
    assert len(tracks) >= 20
    near = {kind: [] for kind in TRUTH}
    for _, m in tracks:
        for kind, (x, y, z) in TRUTH.items():
            if math.hypot(m.x - x, m.y - y) < 0.5:
                near[kind].append(m)
    for kind, (x, y, z) in TRUTH.items():
        ms = near[kind]
        assert len(ms) >= 5, kind
        rng = math.hypot(x, y)
        speeds = sorted(math.hypot(m.vx, m.vy) for m in ms)
        for m in ms:
            assert math.hypot(m.x - x, m.y - y) <= 0.10 * rng, (kind, m.x, m.y)   # 10 % of range
            assert m.sigma_pos > 0 and m.radius == pytest.approx(0.125, abs=0.02)
        # static: the median speed small, none large (the floating robot bobs in the surface)
        assert speeds[len(speeds) // 2] <= 0.04 and speeds[-1] <= 0.10, (kind, speeds)
        if z is not None:  # depth: biased up by 0.1-0.2 m today (see docs/camera.md, left open)
            zs = sorted(m.z for m in ms)
            assert -0.2 <= zs[len(zs) // 2] - z <= 0.05, zs
    # the same through avoid.png's table panel (hil.sim.belief), from obstacles.csv: after the
    # first report the sphere is in the table at every sample, within 10 % of its range
    with open(tmp_path / "obstacles.csv") as f:
        obstacles = [(r["t_s"], r["id"], r["shape"], r["x_m"], r["y_m"]) for r in csv.DictReader(f)]
    err = belief.errors([belief.entry(t, m) for t, m in _tracks(tmp_path / "host.tlog")], obstacles)[0]
    late = err[err[:, 0] >= 6.0, 1]
    assert len(late) >= 50 and np.all(np.isfinite(late)) and float(late.max()) <= 0.15, late


@pytest.mark.native
def test_camera_silence_is_detected_and_the_table_cleared(tmp_path):
    rep = run_scenario(load(DATA / "camera_table.toml", ["faults.camera_silent_at_s=6.0"]), tmp_path)
    t_text = next(t for t, text in rep["statustext"] if "camera silent" in text)
    assert 6.0 + 2.0 <= t_text <= 6.0 + 2.0 + 0.2  # OBST_SILENT_MS 2000, checked every tick
    late = [t for t, _ in _tracks(tmp_path / "host.tlog") if t > t_text + 0.1]
    assert late == []


def test_a_new_camera_track_of_a_moving_entry_keeps_its_velocity_and_dynamic_flag():
    """The camera re-tracks an obstacle now and then (a new id where the old one was): the
    table takes the entry over. A new track starts from rest with a large sigma_v; its first
    velocities used to be low-passed into the entry, and its flags taken: D1 of Figs. 32-33,
    crossing at 0.1 m/s, turned "static" while the robot passed behind it, and the robot turned
    back ahead of it. The entry keeps the velocity until the new track knows it as well, and
    stays DYNAMIC while its filtered speed says so; the position follows at once."""
    from hil import core_units
    u = core_units.load()
    ffi = u.ffi
    tab = ffi.new("obst_table_t *")
    u.lib.obst_init(tab)
    nav = ffi.new("nav_t *")
    u.lib.nav_init(nav)                      # at the origin, level, heading x, still

    def report(t_ms, tid, y, vy, sv, flags):
        r = ffi.new("mavlink_sur_obstacle_t *", {"time_boot_ms": t_ms, "x": 1.5, "y": y, "z": 0.0, "vx": 0.0,
                                                   "vy": vy, "vz": 0.0, "radius": 0.125, "half_height": 0.125,
                                                   "sigma_pos": 0.01, "sigma_vel": sv, "sigma_radius": 0.005,
                                                   "id": tid, "flags": flags})
        u.lib.obst_ingest(tab, r, nav, t_ms)

    for k in range(20):                      # a mature track: 0.1 m/s across, DYNAMIC
        report(1000 + 50 * k, 5, -0.5 + 0.005 * k, 0.1, 0.02, 1)
    e = [o for o in tab.o if o.used]
    assert len(e) == 1 and e[0].v[1] == pytest.approx(0.1, abs=0.01) and e[0].flags & 1
    for k in range(20, 26):                  # re-tracked: id 9 from rest, sigma_v 0.25
        report(1000 + 50 * k, 9, -0.5 + 0.005 * k, 0.0, 0.25, 0)
    e = [o for o in tab.o if o.used]
    assert len(e) == 1 and e[0].id == 9                          # taken over, not a second entry
    assert e[0].p[1] == pytest.approx(-0.5 + 0.005 * 25, abs=0.01)  # the position follows
    assert e[0].v[1] == pytest.approx(0.1, abs=0.01)              # the velocity is kept
    assert e[0].flags & 1                                         # and so is DYNAMIC
    for k in range(26, 46):                  # the new track matures: its velocity counts again
        report(1000 + 50 * k, 9, -0.5 + 0.005 * k, 0.05, 0.02, 1)
    e = [o for o in tab.o if o.used]
    assert e[0].v[1] == pytest.approx(0.05, abs=0.01)


@pytest.mark.parametrize("vy, sigma_v, dynamic, moves", [
    (0.02, 0.024, False, False),   # S1 of Figs. 32-33: static, its velocity the camera's noise
    (-0.055, 0.03, False, False),  # within 2 sigma: noise (moved on: 0.55 m, past the 0.5 m gate)
    (0.06, 0.02, False, True),     # a slow mover not yet DYNAMIC, over 2 sigma: moves on (held: 0.6 m off)
    (0.10, 0.02, True, True),      # DYNAMIC
])
def test_an_unseen_static_entry_holds_where_it_was_seen_and_a_moving_one_moves_on(vy, sigma_v, dynamic, moves):
    """With the dead reckoning right (nav.h: vz in the drag), a static obstacle's velocity in
    the table is the camera's noise: moved on with it for 10 s unseen, S1's entry of Figs.
    32-33 was 0.21 m from S1 (seed 17 at 21.5 s, `sur-sim why`) and the robot touched it. An
    entry moves on (obst_moves) when DYNAMIC or faster than twice its sigma_v; a new camera
    track 10 s later finds the entry where it is expected, held or moved on."""
    from hil import core_units
    u = core_units.load()
    ffi = u.ffi
    tab = ffi.new("obst_table_t *")
    u.lib.obst_init(tab)
    nav = ffi.new("nav_t *")
    u.lib.nav_init(nav)

    def report(t_ms, tid, y):
        r = ffi.new("mavlink_sur_obstacle_t *", {"time_boot_ms": t_ms, "x": 1.5, "y": y, "z": 0.0, "vx": 0.0,
                                                   "vy": vy, "vz": 0.0, "radius": 0.125, "half_height": 0.125,
                                                   "sigma_pos": 0.01, "sigma_vel": sigma_v, "sigma_radius": 0.005,
                                                   "id": tid, "flags": 1 if dynamic else 0})
        u.lib.obst_ingest(tab, r, nav, t_ms)

    for k in range(30):                        # 1.5 s of a track, its position still
        report(1000 + 50 * k, 3, 0.0)
    e = [i for i in range(4) if tab.o[i].used]
    assert len(e) == 1
    o = tab.o[e[0]]
    assert bool(o.flags & 1) == dynamic and o.v[1] == pytest.approx(vy, abs=0.005)
    assert u.lib.obst_moves(ffi.addressof(tab.o, e[0])) == (1.0 if moves else 0.0)
    # 10 s later the camera has a new track where the entry should be: held, or moved on
    t = 1000 + 50 * 29 + 10000
    report(t, 7, vy * 10.0 if moves else 0.0)
    e = [o for o in tab.o if o.used]
    assert len(e) == 1 and e[0].id == 7, [(o.id, o.p[1]) for o in e]   # the same obstacle


def test_the_belief_panel_matches_entries_to_the_truth():
    """hil.sim.belief (avoid.png's table panel) on hand-made SUR_TRACK entries: an entry is in
    the table while it was told within HEARD_S, moved on with its velocity for its age (at most
    EXTRAP_S, as avoid.c), and an obstacle with no entry within MATCH_M is a gap (NaN)."""
    # entry id 7 told at 0.0 and 0.3 s: at (1, 0) moving +x at 0.1 m/s, reported 0.2 s before
    entries = [(0.0, 7, 1.0, 0.0, 0.1, 0.0, 0.2, 1), (0.3, 7, 1.03, 0.0, 0.1, 0.0, 0.2, 1)]
    # obstacle 0 where the entry predicts it; obstacle 1 2 m away from it
    obstacles = [(t, 0, "sphere", 1.0 + 0.1 * (t + 0.2), 0.0) for t in (0.0, 0.2, 0.5, 0.7, 0.9)]
    obstacles += [(t, 1, "sphere", 3.0, 0.0) for t in (0.0, 0.5)]
    err = belief.errors(entries, obstacles)
    e0 = err[0]
    assert list(e0[:, 0]) == [0.0, 0.2, 0.5, 0.7, 0.9]
    assert np.allclose(e0[:3, 1], 0.0, atol=1e-9)          # predicted along its velocity
    assert abs(e0[3, 1]) < 1e-9                             # 0.4 s after the last telling: still held
    assert np.isnan(e0[4, 1])                               # 0.6 s after: gone
    assert np.all(np.isnan(err[1][:, 1]))                   # nothing within MATCH_M of obstacle 1
    # an old entry stops moving after EXTRAP_S: told at 20 s with age 15 s
    old = [(20.0, 3, 0.0, 0.0, 0.1, 0.0, 15.0, 1)]
    e = belief.errors(old, [(20.0, 0, "sphere", belief.EXTRAP_S * 0.1, 0.0)])[0]
    assert abs(e[0, 1]) < 1e-9
