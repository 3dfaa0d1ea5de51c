"""The host link of the firmware beyond missions: heartbeat, parameters, commands, the
other UARTs, reboot. Native build and real AVR image."""

from __future__ import annotations

import math
import struct
from collections import Counter

import pytest

from hil.simgcs import SimGcs, mavlink

# The first eight (the work volume and the guidance basics) with their defaults; the rest are
# checked for count, type and order.
PARAMS = {"WV_X_MIN": 0.0, "WV_X_MAX": 3.0, "WV_Y_MIN": 0.0, "WV_Y_MAX": 2.0, "WV_Z_MIN": 0.0,
          "WV_Z_MAX": 0.6, "WP_RADIUS": 0.10, "CRUISE_SPD": 0.15}
PARAM_COUNT = 54


def f32(v):
    return struct.unpack("<f", struct.pack("<f", v))[0]


def name16(s: str) -> bytes:
    return s.encode()


def test_heartbeat_is_1_hz_submarine_generic(robot):
    gcs = SimGcs(robot)
    hbs, times = [], []
    while robot.time_s < 6.0:
        m = gcs.recv("HEARTBEAT", timeout_s=1.5)
        hbs.append(m)
        times.append(robot.time_s)
    gaps = [b - a for a, b in zip(times, times[1:])]
    assert len(hbs) == 7 and all(abs(g - 1.0) <= 0.005 for g in gaps), gaps  # at 0.02 s, then every 1 s
    assert {(m.type, m.autopilot, m.get_srcSystem(), m.get_srcComponent()) for m in hbs} == {
        (mavlink.MAV_TYPE_SUBMARINE, mavlink.MAV_AUTOPILOT_GENERIC, 1, 1)}
    assert all(m.get_msgbuf()[0] == 0xFD for m in hbs)  # MAVLink 2 frames
    status = [m for m in gcs.inbox if m.get_type() == "SUR_STATUS"]
    assert len(status) >= 5 and status[-1].reset_cause & 1 == 1  # power-on


def test_param_list_has_every_setting_with_its_default(robot):
    gcs = SimGcs(robot)
    gcs.send(mavlink.MAVLink_param_request_list_message(1, 1))
    got = {}
    for _ in range(PARAM_COUNT):
        m = gcs.recv("PARAM_VALUE", timeout_s=1.0)
        assert m is not None
        got[m.param_id] = (m.param_value, m.param_type, m.param_count, m.param_index)
    assert {k: got[k][0] for k in PARAMS} == {k: f32(v) for k, v in PARAMS.items()}
    assert {v[1] for v in got.values()} == {mavlink.MAV_PARAM_TYPE_REAL32}
    assert {v[2] for v in got.values()} == {PARAM_COUNT}
    assert sorted(v[3] for v in got.values()) == list(range(PARAM_COUNT))
    assert {"YAW_PID_EN", "DEPTH_P", "FS_IMU_MS", "TEL_ATT_HZ", "NAV_K_QUAD"} <= set(got)
    assert gcs.recv("PARAM_VALUE", timeout_s=0.3) is None  # and no more


def test_param_set_answers_persists_and_narrows_the_work_volume(robot):
    gcs = SimGcs(robot)
    gcs.send(mavlink.MAVLink_param_set_message(1, 1, name16("WV_X_MAX"), 2.0, mavlink.MAV_PARAM_TYPE_REAL32))
    m = gcs.recv("PARAM_VALUE")
    assert (m.param_id, m.param_value) == ("WV_X_MAX", 2.0)
    gcs.run(1.0)  # the EEPROM programs the record (~200 bytes at 3.4 ms)
    robot.reset()
    gcs.run(0.1)
    gcs.send(mavlink.MAVLink_param_request_read_message(1, 1, name16("WV_X_MAX"), -1))
    assert gcs.recv("PARAM_VALUE").param_value == 2.0
    # x = 2.5 m was inside the pool, is now outside the narrowed volume.
    assert gcs.upload([(2.5, 1.0, 0.2)]) == mavlink.MAV_MISSION_INVALID_PARAM5_X
    assert gcs.upload([(1.5, 1.0, 0.2)]) == mavlink.MAV_MISSION_ACCEPTED


@pytest.mark.parametrize("value", [math.nan, math.inf, 1e6, -1e6])
def test_param_set_out_of_limits_keeps_the_value(robot, value):
    gcs = SimGcs(robot)
    gcs.send(mavlink.MAVLink_param_set_message(1, 1, name16("WP_RADIUS"), value, mavlink.MAV_PARAM_TYPE_REAL32))
    m = gcs.recv("PARAM_VALUE")
    assert (m.param_id, m.param_value) == ("WP_RADIUS", f32(0.10))
    t = gcs.recv("STATUSTEXT")
    assert t is not None and "rejected" in t.text


def test_param_read_by_index_and_unknown_name(robot):
    gcs = SimGcs(robot)
    gcs.send(mavlink.MAVLink_param_request_read_message(1, 1, name16(""), 7))
    assert gcs.recv("PARAM_VALUE").param_id == "CRUISE_SPD"
    gcs.send(mavlink.MAVLink_param_request_read_message(1, 1, name16("NO_SUCH"), -1))
    assert gcs.recv("PARAM_VALUE", timeout_s=0.3) is None


def command(gcs, cmd, *params):
    p = list(params) + [0.0] * (7 - len(params))
    gcs.send(mavlink.MAVLink_command_long_message(1, 1, cmd, 0, *p))
    ack = gcs.recv("COMMAND_ACK", pred=lambda m: m.command == cmd)
    assert ack is not None, f"no COMMAND_ACK for {cmd}"
    return ack.result


def test_commands_are_acknowledged_with_their_result(robot):
    gcs = SimGcs(robot, imu=True)
    gcs.run(1.0)  # the sensors come up: the IMU talking, the depth sensor's surface pressure
    assert command(gcs, mavlink.MAV_CMD_MISSION_START) == mavlink.MAV_RESULT_DENIED  # not armed, no mission
    assert command(gcs, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0) == mavlink.MAV_RESULT_ACCEPTED
    assert command(gcs, mavlink.MAV_CMD_MISSION_START) == mavlink.MAV_RESULT_DENIED  # no mission
    assert gcs.upload([(1.0, 1.0, 0.3)]) == mavlink.MAV_MISSION_ACCEPTED
    assert command(gcs, mavlink.MAV_CMD_MISSION_START) == mavlink.MAV_RESULT_ACCEPTED
    gcs.drain()
    hb = gcs.recv("HEARTBEAT", timeout_s=1.2)
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED and hb.custom_mode == mavlink.SUR_MODE_MISSION
    assert command(gcs, mavlink.MAV_CMD_DO_PAUSE_CONTINUE, 0.0) == mavlink.MAV_RESULT_ACCEPTED
    assert command(gcs, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0.0) == mavlink.MAV_RESULT_ACCEPTED
    assert command(gcs, mavlink.MAV_CMD_NAV_TAKEOFF) == mavlink.MAV_RESULT_UNSUPPORTED


def test_autopilot_version_declares_mission_int(robot):
    gcs = SimGcs(robot)
    assert command(gcs, mavlink.MAV_CMD_REQUEST_MESSAGE, float(mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)) == \
        mavlink.MAV_RESULT_ACCEPTED
    v = gcs.recv("AUTOPILOT_VERSION")
    assert v.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert v.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2


def test_reboot_command_resets_through_the_watchdog_and_keeps_the_mission(robot):
    gcs = SimGcs(robot)
    assert gcs.upload([(1.0, 0.5, 0.3), (2.0, 1.5, 0.1)]) == mavlink.MAV_MISSION_ACCEPTED
    assert command(gcs, mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1.0) == mavlink.MAV_RESULT_ACCEPTED
    gcs.run(0.2)
    gcs.drain()
    st = gcs.recv("SUR_STATUS", timeout_s=1.5)
    assert st.reset_cause & 8, "reset cause should be the watchdog (WDRF)"
    assert st.time_boot_ms < 1500
    assert st.mission_count == 2


def test_camera_and_imu_uarts_are_drained_without_disturbing_the_host_link(robot):
    """Camera reports at a camera's pace (20 a second; each costs the AVR ~30 000 cycles to
    parse and take into the table) and JY901 packets at 50 Hz, while the host link works."""
    gcs = SimGcs(robot)
    cam = mavlink.MAVLink(None, srcSystem=1, srcComponent=mavlink.MAV_COMP_ID_CAMERA)
    for i in range(24):
        robot.feed(1, mavlink.MAVLink_sur_obstacle_message(i, 1.0, 0.0, 0.0, 0, 0, 0, 0.2, 0.2, 0.05, 0.01, 0.02,
                                                           3, 1).pack(cam))
        robot.feed(2, bytes([0x55, 0x53] + [0] * 9) * 2)  # JY901 angle packets (bad sums: dropped)
        gcs.run(0.05)
    st = [m for m in gcs.inbox if m.get_type() == "SUR_STATUS"][-1]
    assert st.rx_errors == 0
    assert gcs.upload([(0.5, 0.5, 0.5)]) == mavlink.MAV_MISSION_ACCEPTED


def test_every_telemetry_stream_keeps_its_rate_and_the_camera_gets_the_pose_at_10_hz(robot):
    """One stream a 50 Hz tick at most, yet each at its parameter's rate: ATTITUDE and
    LOCAL_POSITION_NED 10 Hz, SERVO_OUTPUT_RAW 5, SCALED_PRESSURE 2, ESTIMATOR_STATUS 2 on the
    host link; ATTITUDE and LOCAL_POSITION_NED 10 Hz on the camera link (the camera removes the
    robot's own motion with them). The scheduler once counted a stream down only on the ticks
    no earlier stream was sent: the camera's pose came at 5.3 Hz."""
    gcs = SimGcs(robot)
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    cam = Counter()
    gcs.run(1.0)  # the streams' start is spread over the first ticks
    gcs.inbox.clear()
    robot.take(1)
    t0 = robot.time_s
    while robot.time_s < t0 + 10.0:
        gcs.run(0.05)
        cam.update(m.get_type() for m in parser.parse_buffer(robot.take(1)) or [])
    host = Counter(m.get_type() for m in gcs.inbox)
    want_host = {"ATTITUDE": 100, "LOCAL_POSITION_NED": 100, "SERVO_OUTPUT_RAW": 50, "SCALED_PRESSURE": 20,
                 "ESTIMATOR_STATUS": 20}
    for k, n in want_host.items():
        assert abs(host[k] - n) <= 1 + n // 50, (k, host[k], n)
    for k in ("ATTITUDE", "LOCAL_POSITION_NED"):
        assert abs(cam[k] - 100) <= 2, (k, cam[k])
