"""Mission upload and download the way a person does it: a pty to the simulated robot,
paced to the wall clock, and `sur upload` / `sur download` (or a plain pymavlink client,
the way MAVProxy talks) on the other end. Both the native build and the real AVR image."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from hil.simgcs import pool_points
from sur import wpl

SUR = [sys.executable, "-m", "sur"]


def pool_items(n: int, seed: int) -> list[wpl.MissionItem]:
    return wpl.waypoints(pool_points(n, seed))


def run_sur(*args, timeout=60):
    return subprocess.run([*SUR, *args], capture_output=True, text=True, timeout=timeout)


def test_sur_upload_download_100_items_identical(live_robot, tmp_path):
    robot, port = live_robot
    items = pool_items(100, seed=21)
    up = tmp_path / "up.waypoints"
    wpl.write(up, items)
    r = run_sur("upload", str(up), "--port", port)
    assert r.returncode == 0, r.stderr
    down = tmp_path / "down.waypoints"
    r = run_sur("download", "--port", port, "-o", str(down))
    assert r.returncode == 0, r.stderr
    back = wpl.read(down)
    assert len(back) == 100
    bad = [i for i, (a, b) in enumerate(zip(items, back)) if not a.same_as(b)]
    assert bad == []
    # After a reset (EEPROM kept) the robot serves the same mission.
    robot.reset()
    time.sleep(0.3)
    down2 = tmp_path / "down2.waypoints"
    r = run_sur("download", "--port", port, "-o", str(down2))
    assert r.returncode == 0, r.stderr
    assert down2.read_text() == down.read_text()


def test_rejected_item_names_the_result_and_keeps_the_mission(live_robot, tmp_path):
    robot, port = live_robot
    good = pool_items(5, seed=22)
    f = tmp_path / "good.waypoints"
    wpl.write(f, good)
    assert run_sur("upload", str(f), "--port", port).returncode == 0
    bad = pool_items(5, seed=23)
    bad[2] = wpl.MissionItem(x=3.5, y=1.0, z=0.2)  # beyond WV_X_MAX = 3.0 m
    fb = tmp_path / "bad.waypoints"
    wpl.write(fb, bad)
    r = run_sur("upload", str(fb), "--port", port)
    assert r.returncode == 6
    assert "MAV_MISSION_INVALID_PARAM5_X" in r.stderr
    out = tmp_path / "after.waypoints"
    assert run_sur("download", "--port", port, "-o", str(out)).returncode == 0
    assert all(a.same_as(b) for a, b in zip(good, wpl.read(out))) and len(wpl.read(out)) == 5


def test_plain_pymavlink_client_round_trip(live_robot, monkeypatch):
    """What MAVProxy does: mavutil on the port, the common dialect, MISSION_ITEM_INT."""
    robot, port = live_robot
    monkeypatch.setenv("MAVLINK20", "1")
    from pymavlink import mavutil

    m = mavutil.mavlink_connection(port, baud=115200, source_system=255, source_component=190,
                                   dialect="common", autoreconnect=False)
    try:
        hb = m.wait_heartbeat(timeout=5)
        assert hb is not None and hb.type == mavutil.mavlink.MAV_TYPE_SUBMARINE
        ts, tc = m.target_system, m.target_component
        items = pool_items(100, seed=24)
        m.mav.mission_count_send(ts, tc, len(items), 0)
        sent = set()
        while True:
            msg = m.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], blocking=True,
                               timeout=5)
            assert msg is not None, "robot silent during upload"
            if msg.get_type() == "MISSION_ACK":
                assert msg.type == mavutil.mavlink.MAV_MISSION_ACCEPTED
                break
            it = items[msg.seq]
            m.mav.mission_item_int_send(ts, tc, msg.seq, it.frame, it.command, 0, 1, it.param1, it.param2,
                                        it.param3, it.param4, round(it.x * 1e4), round(it.y * 1e4), it.z, 0)
            sent.add(msg.seq)
        assert sent == set(range(100))
        m.mav.mission_request_list_send(ts, tc, 0)
        cnt = m.recv_match(type="MISSION_COUNT", blocking=True, timeout=5)
        assert cnt.count == 100
        for seq, it in enumerate(items):
            m.mav.mission_request_int_send(ts, tc, seq, 0)
            got = m.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=5,
                               condition=f"MISSION_ITEM_INT.seq=={seq}")
            assert got is not None, f"no item {seq}"
            assert (got.frame, got.command, got.x, got.y) == (1, 16, round(it.x * 1e4), round(it.y * 1e4))
            assert got.z == pytest.approx(it.z, abs=5e-8)
        m.mav.mission_ack_send(ts, tc, 0, 0)
    finally:
        m.close()
