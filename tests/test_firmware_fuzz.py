"""Hostile input on the host link: well-formed frames of every message the firmware handles,
with random fields (NaN, huge counts, wrong targets, out-of-order sequences), mixed with
garbage. The firmware must keep answering, and a clean upload afterwards must work. Runs on
the native build (and again under ASan + UBSan in `make test`) and on the AVR image."""

from __future__ import annotations

import math
import random

import pytest

from hil.simgcs import SimGcs, item_int, mavlink


def random_frame(rng: random.Random):
    f = rng.random
    seq = rng.choice([0, 1, 2, rng.randrange(0, 200), 65535])
    tgt = rng.choice([1, 1, 1, 0, 2, 255])
    comp = rng.choice([1, 1, 0, 190])
    val = rng.choice([0.0, 1.0, -1.0, math.nan, math.inf, -math.inf, 1e30, f() * 3])
    mt = rng.choice([0, 0, 0, 1, 2, 255])
    kind = rng.randrange(12)
    if kind == 0:
        return mavlink.MAVLink_mission_count_message(tgt, comp, rng.choice([0, 1, 5, 128, 129, 65535]), mt)
    if kind == 1:
        return mavlink.MAVLink_mission_item_int_message(
            tgt, comp, seq, rng.choice([1, 1, 0, 255]), rng.choice([16, 16, 0, 65535]), 0, rng.randrange(2),
            val, val, rng.choice([0.0, val]), rng.choice([0.0, math.nan, val]),
            rng.randrange(-2**31, 2**31), rng.randrange(-2**31, 2**31), val, mt)
    if kind == 2:
        return mavlink.MAVLink_mission_item_message(tgt, comp, seq, 1, 16, 0, 1, val, 0, 0, 0, val, val, val, mt)
    if kind == 3:
        return mavlink.MAVLink_mission_request_int_message(tgt, comp, seq, mt)
    if kind == 4:
        return mavlink.MAVLink_mission_request_message(tgt, comp, seq, mt)
    if kind == 5:
        return mavlink.MAVLink_mission_request_list_message(tgt, comp, mt)
    if kind == 6:
        return mavlink.MAVLink_mission_clear_all_message(tgt, comp, mt)
    if kind == 7:
        return mavlink.MAVLink_mission_ack_message(tgt, comp, rng.randrange(256), mt)
    if kind == 8:
        return mavlink.MAVLink_mission_set_current_message(tgt, comp, seq)
    if kind == 9:
        name = rng.choice([b"WV_X_MAX", b"WP_RADIUS", b"X" * 16, b"", bytes(rng.randrange(1, 256) for _ in range(16))])
        return mavlink.MAVLink_param_set_message(tgt, comp, name, val, 9)
    if kind == 10:
        return mavlink.MAVLink_param_request_read_message(tgt, comp, b"CRUISE_SPD", rng.choice([-1, 0, 7, 8, 32767]))
    return mavlink.MAVLink_command_long_message(
        tgt, comp, rng.choice([400, 300, 193, 520, 512, 0, 65535]), 0, val, val, 0, 0, 0, 0, 0)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_hostile_frames_do_not_break_the_link(robot, seed):
    rng = random.Random(seed)
    gcs = SimGcs(robot)
    for _ in range(300):
        if rng.random() < 0.15:
            gcs.send_raw(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 80))))
        else:
            data = random_frame(rng).pack(gcs.tx)
            if rng.random() < 0.1:  # a corrupted byte: bad CRC or a shifted frame
                i = rng.randrange(len(data))
                data = data[:i] + bytes([data[i] ^ 0x5A]) + data[i + 1:]
            gcs.send_raw(data)
        gcs.run(rng.choice([0.0, 0.002, 0.01]))
    # Whatever state that left, a reboot is not needed: within the protocol's own timeout
    # (an abandoned upload ends after 6 x 1.5 s) the robot serves a clean ground station.
    gcs.run(10.0)
    gcs.drain()
    hb = gcs.recv("HEARTBEAT", timeout_s=1.5)
    assert hb is not None and hb.type == mavlink.MAV_TYPE_SUBMARINE
    # The parameters may have been changed by the fuzz: put the pool volume back.
    for name, v in ((b"WV_X_MIN", 0.0), (b"WV_X_MAX", 3.0), (b"WV_Y_MIN", 0.0), (b"WV_Y_MAX", 2.0),
                    (b"WV_Z_MIN", 0.0), (b"WV_Z_MAX", 0.6)):
        gcs.send(mavlink.MAVLink_param_set_message(1, 1, name, v, 9))
        assert gcs.recv("PARAM_VALUE", pred=lambda m, n=name.decode(): m.param_id == n) is not None
    items = [(0.5 + 0.1 * i, 1.0, 0.25) for i in range(10)]
    assert gcs.upload(items) == mavlink.MAV_MISSION_ACCEPTED
    got = gcs.download()
    assert [(g[7], g[8]) for g in got] == [(round(x * 1e4), round(y * 1e4)) for x, y, _ in items]
