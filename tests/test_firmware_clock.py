"""The firmware's clock across the points where 32-bit arithmetic wraps: 2^32 counts of
0.5 us (35.8 min, where the first AVR hal_millis() broke) and 2^32 ms (49.7 days, hal.h's
documented span). The clock is moved there from the harness, then a mission transfer and its
timeouts run across the wrap. Native build and AVR image."""

from __future__ import annotations

import pytest

from hil.simgcs import SimGcs, mavlink

WRAP_MS = 1 << 32
OLD_AVR_WRAP_MS = (1 << 32) // 2000  # 2147483 ms: ticks * 40000 + TCNT1 overflowed here


def _status_times(gcs, n):
    out = []
    for _ in range(n):
        st = gcs.recv("SUR_STATUS", timeout_s=1.2)
        assert st is not None
        out.append(st.time_boot_ms)
    return out


@pytest.mark.parametrize("start_ms", [OLD_AVR_WRAP_MS - 1500, WRAP_MS - 1500])
def test_status_time_counts_on_by_1000_ms_across_the_wrap(robot, start_ms):
    gcs = SimGcs(robot)
    gcs.run(0.1)
    robot.set_millis(start_ms)
    gcs.drain()
    times = _status_times(gcs, 4)
    steps = [(b - a) % WRAP_MS for a, b in zip(times, times[1:])]
    assert steps == [1000, 1000, 1000], times
    assert (times[0] - start_ms) % WRAP_MS < 1300


@pytest.mark.parametrize("start_ms", [OLD_AVR_WRAP_MS - 700, WRAP_MS - 700])
def test_item_retries_keep_their_250_ms_across_the_wrap(robot, start_ms):
    gcs = SimGcs(robot)
    gcs.run(0.1)
    robot.set_millis(start_ms)
    gcs.drain()
    reqs, ack, t_end = gcs.silent_upload(2)
    gaps = [b - a for a, b in zip(reqs, reqs[1:])]
    assert len(reqs) == 6 and all(0.245 <= g <= 0.272 for g in gaps), gaps
    assert ack.type == mavlink.MAV_MISSION_OPERATION_CANCELLED
    assert 1.49 <= t_end <= 1.54


def test_an_upload_across_the_wrap_completes(robot):
    gcs = SimGcs(robot)
    gcs.run(0.1)
    robot.set_millis(WRAP_MS - 300)  # the upload takes about 1 s: the wrap falls inside it
    items = [(0.1 * i, 0.05 * i, 0.01 * i) for i in range(1, 21)]
    assert gcs.upload(items) == mavlink.MAV_MISSION_ACCEPTED
    assert len(gcs.download()) == 20
