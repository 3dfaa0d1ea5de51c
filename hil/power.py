"""Resets at random instants of a mission upload or clear, on either robot backend: after
each, the stored mission must be the old one or the new one (empty after a clear), whole.
Used by tests/test_power_loss_campaign.py (short) and bench/power_loss.py (>= 200 each)."""

from __future__ import annotations

import random
from collections import Counter

from hil.simgcs import SimGcs, expect_items, item_int, mavlink, pool_points

OLD, NEW = pool_points(3, seed=30), pool_points(3, seed=31)


def _reset(robot) -> None:
    if getattr(robot, "kind", None) == "native" or type(robot).__name__ == "NativeSim":
        robot.reset(1)
    else:
        robot.reset()


def _start(gcs, msg, answer: str):
    """Sends msg until the robot answers (bytes in flight at a reset may swallow a frame)."""
    for _ in range(3):
        gcs.send(msg)
        m = gcs.recv(answer, timeout_s=0.1)
        if m is not None:
            return m
    return None


def _timed(gcs, robot, op: str) -> float:
    """Simulated seconds from the first message of op to the robot's ACK."""
    t0 = robot.time_s
    if op == "upload":
        assert gcs.upload(NEW) == mavlink.MAV_MISSION_ACCEPTED
    else:
        gcs.drain()
        gcs.send(mavlink.MAVLink_mission_clear_all_message(1, 1, 0))
        ack = gcs.recv("MISSION_ACK", timeout_s=1.0)
        assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED
    return robot.time_s - t0


def campaign(robot, op: str, n: int, seed: int) -> Counter:
    """n resets at random instants of op ('upload': OLD -> NEW, 'clear': OLD -> empty);
    returns a Counter of outcomes 'old', 'new' and 'mixed' (anything else)."""
    if op not in ("upload", "clear"):
        raise ValueError(f"op must be 'upload' or 'clear', not {op!r}")
    gcs = SimGcs(robot)
    gcs.run(0.3)
    assert gcs.upload(OLD) == mavlink.MAV_MISSION_ACCEPTED
    t_op = _timed(gcs, robot, op)  # OLD -> NEW or empty, to know how long it takes
    assert gcs.upload(OLD) == mavlink.MAV_MISSION_ACCEPTED
    gcs.run(0.05)
    image = robot.eeprom_read()
    new = expect_items(NEW) if op == "upload" else []
    old = expect_items(OLD)
    rng = random.Random(seed)
    out = Counter()
    for _ in range(n):
        robot.eeprom_write(image)
        _reset(robot)
        gcs.run(0.02)
        # Whole microseconds: a remainder under half a cycle would make no progress on the
        # AVR image (run_seconds rounds to cycles).
        cut = rng.randrange(0, int(t_op * 1.1e6)) / 1e6
        gcs.drain()
        if op == "upload":
            first = _start(gcs, mavlink.MAVLink_mission_count_message(1, 1, len(NEW), 0), "MISSION_REQUEST_INT")
            assert first is not None and first.seq == 0
            gcs.send(item_int(0, NEW[0]))
            t_end = robot.time_s + cut
            while t_end - robot.time_s > 1e-6:
                m = gcs.recv("MISSION_REQUEST_INT", timeout_s=min(0.005, t_end - robot.time_s))
                if m is not None:
                    gcs.send(item_int(m.seq, NEW[m.seq]))
        else:
            gcs.send(mavlink.MAVLink_mission_clear_all_message(1, 1, 0))
            gcs.run(cut)
        _reset(robot)
        # A frame the robot was sending when it was reset arrives cut short: pymavlink's parser
        # (SimGcs) would swallow the next answer with it, so a fresh ground station listens.
        gcs = SimGcs(robot)
        gcs.run(0.02)
        # Bytes in flight at the reset can start a false frame in the fresh parser (a 0xFD in
        # an item's payload) that swallows up to 76 bytes of what follows: zeros complete it.
        gcs.send_raw(bytes(80))
        # A CLEAR_ALL still on its way at the reset reaches the rebooted robot (the runner
        # holds bytes until the receiver is enabled) and is carried out: let it land first.
        gcs.run(0.5)
        got = gcs.download()
        out["new" if got == new else "old" if got == old else "mixed"] += 1
    return out
