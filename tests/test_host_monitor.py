"""`sur monitor`'s state and its .tlog, fed by hand: every field the view shows, with numbers."""

from __future__ import annotations

import math
import struct

import pytest

from sur import dialect
from sur.monitor import MonitorState, Tlog

MAV = dialect.load()
ROBOT = MAV.MAVLink(None, srcSystem=1, srcComponent=1)


def parsed(msg):
    """msg as the host sees it: packed by the robot, parsed back (so get_msgbuf() is the wire)."""
    return MAV.MAVLink(None).parse_buffer(msg.pack(ROBOT))[0]


def _heartbeat(armed=True, mode=1):
    base = MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (MAV.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    return parsed(MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_SUBMARINE, MAV.MAV_AUTOPILOT_GENERIC, base, mode,
                                                MAV.MAV_STATE_ACTIVE, 3))


def _status(mode=1, cpu=237, stack=1460, rx_errors=4, avoid=2, boot_ms=61_000):
    return parsed(MAV.MAVLink_sur_status_message(boot_ms, 1234, 12, 3, cpu, stack, rx_errors, 0, mode, avoid, 2))


def test_a_fresh_state_says_it_has_seen_nothing():
    st = MonitorState(MAV)
    text = st.render(0.0)
    assert text.splitlines()[0] == "mode       no HEARTBEAT yet"
    assert "position   -" in text and "packets    0" in text
    assert st.line(0.0).startswith("mode no HEARTBEAT yet | pos - | att - | depth - | wp -")


def test_every_field_shows_its_numbers():
    st = MonitorState(MAV)
    st.feed(_heartbeat(armed=True), 10.0)
    st.feed(_status(), 10.0)
    st.feed(parsed(MAV.MAVLink_local_position_ned_message(61_000, 1.25, 0.75, 0.3, 0.1, 0, 0)), 10.0)
    st.feed(parsed(MAV.MAVLink_attitude_message(61_000, math.radians(2.5), math.radians(-1.0),
                                                math.radians(90.0), 0, 0, 0)), 10.0)
    st.feed(parsed(MAV.MAVLink_mission_current_message(3, 12, MAV.MISSION_STATE_ACTIVE, 0)), 10.0)
    st.feed(parsed(MAV.MAVLink_statustext_message(MAV.MAV_SEVERITY_WARNING, b"VO: obstacle 4 in conflict")), 9.0)
    st.feed(parsed(MAV.MAVLink_sur_obstacle_message(60_900, 0.8, -0.1, 0.05, -0.1, 0.0, 0.0, 0.12, 0.1,
                                                    0.02, 0.01, 0.01, 4, 1)), 10.0)
    now = 10.5
    lines = st.render(now).splitlines()
    assert lines[:8] == [
        "mode       MISSION armed",
        "position   x 1.25 y 0.75 z 0.30 m",
        "attitude   roll 2.5 pitch -1.0 yaw 90.0 deg",
        "depth      0.30 m (LOCAL_POSITION_NED)",
        "waypoint   3 of 12 (ACTIVE)",
        "status     cpu 23.7 %, stack free 1460 B, rx errors 4, up 61 s",
        "avoidance  AVOID",
        "obstacles  1",
    ]
    assert lines[8] == "  #4 dynamic at (0.80, -0.10, 0.05) m, r 0.12 m, v (-0.10, 0.00, 0.00) m/s"
    assert lines[9:] == ["messages   ", "     2 s ago  WARNING: VO: obstacle 4 in conflict", "packets    7"]
    one = st.line(now)
    assert "mode MISSION armed | pos x 1.25 y 0.75 z 0.30 m |" in one and "text 'WARNING: VO: obstacle 4" in one


def test_depth_from_pressure_without_a_position_and_stale_marks():
    st = MonitorState(MAV)
    # 1013.25 hPa at the surface + 49.9 hPa = 0.51 m of fresh water (997 kg/m3 x 9.80665)
    st.feed(parsed(MAV.MAVLink_scaled_pressure_message(1000, 1013.25 + 49.9, 0.0, 2050)), 0.0)
    assert st.depth_m(0.0) == pytest.approx(0.5104, abs=1e-3)
    assert st.render(0.0).splitlines()[3] == "depth      0.51 m (SCALED_PRESSURE)"
    st.feed(_heartbeat(armed=False, mode=0), 0.0)
    st.feed(parsed(MAV.MAVLink_mission_current_message(0, 0, MAV.MISSION_STATE_NO_MISSION, 0)), 0.0)
    assert st.mode(5.0) == "IDLE disarmed (no HEARTBEAT for 5 s)"
    assert st.waypoint(5.0) == "0 of 0 (NO_MISSION) (stale, 5 s)"


def test_obstacles_older_than_three_seconds_are_dropped_from_the_view_and_texts_keep_the_last_three():
    st = MonitorState(MAV)
    for i in range(5):
        st.feed(parsed(MAV.MAVLink_statustext_message(MAV.MAV_SEVERITY_INFO, f"text {i}".encode())), float(i))
    st.feed(parsed(MAV.MAVLink_sur_obstacle_message(0, 1, 0, 0, 0, 0, 0, 0.1, 0.1, 0, 0, 0, 7, 0)), 0.0)
    st.feed(parsed(MAV.MAVLink_sur_obstacle_message(0, 2, 0, 0, 0, 0, 0, 0.1, 0.1, 0, 0, 0, 8, 0)), 2.0)
    assert [line.split()[0] for line in st.obstacle_lines(4.0)] == ["#8"]
    assert [t.split("  ")[-1] for t in st.text_lines(4.0)] == ["INFO: text 2", "INFO: text 3", "INFO: text 4"]


def test_tlog_is_big_endian_microseconds_then_the_packet_bytes(tmp_path):
    clock = iter([1_700_000_000.25, 1_700_000_001.5]).__next__
    hb, st = _heartbeat(), _status()
    path = tmp_path / "x.tlog"
    with Tlog(path, clock=clock) as tlog:
        tlog.write(hb)
        tlog.write(st)
    data = path.read_bytes()
    n1, n2 = len(hb.get_msgbuf()), len(st.get_msgbuf())
    assert len(data) == 8 + n1 + 8 + n2 and tlog.packets == 2
    assert struct.unpack(">Q", data[:8])[0] == 1_700_000_000_250_000
    assert data[8:8 + n1] == bytes(hb.get_msgbuf()) and data[8] == 0xFD  # a MAVLink 2 frame
    assert struct.unpack(">Q", data[8 + n1:16 + n1])[0] == 1_700_000_001_500_000

