"""The firmware's side of the MAVLink mission protocol and its EEPROM store, message by
message, on the native build and on the real AVR image in simavr (same tests, both)."""

from __future__ import annotations

import math
import random
import struct

import pytest

from hil.simgcs import SimGcs, expect_items, item_int, mavlink, pool_points

CAPACITY = 128
# The paper's pool, the default work volume: x 0..3.0, y 0..2.0, z 0..0.6 m.
POOL = dict(x=(0.0, 3.0), y=(0.0, 2.0), z=(0.0, 0.6))




expect = expect_items


def test_upload_then_download_is_item_for_item_identical(robot):
    gcs = SimGcs(robot)
    items = pool_points(100, seed=1)
    assert gcs.upload(items) == mavlink.MAV_MISSION_ACCEPTED
    assert gcs.download() == expect(items)


def test_mission_survives_a_reset_with_eeprom_kept(robot):
    gcs = SimGcs(robot)
    items = pool_points(40, seed=2)
    assert gcs.upload(items) == mavlink.MAV_MISSION_ACCEPTED
    robot.reset()
    gcs.run(0.1)
    assert gcs.download() == expect(items)


def test_full_capacity_fits_and_one_more_is_no_space(robot):
    gcs = SimGcs(robot)
    items = pool_points(CAPACITY, seed=3)
    assert gcs.upload(items) == mavlink.MAV_MISSION_ACCEPTED
    gcs.drain()
    gcs.send(mavlink.MAVLink_mission_count_message(1, 1, CAPACITY + 1, 0))
    ack = gcs.recv("MISSION_ACK")
    assert ack.type == mavlink.MAV_MISSION_NO_SPACE
    assert gcs.download() == expect(items)


BAD_ITEMS = [
    ("x beyond WV_X_MAX", dict(x=30001), "MAV_MISSION_INVALID_PARAM5_X"),
    ("x below WV_X_MIN", dict(x=-1), "MAV_MISSION_INVALID_PARAM5_X"),
    ("y beyond WV_Y_MAX", dict(y=20001), "MAV_MISSION_INVALID_PARAM6_Y"),
    ("z deeper than WV_Z_MAX", dict(z=0.6001), "MAV_MISSION_INVALID_PARAM7"),
    ("z above the surface", dict(z=-0.01), "MAV_MISSION_INVALID_PARAM7"),
    ("z NaN", dict(z=math.nan), "MAV_MISSION_INVALID_PARAM7"),
    ("global frame", dict(frame=0), "MAV_MISSION_UNSUPPORTED_FRAME"),
    ("LOCAL_ENU frame", dict(frame=4), "MAV_MISSION_UNSUPPORTED_FRAME"),
    ("takeoff command", dict(command=22), "MAV_MISSION_UNSUPPORTED"),
    ("negative hold time", dict(param1=-1.0), "MAV_MISSION_INVALID_PARAM1"),
    ("negative acceptance radius", dict(param2=-0.1), "MAV_MISSION_INVALID_PARAM2"),
    ("pass radius", dict(param3=0.5), "MAV_MISSION_INVALID_PARAM3"),
    ("yaw at waypoint", dict(param4=1.57), "MAV_MISSION_INVALID_PARAM4"),
]


@pytest.mark.parametrize("what,fields,result", BAD_ITEMS, ids=[b[0] for b in BAD_ITEMS])
def test_bad_item_gets_its_result_and_leaves_the_mission_unchanged(robot, what, fields, result):
    gcs = SimGcs(robot)
    before = pool_points(5, seed=4)
    assert gcs.upload(before) == mavlink.MAV_MISSION_ACCEPTED
    good = [dict(x=round(x * 1e4), y=round(y * 1e4), z=z) for x, y, z in pool_points(6, seed=5)]
    good[3].update(fields)  # item 3 of 6 is the bad one
    assert gcs.upload(good) == getattr(mavlink, result)
    assert gcs.download() == expect(before)


def test_out_of_sequence_item_is_dropped_and_the_expected_one_requested_again(robot):
    """mavlink.io: an unexpected sequence number is recoverable: the vehicle drops the item
    and requests the one it expects again, at once (not after the item timeout)."""
    gcs = SimGcs(robot)
    items = pool_points(4, seed=6)
    gcs.drain()
    gcs.send(mavlink.MAVLink_mission_count_message(1, 1, 4, 0))
    assert gcs.recv("MISSION_REQUEST_INT").seq == 0
    t0 = robot.time_s
    gcs.send(item_int(2, items[2]))  # skips 0 and 1
    again = gcs.recv(("MISSION_REQUEST_INT", "MISSION_ACK"))
    assert again.get_type() == "MISSION_REQUEST_INT" and again.seq == 0
    assert robot.time_s - t0 < 0.05  # re-requested within a 50 Hz poll or two, not 0.25 s later
    for seq in range(4):
        if seq:
            assert gcs.recv("MISSION_REQUEST_INT").seq == seq
        gcs.send(item_int(seq, items[seq]))
    assert gcs.recv("MISSION_ACK").type == mavlink.MAV_MISSION_ACCEPTED
    assert gcs.download() == expect(items)


def test_a_peer_stuck_on_the_wrong_item_ends_the_upload_and_nothing_is_committed(robot):
    gcs = SimGcs(robot)
    before = pool_points(3, seed=16)
    assert gcs.upload(before) == mavlink.MAV_MISSION_ACCEPTED
    gcs.drain()
    gcs.send(mavlink.MAVLink_mission_count_message(1, 1, 4, 0))
    reqs = 0
    while True:
        m = gcs.recv(("MISSION_REQUEST_INT", "MISSION_ACK"), timeout_s=2.0)
        assert m is not None
        if m.get_type() == "MISSION_ACK":
            break
        reqs += 1
        gcs.send(item_int(3, (1.0, 1.0, 0.2)))  # always the wrong one
    assert m.type == mavlink.MAV_MISSION_OPERATION_CANCELLED
    assert reqs == 6  # the request and five re-requests
    assert gcs.download() == expect(before)


def test_fence_upload_is_unsupported_and_fence_list_is_empty(robot):
    gcs = SimGcs(robot)
    gcs.send(mavlink.MAVLink_mission_count_message(1, 1, 2, 1))  # MAV_MISSION_TYPE_FENCE
    ack = gcs.recv("MISSION_ACK")
    assert (ack.type, ack.mission_type) == (mavlink.MAV_MISSION_UNSUPPORTED, 1)
    gcs.send(mavlink.MAVLink_mission_request_list_message(1, 1, 1))
    assert gcs.recv("MISSION_COUNT").count == 0


def test_clear_all_empties_the_mission(robot):
    gcs = SimGcs(robot)
    assert gcs.upload(pool_points(7, seed=7)) == mavlink.MAV_MISSION_ACCEPTED
    gcs.send(mavlink.MAVLink_mission_clear_all_message(1, 1, 0))
    assert gcs.recv("MISSION_ACK").type == mavlink.MAV_MISSION_ACCEPTED
    assert gcs.download() == []
    robot.reset()
    gcs.run(0.1)
    assert gcs.download() == []


def test_silent_gcs_gets_five_retries_250_ms_apart_then_cancelled(robot):
    gcs = SimGcs(robot)
    reqs, ack, t_end = gcs.silent_upload(3)
    assert ack.type == mavlink.MAV_MISSION_OPERATION_CANCELLED
    assert len(reqs) == 6  # the request and 5 retries
    gaps = [b - a for a, b in zip(reqs, reqs[1:])]
    # mavlink.io: the item timeout is 250 ms (the robot polls at 50 Hz, so up to 20 ms late).
    assert all(0.245 <= g <= 0.272 for g in gaps), gaps
    assert 1.49 <= t_end <= 1.54  # cancelled at the 1500 ms transfer timeout (+ a 20 ms poll)


def test_gcs_cancel_ends_the_upload_without_committing(robot):
    gcs = SimGcs(robot)
    before = pool_points(3, seed=12)
    assert gcs.upload(before) == mavlink.MAV_MISSION_ACCEPTED
    gcs.drain()
    gcs.send(mavlink.MAVLink_mission_count_message(1, 1, 5, 0))
    assert gcs.recv("MISSION_REQUEST_INT").seq == 0
    gcs.send(item_int(0, (1.0, 1.0, 0.1)))
    assert gcs.recv("MISSION_REQUEST_INT").seq == 1
    gcs.send(mavlink.MAVLink_mission_ack_message(1, 1, mavlink.MAV_MISSION_OPERATION_CANCELLED, 0))
    gcs.run(4.0)  # longer than two request timeouts: a live upload would have re-requested
    assert [m for m in gcs.inbox if m.get_type() in ("MISSION_REQUEST_INT", "MISSION_ACK")] == []
    assert gcs.download() == expect(before)


def test_random_burst_does_not_stop_the_firmware(robot):
    gcs = SimGcs(robot)
    items = pool_points(4, seed=8)
    assert gcs.upload(items) == mavlink.MAV_MISSION_ACCEPTED
    rng = random.Random(9)
    junk = bytes(rng.randrange(256) for _ in range(3000))
    junk = junk.replace(b"\xfd", b"\xfe")[:1500] + bytes(rng.randrange(256) for _ in range(1500))  # with stray STX
    gcs.send_raw(junk)
    gcs.run(0.5)
    gcs.drain()
    hb = gcs.recv("HEARTBEAT", timeout_s=1.2)
    assert hb is not None and hb.type == mavlink.MAV_TYPE_SUBMARINE
    assert gcs.download() == expect(items)


def _upload_with_reset_at(robot, gcs, items, cut_s):
    """Uploads items and resets the robot cut_s seconds after MISSION_COUNT went out."""
    gcs.drain()
    gcs.send(mavlink.MAVLink_mission_count_message(1, 1, len(items), 0))
    t_cut = robot.time_s + cut_s
    while robot.time_s < t_cut:
        m = gcs.recv(("MISSION_REQUEST_INT", "MISSION_ACK"), timeout_s=min(0.01, t_cut - robot.time_s))
        if m is not None and m.get_type() == "MISSION_REQUEST_INT":
            gcs.send(item_int(m.seq, items[m.seq]))
        elif m is not None:
            return m.type
    robot.reset()
    gcs.run(0.1)
    return None


def test_reset_in_the_middle_of_an_upload_leaves_the_previous_mission_whole(robot):
    gcs = SimGcs(robot)
    old, new = pool_points(20, seed=10), pool_points(20, seed=11)
    # How long the upload takes to its ACK (EEPROM-bound: 20 x 14 bytes at 3.4 ms + header).
    t0 = robot.time_s
    assert gcs.upload(new) == mavlink.MAV_MISSION_ACCEPTED
    t_ack = robot.time_s - t0
    assert gcs.upload(old) == mavlink.MAV_MISSION_ACCEPTED
    # Early, mid-way, and every EEPROM byte time across the last item and the 8-byte header.
    cuts = [0.003, 0.3 * t_ack, 0.6 * t_ack] + [t_ack - 0.0017 - 0.0034 * k for k in range(14, -1, -1)]
    seen = []
    for cut in cuts:
        acked = _upload_with_reset_at(robot, gcs, new, cut)
        got = gcs.download()
        assert got in (expect(old), expect(new)), f"torn mission after a reset at {cut:.4f} s"
        if acked == mavlink.MAV_MISSION_ACCEPTED:
            assert got == expect(new)
        seen.append(got == expect(new))
        if got == expect(new):  # put the old one back for the next cut
            assert gcs.upload(old) == mavlink.MAV_MISSION_ACCEPTED
    assert seen[:3] == [False, False, False]  # cut long before the commit: the old mission
    assert seen[-1] is True                   # cut after the header landed: the new one
    # The switch happens once, inside the sweep of the last bytes: old ... old, new ... new.
    k = seen.index(True)
    assert k > 3 and all(seen[k:]), seen


def test_mission_item_float_form_is_accepted_and_served(robot):
    """MAVProxy and older tools use the deprecated MISSION_ITEM / MISSION_REQUEST."""
    gcs = SimGcs(robot)
    gcs.send(mavlink.MAVLink_mission_count_message(1, 1, 2, 0))
    for seq in range(2):
        req = gcs.recv("MISSION_REQUEST_INT")
        assert req.seq == seq
        gcs.send(mavlink.MAVLink_mission_item_message(1, 1, seq, 1, 16, 0, 1, 0, 0, 0, 0, 1.25 + seq, 0.5, 0.3, 0))
    assert gcs.recv("MISSION_ACK").type == mavlink.MAV_MISSION_ACCEPTED
    gcs.send(mavlink.MAVLink_mission_request_message(1, 1, 1, 0))
    it = gcs.recv("MISSION_ITEM")
    assert (it.seq, it.x, it.y) == (1, 2.25, 0.5)
    assert it.z == pytest.approx(0.3, abs=1e-7)
