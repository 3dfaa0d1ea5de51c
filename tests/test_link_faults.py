"""Link faults (hil.link.faults) between `sur` and the simulated robot: bytes dropped, bits
flipped, bytes duplicated and delayed. The filter does what its settings say; transfers through
1 % byte loss and 0.1 % bit flips succeed through the protocol's retries, and the CLI says how
many it needed; a hopeless link fails with a clear message and a non-zero exit; no trial ever
leaves a stored mission other than the one sent or the one before.

FIRMWARE DEFECTS this found, fixed since (the two tests marked FIRMWARE below are their tests):
1. the robot's MAVLink parser keeps a frame that lost a byte open across an idle line and
   completes it with the first bytes of the next frame, so the retry after a lost frame is
   lost too (each lost byte costs two frames);
2. the robot gives each upload item 6 requests within 1.5 s (MISSION_RETRIES 5,
   MISSION_TIMEOUT_MS 1500 from its first request). At 1 % byte loss a 50-byte item is
   lost 42 % of the time and a request 17 %, so a round succeeds about half the time and
   one item in ~65 exhausts the budget: a 30-item upload needs >= 13 rounds per item to
   succeed 99 % of the time.
Measured (20 trials, 30 items, both directions 1 % loss + 0.1 % flips, --timeout 0.3
--retries 15, seed 61): 2/20 now; 18/20 with fix 1; 20/20 with the whole patch."""

from __future__ import annotations

import re
import subprocess
import sys
from collections import Counter

import pytest

from hil.link.faults import FaultFilter, Faults, FaultyPty
from hil.link.trials import run_trials
from hil.simgcs import SimGcs, mavlink, pool_points
from sur import dialect, wpl
from sur.link import Framer

LOSSY = Faults(drop=0.01, flip=0.001)
HOPELESS = Faults(drop=0.6)
# What `--timeout 0.3 --retries 15` gives the CLI, and the robot's retry budget for a lossy
# link (parameters MIS_RETRIES, MIS_TIMEOUT; the defaults are mavlink.io's 5 and 1.5 s).
TUNED = dict(timeout_s=0.3, retries=15, robot_params={"MIS_RETRIES": 15, "MIS_TIMEOUT": 4.5})
N_TRIALS = 20
SUR = [sys.executable, "-m", "sur"]


# ---------------------------------------------------------------- the filter itself
def test_fault_filter_does_what_its_settings_say():
    f = FaultFilter(Faults(drop=0.01, flip=0.001, dup=0.002), seed=3)
    data = bytes(range(256)) * 400  # 102400 bytes
    f.push(data, 0.0)
    out = f.pull(0.0)
    c = f.counts
    assert 0.008 < c["dropped"] / len(data) < 0.012
    assert 0.0007 < c["flipped"] / len(data) < 0.0013
    assert 0.0014 < c["duplicated"] / len(data) < 0.0026
    assert len(out) == len(data) - c["dropped"] + c["duplicated"]


def test_a_flip_changes_exactly_one_bit():
    f = FaultFilter(Faults(flip=1.0), seed=4)
    f.push(bytes(1000), 0.0)
    assert all(bin(b).count("1") == 1 for b in f.pull(0.0))


def test_delayed_bytes_keep_the_line_order():
    f = FaultFilter(Faults(delay=0.1, delay_s=0.05), seed=5)
    data = bytes(range(200))
    f.push(data, 0.0)
    first = f.pull(0.0)
    assert 0 < len(first) < 200 and data.startswith(first)  # all up to the first delayed byte
    assert first + f.pull(0.049) + f.pull(0.05) == data


def test_faults_refuse_a_probability_outside_0_1():
    with pytest.raises(ValueError, match="drop"):
        Faults(drop=1.5)


# ---------------------------------------------------------------- the host's framer
def _frames():
    mav = dialect.load()
    tx = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    a = mav.MAVLink_mission_count_message(255, 190, 7, 0).pack(tx)
    b = mav.MAVLink_mission_ack_message(255, 190, 0, 0).pack(tx)
    return mav, a, b


def test_a_frame_after_one_that_lost_a_byte_is_still_found():
    mav, a, b = _frames()
    broken = a[:5] + a[6:]
    fr = Framer(mav.MAVLink(None), mav.MAVError, mav.mavlink_map)
    assert [m.get_type() for m in fr.feed(broken + b)] == ["MISSION_ACK"]
    # pymavlink's own robust parser loses it: the bad frame's length swallows b's start.
    p = mav.MAVLink(None)
    p.robust_parsing = True
    assert "MISSION_ACK" not in [m.get_type() for m in p.parse_buffer(broken + b) or []]


def test_an_unknown_message_id_does_not_swallow_the_frames_behind_it():
    mav, a, b = _frames()
    fake = bytes([0xFD, 200, 0, 0, 0, 1, 1, 0x41, 0x42, 0x43])  # id 0x434241: no such message
    fr = Framer(mav.MAVLink(None), mav.MAVError, mav.mavlink_map)
    assert [m.get_type() for m in fr.feed(fake + a + b)] == ["MISSION_COUNT", "MISSION_ACK"]


# ---------------------------------------------------------------- the robot's parser
def test_a_frame_that_lost_a_byte_does_not_swallow_the_retry(robot):
    """FIRMWARE DEFECT 1 (fixed: link.c drops a frame open for LINK_GAP_MS): a ground station resends after silence; the robot must not
    complete the broken frame with the resend's bytes after the line was idle (250 ms here,
    the protocol's item timeout: a frame's own bytes come back to back)."""
    gcs = SimGcs(robot)
    gcs.run(0.3)
    req = mavlink.MAVLink_mission_request_list_message(1, 1, 0).pack(gcs.tx)
    answered = 0
    for cut in range(1, len(req) - 1):
        gcs.drain()
        gcs.send_raw(req[:cut] + req[cut + 1:])  # one byte lost on the wire
        gcs.run(0.25)
        gcs.send_raw(req)  # the retry
        answered += gcs.recv("MISSION_COUNT", timeout_s=0.1) is not None
        gcs.send_raw(bytes(80))  # whatever happened, leave the parser idle
        gcs.run(0.05)
    assert answered == len(req) - 2


# ---------------------------------------------------------------- transfers through faults
def _summary(trials):
    return Counter((t.ok, t.stored, t.error[:70] if t.error else None) for t in trials)


@pytest.mark.native
def test_no_trial_commits_a_mission_other_than_the_one_sent(native_robot):
    trials = run_trials(native_robot, N_TRIALS, LOSSY, LOSSY, seed=60)
    assert all(t.stored in ("new", "old") for t in trials), _summary(trials)
    assert all(t.stored == "new" for t in trials if t.uploaded), _summary(trials)
    assert all(t.ok or t.exit_code in (5, 6) for t in trials), _summary(trials)  # a clear failure
    assert sum(t.retries for t in trials) > N_TRIALS, _summary(trials)  # the faults did bite
    assert any(t.stored == "new" for t in trials)


@pytest.mark.native
def test_transfers_through_1pct_loss_and_bit_flips_succeed_through_retries(native_robot):
    """FIRMWARE DEFECTS 1 and 2 (fixed: the gap, and the retry budget as parameters that a
    lossy link raises: MIS_RETRIES 15, MIS_TIMEOUT 4.5 s): see the module docstring."""
    trials = run_trials(native_robot, N_TRIALS, LOSSY, LOSSY, seed=61, **TUNED)
    assert sum(t.ok for t in trials) == N_TRIALS, _summary(trials)


@pytest.mark.native
def test_robot_to_host_faults_alone_are_absorbed_by_the_host(native_robot):
    """The host's side of the same link: 1 % loss and 0.1 % flips on what the robot sends."""
    trials = run_trials(native_robot, N_TRIALS, None, LOSSY, seed=62, **TUNED)
    assert sum(t.ok for t in trials) == N_TRIALS, _summary(trials)
    assert sum(t.retries for t in trials) > N_TRIALS


@pytest.mark.native
def test_a_hopeless_link_fails_with_a_clear_message(native_robot):
    trials = run_trials(native_robot, 3, HOPELESS, HOPELESS, seed=63)
    assert not any(t.ok for t in trials)
    assert all(t.stored in ("new", "old") for t in trials)
    for t in trials:
        assert t.exit_code in (5, 6), t
        assert re.search(r"timeout: no \w+|rejected the mission", t.error), t.error


# ---------------------------------------------------------------- the CLI
def _cli(port, *args, timeout=120):
    return subprocess.run([*SUR, *args, "--port", port], capture_output=True, text=True, timeout=timeout)


@pytest.mark.native
def test_cli_reports_its_retries_through_a_lossy_link_and_fails_clearly_on_a_hopeless_one(native_robot, tmp_path):
    f = tmp_path / "m.waypoints"
    wpl.write(f, wpl.waypoints(pool_points(30, seed=64)))
    with FaultyPty(native_robot) as port:  # clean: no retries
        r = _cli(port, "upload", str(f))
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().endswith("(0 retries)"), r.stdout
    with FaultyPty(native_robot, down=LOSSY, seed=65) as port:
        r = _cli(port, "upload", str(f), "--timeout", "0.3", "--retries", "15")
        d = _cli(port, "download", "-o", str(tmp_path / "back.waypoints"), "--timeout", "0.3", "--retries", "15")
    assert r.returncode == 0, r.stderr
    assert re.search(r"^uploaded 30 items to system 1 on \S+ \((\d+) retr(y|ies)\)$", r.stdout.strip()), r.stdout
    assert d.returncode == 0, d.stderr
    assert re.search(r"\((\d+) retr(y|ies)\)$", d.stdout.strip()), d.stdout
    assert all(a.same_as(b) for a, b in zip(wpl.read(f), wpl.read(tmp_path / "back.waypoints")))
    with FaultyPty(native_robot, up=HOPELESS, down=HOPELESS, seed=66) as port:
        r = _cli(port, "upload", str(f), "--timeout", "0.3", "--retries", "3")
    assert r.returncode in (5, 6), (r.returncode, r.stderr)
    assert r.stderr.startswith("sur: ") and ("timeout" in r.stderr or "rejected" in r.stderr), r.stderr
    assert "Traceback" not in r.stderr
