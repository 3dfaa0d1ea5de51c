"""The mission protocol as mavlink.io specifies it, where the first version was off:
one transfer at a time owned by one (sysid, compid), MISSION_SET_CURRENT and
MAV_CMD_DO_SET_MISSION_CURRENT, the home item 0 of QGroundControl / MAVProxy files, and the
work volume kept consistent (PARAM_SET, mission start). Native build and AVR image alike."""

from __future__ import annotations

import pytest

from hil.simgcs import SimGcs, expect_items, item_int, mavlink, pool_points


def _from(gcs_compid):
    return lambda m: getattr(m, "target_component", None) == gcs_compid


def test_second_station_gets_denied_and_cannot_mix_items_into_the_first_ones_upload(robot):
    qgc = SimGcs(robot, sysid=255, compid=190)
    other = SimGcs(robot, sysid=255, compid=230, shared_with=qgc)
    mine, theirs = pool_points(5, seed=20), pool_points(5, seed=21)
    qgc.drain()
    qgc.send(mavlink.MAVLink_mission_count_message(1, 1, 5, 0))
    assert qgc.recv("MISSION_REQUEST_INT", pred=_from(190)).seq == 0
    # The 255/230 client starts its own upload in the middle of ours, and pushes items.
    other.send(mavlink.MAVLink_mission_count_message(1, 1, 5, 0))
    ack = other.recv("MISSION_ACK", pred=_from(230))
    assert ack.type == mavlink.MAV_MISSION_DENIED
    for seq in range(5):
        other.send(item_int(seq, theirs[seq]))
    other.send(mavlink.MAVLink_mission_clear_all_message(1, 1, 0))
    assert other.recv("MISSION_ACK", pred=_from(230)).type == mavlink.MAV_MISSION_DENIED
    # Ours goes on undisturbed and commits only our items.
    for seq in range(5):
        if seq:
            assert qgc.recv("MISSION_REQUEST_INT", pred=_from(190)).seq == seq
        qgc.send(item_int(seq, mine[seq]))
    assert qgc.recv("MISSION_ACK", pred=_from(190)).type == mavlink.MAV_MISSION_ACCEPTED
    assert not [m for m in other.inbox if m.get_type() == "MISSION_REQUEST_INT" and m.target_component == 230]
    assert qgc.download() == expect_items(mine)


def test_the_owner_restarting_its_upload_is_served_from_item_0(robot):
    gcs = SimGcs(robot)
    items = pool_points(3, seed=22)
    gcs.send(mavlink.MAVLink_mission_count_message(1, 1, 3, 0))
    assert gcs.recv("MISSION_REQUEST_INT").seq == 0
    gcs.send(item_int(0, items[0]))
    assert gcs.recv("MISSION_REQUEST_INT").seq == 1
    assert gcs.upload(items) == mavlink.MAV_MISSION_ACCEPTED
    assert gcs.download() == expect_items(items)


def _upload_and_settle(robot, n=4, seed=23):
    gcs = SimGcs(robot)
    items = pool_points(n, seed=seed)
    assert gcs.upload(items) == mavlink.MAV_MISSION_ACCEPTED
    gcs.drain()
    return gcs, items


def test_mission_set_current_answers_mission_current_with_the_periodic_state(robot):
    gcs, _ = _upload_and_settle(robot)
    gcs.send(mavlink.MAVLink_mission_set_current_message(1, 1, 2))
    reply = gcs.recv("MISSION_CURRENT", timeout_s=0.1)
    assert reply is not None and reply.seq == 2
    periodic = gcs.recv("MISSION_CURRENT", timeout_s=1.2)
    assert (periodic.seq, periodic.total, periodic.mission_state) == (2, 4, reply.mission_state)
    assert reply.mission_state == mavlink.MISSION_STATE_NOT_STARTED


def test_mission_set_current_to_a_missing_item_gets_a_statustext_and_changes_nothing(robot):
    gcs, _ = _upload_and_settle(robot)
    gcs.send(mavlink.MAVLink_mission_set_current_message(1, 1, 1))
    assert gcs.recv("MISSION_CURRENT", timeout_s=0.1).seq == 1
    gcs.send(mavlink.MAVLink_mission_set_current_message(1, 1, 9))
    text = gcs.recv("STATUSTEXT", timeout_s=0.2)
    assert text is not None and "9" in text.text and text.severity == mavlink.MAV_SEVERITY_WARNING
    assert gcs.recv("MISSION_CURRENT", timeout_s=1.2).seq == 1


@pytest.mark.parametrize("seq, result, current", [(3, "MAV_RESULT_ACCEPTED", 3), (7, "MAV_RESULT_DENIED", 0)])
def test_do_set_mission_current_command(robot, seq, result, current):
    gcs, _ = _upload_and_settle(robot)
    gcs.send(mavlink.MAVLink_command_long_message(1, 1, mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, 0,
                                                  seq, 0, 0, 0, 0, 0, 0))
    ack = gcs.recv("COMMAND_ACK", timeout_s=0.2)
    assert (ack.command, ack.result) == (mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, getattr(mavlink, result))
    if result == "MAV_RESULT_DENIED":
        assert gcs.recv("STATUSTEXT", timeout_s=0.2) is not None
    assert gcs.recv("MISSION_CURRENT", timeout_s=1.2).seq == current


def _home(seq=0, frame=0):
    """Item 0 as MAVProxy writes it: a home position in MAV_FRAME_GLOBAL (lat/lon * 1e7)."""
    return dict(frame=frame, x=-353632620, y=1491652370, z=584.09, current=1)


@pytest.mark.parametrize("frame", [0, 3, 6])  # GLOBAL, GLOBAL_RELATIVE_ALT, GLOBAL_RELATIVE_ALT_INT
def test_home_item_0_in_a_global_frame_is_accepted_as_home(robot, frame):
    gcs = SimGcs(robot)
    pts = pool_points(3, seed=24)
    items = [_home(frame=frame)] + [dict(x=round(x * 1e4), y=round(y * 1e4), z=z) for x, y, z in pts]
    assert gcs.upload(items) == mavlink.MAV_MISSION_ACCEPTED
    got = gcs.download()
    assert got[0][:3] == (0, mavlink.MAV_FRAME_GLOBAL, 16) and got[0][7:10] == (0, 0, 0.0)
    assert [g[1:] for g in got[1:]] == [e[1:] for e in expect_items(pts)]
    # Item 0 is home, not a place to swim: it cannot be made current.
    gcs.send(mavlink.MAVLink_mission_set_current_message(1, 1, 0))
    assert gcs.recv("STATUSTEXT", timeout_s=0.2) is not None


def test_a_global_item_after_item_0_is_still_unsupported(robot):
    gcs = SimGcs(robot)
    items = [dict(x=10000, y=10000, z=0.1), _home()]
    assert gcs.upload(items) == mavlink.MAV_MISSION_UNSUPPORTED_FRAME


def _param_set(gcs, name, value):
    gcs.drain()
    gcs.send(mavlink.MAVLink_param_set_message(1, 1, name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32))
    return gcs.recv("PARAM_VALUE", timeout_s=0.5, pred=lambda m: m.param_id == name)


def test_param_set_that_puts_a_minimum_above_its_maximum_is_refused(robot):
    gcs = SimGcs(robot)
    v = _param_set(gcs, "WV_X_MIN", 3.5)  # WV_X_MAX is 3.0
    assert v.param_value == 0.0
    texts = [m for m in gcs.inbox if m.get_type() == "STATUSTEXT"]
    assert texts and "min above max" in texts[0].text
    assert _param_set(gcs, "WV_Z_MAX", -0.5).param_value == pytest.approx(0.6)  # below WV_Z_MIN 0
    assert _param_set(gcs, "WV_X_MIN", 2.5).param_value == 2.5  # consistent: taken


def _command(gcs, cmd, p1=0.0):
    gcs.drain()
    gcs.send(mavlink.MAVLink_command_long_message(1, 1, cmd, 0, p1, 0, 0, 0, 0, 0, 0))
    ack = gcs.recv("COMMAND_ACK", timeout_s=0.3, pred=lambda m: m.command == cmd)
    texts = [m.text for m in gcs.inbox if m.get_type() == "STATUSTEXT"]
    return ack.result, texts


def test_narrowing_the_volume_makes_a_start_with_an_item_outside_refused(robot):
    gcs = SimGcs(robot, imu=True)
    gcs.run(1.0)  # the sensors come up
    items = [(0.5, 0.5, 0.1), (2.5, 1.5, 0.3), (1.0, 1.0, 0.2)]
    assert gcs.upload(items) == mavlink.MAV_MISSION_ACCEPTED
    assert _command(gcs, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)[0] == mavlink.MAV_RESULT_ACCEPTED
    assert _param_set(gcs, "WV_X_MAX", 2.0).param_value == 2.0  # item 1 (x 2.5) now outside
    result, texts = _command(gcs, mavlink.MAV_CMD_MISSION_START)
    assert result == mavlink.MAV_RESULT_DENIED
    assert any("item 1 outside the work volume" in t for t in texts), texts
    assert _param_set(gcs, "WV_X_MAX", 3.0).param_value == 3.0
    assert _command(gcs, mavlink.MAV_CMD_MISSION_START)[0] == mavlink.MAV_RESULT_ACCEPTED


def test_start_without_a_mission_is_refused_with_its_reason(robot):
    gcs = SimGcs(robot)
    assert _command(gcs, mavlink.MAV_CMD_MISSION_START)[1] == ["start refused: not armed"]
    _command(gcs, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
    result, texts = _command(gcs, mavlink.MAV_CMD_MISSION_START)
    assert (result, texts) == (mavlink.MAV_RESULT_DENIED, ["start refused: no mission"])
