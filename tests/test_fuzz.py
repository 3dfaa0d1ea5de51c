"""Coverage-guided fuzzing of the native core (libFuzzer + ASan + UBSan, tests/fuzz/): each
harness runs 10 s on its corpus (seeded from recorded traffic) and must find no crash; every
committed regression input (tests/fuzz/regressions/<harness>/) replays through the plain
native build and leaves a robot that still answers. Longer campaigns: `make fuzz FUZZ_S=N`."""

from __future__ import annotations

import struct
import sys
from collections import Counter
from pathlib import Path

import pytest

from hil import fuzz_build, fuzz_campaign
from hil.fuzz_replay import Replayer, encode_framed, encode_raw
from hil.simgcs import mavlink

REPO = Path(__file__).resolve().parent.parent
REGRESSIONS = REPO / "tests" / "fuzz" / "regressions"
BUDGET_S = 10
# Edges covered after 10 s from the seeds, measured at 600 / 242 / 184 (host / camera / imu)
# before the port lost its coverage instrumentation; now (core only, from fresh seeds) 755 /
# 466 / 351 / 316 (host / camera / imu / ms5837). The floors are well under that, so a
# harness that stopped reaching the protocol fails.
MIN_COV = {"host": 450, "camera": 250, "imu": 180, "ms5837": 180}

sys.path.insert(0, str(REPO / "tools"))
import fuzz_seeds  # noqa: E402


def _types(data: bytes) -> Counter:
    p = mavlink.MAVLink(None)
    p.robust_parsing = True
    return Counter(m.get_type() for m in p.parse_buffer(bytes(data)) or [])


@pytest.mark.fuzz
@pytest.mark.parametrize("harness", list(fuzz_build.HARNESSES))
def test_fuzz_harness_finds_no_crash_in_its_budget(harness):
    r = fuzz_campaign.run_harness(harness, BUDGET_S, REPO / "build" / "fuzz")
    assert r.crashes == [], f"{harness}: crash inputs in build/fuzz/crashes/{harness}/: {r.crashes}"
    assert r.exit_code == 0
    # It really ran (corpus replayed, then new inputs); how fast depends on the machine: the
    # rates are measured by `make fuzz`, not asserted (the imu harness ran 1796 in 10 s once,
    # on a busy 2-core machine: each input boots the core and runs it in simulated time).
    assert r.executions >= 200 and r.cov > 0 and r.corpus > 0, r
    assert r.cov >= MIN_COV[harness], r


@pytest.mark.native
@pytest.mark.parametrize("encode", [encode_raw, encode_framed], ids=["raw", "framed"])
def test_seed_inputs_are_the_recorded_protocol(encode):
    """A seed replayed the harness's way is the session it was recorded from: an upload of 10
    items is requested item by item and accepted, then served back."""
    sends = fuzz_seeds.host_sessions()["upload_download"]
    r = Replayer()
    r.replay(0, encode(sends))
    got = _types(r.sent)
    assert got["MISSION_REQUEST_INT"] == 10
    assert got["MISSION_COUNT"] == 1 and got["MISSION_ITEM_INT"] == 10
    assert got["MISSION_ACK"] == 1
    p = mavlink.MAVLink(None)
    p.robust_parsing = True
    acks = [m for m in p.parse_buffer(bytes(r.sent)) if m.get_type() == "MISSION_ACK"]
    assert all(a.type == mavlink.MAV_MISSION_ACCEPTED for a in acks)


def _regressions():
    return sorted(p for p in REGRESSIONS.glob("*/*") if p.is_file())


def test_there_are_regression_inputs_for_every_harness():
    have = {p.parent.name for p in _regressions()}
    assert have == set(fuzz_build.HARNESSES)


@pytest.mark.native
@pytest.mark.parametrize("path", _regressions(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_regression_input_replays_and_the_robot_still_answers(path):
    r = Replayer()
    uart = fuzz_build.HARNESSES[path.parent.name]
    r.replay(uart, path.read_bytes())
    # The input's own run ends with 2 s of quiet (its byte 0 asks for the long budget; the
    # MS5837 harness's 0.3 s): the robot kept its 1 Hz heartbeat on USART0.
    host_out = r.sent if uart == 0 else None
    r.sent = bytearray()
    r._run(0, 1_100_000)
    assert _types(r.sent)["HEARTBEAT"] >= 1
    if host_out is not None:
        assert _types(host_out)["HEARTBEAT"] >= 2


def _pressures(sent: bytes) -> list[float]:
    p = mavlink.MAVLink(None)
    p.robust_parsing = True
    return [m.press_abs for m in p.parse_buffer(bytes(sent)) or [] if m.get_type() == "SCALED_PRESSURE"]


@pytest.mark.native
def test_ms5837_scripts_drive_the_driver_as_the_sensor_would():
    """The TWI script stands in for the sensor: the datasheet's PROM and conversions give the
    datasheet's pressure on the host link; a PROM with a wrong CRC-4, or a conversion read
    too early, give none."""
    from hil.sensors.ms5837 import compensate
    good, bad_crc, early, _gone = fuzz_seeds.ms5837_scripts()
    r = Replayer()
    r.replay(None, good)
    got = _pressures(r.sent)
    # SCALED_PRESSURE goes out at 1 Hz with the reading of that moment: one of the script's
    # conversions (each a little different), compensated as the datasheet says
    want = [compensate(*fuzz_seeds.ms5837_sample(k))[1] / 10 for k in range(fuzz_seeds.MS5837_SAMPLES)]
    assert got and min(abs(got[0] - w) for w in want) <= 0.05, (got, want)
    assert abs(got[0] - want[0]) >= 0.15  # not the model's datasheet value: the script's
    for script in (bad_crc, early):
        r.replay(None, script)
        assert all(p == 0.0 for p in _pressures(r.sent)), _pressures(r.sent)


@pytest.mark.native
def test_framed_signed_records_are_obeyed_and_replays_refused():
    """FRAMED mode signs records with the key its SETUP_SIGNING sent: a signed PARAM_SET is
    obeyed, the same record replayed (bit 4) and an unsigned one are not."""
    from hil.fuzz_replay import MSGIDS, SETUP_SIGNING
    key = bytes(range(1, 33))
    ts0 = 10**12
    setup = struct.pack("<QBB", ts0, 1, 1) + key
    sel_setup = MSGIDS.index(SETUP_SIGNING)
    sel_set = MSGIDS.index(23)

    def param_set(value: float) -> bytes:
        return struct.pack("<fBB16sB", value, 1, 1, b"CRUISE_SPD".ljust(16, b"\0"), 9)

    def rec(ctl: int, sel: int, payload: bytes) -> bytes:
        return bytes([ctl, sel, len(payload)]) + payload

    def cruise_after(*records: bytes) -> list[float]:
        r = Replayer()
        r.replay(0, bytes([1 | 2]) + b"".join(records))
        p = mavlink.MAVLink(None)
        p.robust_parsing = True
        return [round(m.param_value, 3) for m in p.parse_buffer(bytes(r.sent)) or []
                if m.get_type() == "PARAM_VALUE" and m.param_id == "CRUISE_SPD"]

    wait = 5  # 100 ms after the record: the key is programmed, the answer sent
    assert cruise_after(rec(6, sel_setup, setup), rec(wait | 0x08, sel_set, param_set(0.21))) == [0.21]
    assert cruise_after(rec(6, sel_setup, setup), rec(wait, sel_set, param_set(0.21))) == []
    assert cruise_after(rec(6, sel_setup, setup), rec(wait | 0x08, sel_set, param_set(0.21)),
                        rec(wait | 0x18, sel_set, param_set(0.23))) == [0.21]
