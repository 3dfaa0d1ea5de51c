"""The mission store's proof: a power loss at every programmed byte of a commit, with the byte
being programmed intact, left erased (0xFF) or half programmed, leaves the old mission or the
new one, whole; the generation counter's wrap changes nothing. Every byte on the native
build, a sample of instants on the AVR image."""

from __future__ import annotations

import random

import pytest

from hil.simgcs import SimGcs, expect_items, item_int, mavlink, pool_points

OLD, NEW = pool_points(3, seed=30), pool_points(3, seed=31)
COMMIT_BYTES = 1 + 14 * len(NEW) + 8  # invalidation, the items, the header


def _upload_until_silent(gcs, items, timeout_s=1.0):
    """Sends MISSION_COUNT and answers requests until the ACK or the robot stops asking."""
    gcs.drain()
    gcs.send(mavlink.MAVLink_mission_count_message(1, 1, len(items), 0))
    while True:
        m = gcs.recv(("MISSION_REQUEST_INT", "MISSION_ACK"), timeout_s)
        if m is None:
            return None
        if m.get_type() == "MISSION_ACK":
            return m.type
        gcs.send(item_int(m.seq, items[m.seq]))


@pytest.mark.native
def test_power_loss_at_every_byte_of_a_commit_leaves_one_whole_mission(native_robot):
    robot = native_robot
    gcs = SimGcs(robot)
    assert gcs.upload(OLD) == mavlink.MAV_MISSION_ACCEPTED
    gcs.run(0.05)
    image = robot.eeprom_read()
    outcomes = {}
    for tear in ("none", "erased", "half"):
        for k in range(COMMIT_BYTES + 1):
            robot.eeprom_write(image)
            robot.reset(1)
            gcs.run(0.02)
            robot.eeprom_cut(k, tear)
            acked = _upload_until_silent(gcs, NEW)
            robot.eeprom_cut(-1)
            gcs.run(0.05)
            got = gcs.download()
            assert got in (expect_items(OLD), expect_items(NEW)), f"torn mission: cut at byte {k}, {tear}"
            if acked == mavlink.MAV_MISSION_ACCEPTED:
                assert got == expect_items(NEW)
            outcomes[(tear, k)] = got == expect_items(NEW)
        # Old until the header's last byte (the magic) has been programmed whole, new after.
        flips = [k for k in range(COMMIT_BYTES + 1) if outcomes[(tear, k)]]
        assert flips == list(range(COMMIT_BYTES, COMMIT_BYTES + 1)), (tear, flips)


@pytest.mark.native
def test_generation_counter_wraps_without_losing_the_newest_mission(native_robot):
    robot = native_robot
    gcs = SimGcs(robot)
    one = [(0.0, 0.0, 0.0)]
    for i in range(262):  # generations 1 .. 262: through 255 -> 0 and on
        one = [((i % 300) / 100, 0.5, 0.1)]
        assert gcs.upload(one) == mavlink.MAV_MISSION_ACCEPTED, i
        if i in (253, 254, 255, 256, 257, 261):
            robot.reset(1)
            gcs.run(0.02)
            assert gcs.download() == expect_items(one), i
    # A cut walk at a commit right after the wrap too.
    image = robot.eeprom_read()
    for k in range(0, 1 + 14 + 8 + 1, 3):
        robot.eeprom_write(image)
        robot.reset(1)
        gcs.run(0.02)
        robot.eeprom_cut(k, "half")
        _upload_until_silent(gcs, [(2.9, 1.9, 0.5)])
        robot.eeprom_cut(-1)
        gcs.run(0.05)
        assert gcs.download() in (expect_items(one), expect_items([(2.9, 1.9, 0.5)])), k


@pytest.mark.avr
def test_resets_at_random_instants_of_an_upload_on_the_avr_image(avr_robot):
    robot = avr_robot
    gcs = SimGcs(robot)
    assert gcs.upload(NEW) == mavlink.MAV_MISSION_ACCEPTED
    t0 = robot.time_s
    assert gcs.upload(OLD) == mavlink.MAV_MISSION_ACCEPTED
    t_upload = robot.time_s - t0
    image = robot.eeprom_read()
    rng = random.Random(32)
    seen = set()
    for _ in range(40):
        robot.eeprom_write(image)
        robot.reset()
        gcs.run(0.02)
        cut = rng.uniform(0.0, t_upload * 1.1)
        gcs.drain()
        # Bytes that were in flight at the last reset reach the fresh parser mid-frame and
        # may swallow the next frame: send MISSION_COUNT again until the robot answers, as
        # a ground station does.
        for _ in range(3):
            gcs.send(mavlink.MAVLink_mission_count_message(1, 1, len(NEW), 0))
            first = gcs.recv("MISSION_REQUEST_INT", timeout_s=0.1)
            if first is not None:
                break
        assert first is not None and first.seq == 0
        gcs.send(item_int(0, NEW[0]))
        t_end = robot.time_s + cut
        while robot.time_s < t_end:
            m = gcs.recv("MISSION_REQUEST_INT", timeout_s=min(0.005, t_end - robot.time_s))
            if m is not None:
                gcs.send(item_int(m.seq, NEW[m.seq]))
        robot.reset()
        gcs.run(0.02)
        got = gcs.download()
        assert got in (expect_items(OLD), expect_items(NEW)), f"torn mission after a reset at {cut:.4f} s"
        seen.add(got == expect_items(NEW))
    assert seen == {False, True}  # the sample straddles the commit
