"""The real AVR image under abuse (simavr): random bytes on all three UARTs at their full
line rates, oversize and truncated MAVLink frames, and a minute-long flood of the host link.
Afterwards it still answers HEARTBEAT, the parameter protocol (every parameter) and the
mission protocol (10 items up and down), and the mission stored before is unchanged.
The 1 MB-per-UART version is in `make bench` (bench/abuse.py)."""

from __future__ import annotations

import random

import pytest

from hil import abuse
from hil.simgcs import SimGcs, expect_items, mavlink, pool_points

# Bytes per simulated second each line carries: simavr counts 11 bits a byte, at the rates
# 16 MHz makes: USART0 117647 (115200 + 2.1 %), USART1 250000, USART2 38462. 1 MiB in
# total, split so that all three lines are busy for the same ~28.6 s of simulated time
# (about 13 s of wall time here).
RATE = {0: 16e6 / 136 / 11, 1: 16e6 / 64 / 11, 2: 16e6 / 416 / 11}
TOTAL = 1 << 20
SPLIT = {u: int(TOTAL * r / sum(RATE.values())) for u, r in RATE.items() if u}
SPLIT[0] = TOTAL - sum(SPLIT.values())
LINE_S = TOTAL / sum(RATE.values())
STATIC_RAM_BUDGET = 4096  # DESIGN.md: data + bss <= 4 KB
RAM = 8192
MARGIN = 1024


def _assert_serves(robot):
    s = abuse.serves(robot)
    assert s["heartbeat"]
    params = s["params"]
    assert sorted(params) == list(range(abuse.PARAM_COUNT))
    assert {c for _, _, c in params.values()} == {abuse.PARAM_COUNT}
    assert {"WV_X_MIN", "WV_Z_MAX", "WP_RADIUS", "CRUISE_SPD"} <= {n for n, _, _ in params.values()}
    assert s["upload_ack"] == mavlink.MAV_MISSION_ACCEPTED
    assert s["download_ok"]


def _assert_stack(sim):
    used = sim.stack_high_water(abuse.STACK_PAINT)
    free = abuse.stack_free(sim)
    # Two margins: 1 KB free now, and 1 KB free even when .data + .bss grow to their 4 KB
    # budget (the firmware core is growing: nav, pid, mix, guide), i.e. the deepest stack
    # seen stays under 8 KB - 4 KB - 1 KB = 3 KB.
    assert free >= MARGIN, (used, free)
    assert used <= RAM - STATIC_RAM_BUDGET - MARGIN, used
    return used


@pytest.mark.avr
def test_random_bytes_on_every_uart_at_line_rate_leave_the_robot_serving(avr_robot):
    robot = avr_robot
    gcs = SimGcs(robot)
    gcs.run(0.3)
    mission = pool_points(10, seed=40)
    assert gcs.upload(mission) == mavlink.MAV_MISSION_ACCEPTED
    gcs.run(0.1)
    before = robot.eeprom_read()
    r = abuse.flood(robot, SPLIT, seed=41)
    assert sum(r.fed.values()) == TOTAL
    # Every line was kept busy at its rate; the IMU's line a little longer: the firmware takes
    # the garbage for a factory-fresh JY901 and spends ~0.3 s of every 4 s at 9600 to set it up.
    assert LINE_S * 0.99 <= r.sim_s <= LINE_S * 1.10, r.sim_s
    # The 50 Hz loop went on: a heartbeat a second all through.
    assert len(r.heartbeats_t) >= int(r.sim_s) - 1, (len(r.heartbeats_t), r.sim_s)
    assert max(b - a for a, b in zip(r.heartbeats_t, r.heartbeats_t[1:])) <= 1.1
    assert robot.eeprom_read() == before
    assert gcs.download() == expect_items(mission)
    _assert_stack(robot)
    _assert_serves(robot)


def test_oversize_and_truncated_frames_cost_at_most_the_frames_they_swallow(robot):
    """Payload length 255 (over the 64-byte cap) is dropped at the length byte: when its
    garbage holds no STX (0xFD) the next request is answered at once. A frame cut short
    (or one started by an STX in the garbage) swallows the bytes that follow it until its
    declared length is complete: at most ceil((12 + 64) / 32) + 1 = 4 tries of a 32-byte
    request."""
    rng = random.Random(42)
    gcs = SimGcs(robot)
    gcs.run(0.3)
    req = mavlink.MAVLink_param_request_read_message(1, 1, b"WP_RADIUS", -1)
    tries = {"oversize": [], "truncated": []}
    for k, junk in enumerate(abuse.garbage_frames(rng, 60)):
        gcs.send_raw(junk)
        m, n = abuse.request(gcs, req, "PARAM_VALUE", tries=6)
        assert m is not None and m.param_id == "WP_RADIUS", k
        kind = "truncated" if k % 2 or 0xFD in junk[2:] else "oversize"
        tries[kind].append(n)
    assert len(tries["oversize"]) >= 5 and set(tries["oversize"]) == {1}
    assert max(tries["truncated"]) <= 4 and min(tries["truncated"]) >= 1
    assert sum(n > 1 for n in tries["truncated"]) >= 10  # the cut frames did swallow requests
    _assert_serves(robot)


@pytest.mark.avr
def test_a_minute_of_random_bytes_at_115200_keeps_the_loop_and_the_stack(avr_robot):
    robot = avr_robot
    gcs = SimGcs(robot)
    gcs.run(0.3)
    idle_used = robot.stack_high_water(abuse.STACK_PAINT)
    r = abuse.flood(robot, {0: int(60 * RATE[0])}, seed=43)
    assert 60.0 <= r.sim_s <= 61.0, r.sim_s
    assert len(r.heartbeats_t) >= 58
    assert max(b - a for a, b in zip(r.heartbeats_t, r.heartbeats_t[1:])) <= 1.1
    assert r.max_cpu_load_permille < 1000  # the loop had time to spare, even flooded
    used = _assert_stack(robot)
    assert used >= idle_used
    _assert_serves(robot)
