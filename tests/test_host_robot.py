"""`sur arm / disarm / start / stop / monitor` against the simulated robot (native build and the
real AVR image in simavr) on a pty, paced to the wall clock, the way a person runs them."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time

import pytest

from sur import dialect, monitor
from sur.cli import main
from sur.link import Link

MAV = dialect.load()
SUR = [sys.executable, "-m", "sur"]


def run_sur(*args, timeout=30):
    return subprocess.run([*SUR, *args], capture_output=True, text=True, timeout=timeout)


def armed(port) -> bool:
    """Whether the robot's next HEARTBEAT says armed (read with a link that sends nothing)."""
    with Link(port, reset=False) as link:
        hb = link.wait_heartbeat(3.0)
        assert link.bytes_out == 0
        return bool(hb.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)


def test_arm_disarm_and_start_refused_without_a_mission(live_robot):
    robot, port = live_robot
    assert armed(port) is False
    r = run_sur("start", "--port", port)  # disarmed, no mission
    assert (r.returncode, r.stdout) == (7, "")
    assert r.stderr.startswith("sur: robot refused MAV_CMD_MISSION_START: MAV_RESULT_DENIED")
    r = run_sur("arm", "--port", port)
    assert (r.returncode, r.stdout, r.stderr) == (0, "MAV_CMD_COMPONENT_ARM_DISARM: MAV_RESULT_ACCEPTED\n", "")
    assert armed(port) is True  # the attach did not reset it: still armed a port-open later
    r = run_sur("start", "--port", port)  # armed, but no mission stored
    assert r.returncode == 7 and "MAV_RESULT_DENIED" in r.stderr
    r = run_sur("stop", "--port", port)  # not swimming: nothing to hold
    assert r.returncode == 7 and "robot refused MAV_CMD_DO_PAUSE_CONTINUE: MAV_RESULT_DENIED" in r.stderr
    assert armed(port) is True
    r = run_sur("stop", "--disarm", "--port", port)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[-1] == "MAV_CMD_COMPONENT_ARM_DISARM: MAV_RESULT_ACCEPTED"
    assert armed(port) is False


def test_monitor_records_a_tlog_that_pymavlink_reads_back(live_robot, tmp_path):
    robot, port = live_robot
    tlog = tmp_path / "run.tlog"
    t0 = time.time()
    r = run_sur("monitor", "--port", port, "--duration", "3.2", "--tlog", str(tlog))
    t1 = time.time()
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()  # not a tty: one line a second, and one at the end
    assert len(lines) == 5
    assert all(" | " in line for line in lines)
    assert "mode IDLE disarmed" in lines[-1] and "wp 0 of 0 (NO_MISSION)" in lines[-1]
    assert "avoid CLEAR" in lines[-1]
    recorded = int(r.stderr.split()[1])  # "sur: N packets recorded to FILE"
    assert r.stderr == f"sur: {recorded} packets recorded to {tlog}\n"
    # The file through pymavlink's own tlog reader with the project dialect (in a fresh process:
    # mavutil switches a module-global dialect).
    reader = (
        "import json, os, sys\n"
        "os.environ['MAVLINK20'] = '1'\n"
        "from sur import dialect\n"
        "mod = dialect.load()\n"
        "import pymavlink.dialects.v20 as v20\n"
        "sys.modules['pymavlink.dialects.v20.sur_mavlink'] = mod\n"
        "v20.sur_mavlink = mod\n"
        "from pymavlink import mavutil\n"
        "m = mavutil.mavlink_connection(sys.argv[1], dialect='sur_mavlink')\n"
        "out = []\n"
        "while (msg := m.recv_match()) is not None:\n"
        "    out.append([msg.get_type(), msg._timestamp, msg.get_srcSystem()])\n"
        "print(json.dumps(out))\n")
    p = subprocess.run([sys.executable, "-c", reader, str(tlog)], capture_output=True, text=True, timeout=30)
    assert p.returncode == 0, p.stderr
    msgs = json.loads(p.stdout)
    assert len(msgs) == recorded
    kinds = [k for k, _, _ in msgs]
    # 1 Hz each for 3.2 s: 3 or 4 of each; on a loaded machine 2 (the simulation slowed), or 5
    # (it fell behind the wall clock before the window and caught up inside it)
    for kind in ("HEARTBEAT", "SUR_STATUS", "MISSION_CURRENT"):
        assert 2 <= kinds.count(kind) <= 5, (kind, kinds)
    assert "BAD_DATA" not in kinds and {s for _, _, s in msgs} == {1}
    stamps = [t for _, t, _ in msgs]
    assert stamps == sorted(stamps) and t0 <= stamps[0] and stamps[-1] <= t1


def test_monitor_sends_nothing(live_robot):
    robot, port = live_robot
    seen = []
    with Link(port, reset=False) as link:
        state = monitor.MonitorState(link.dialect)
        monitor.watch(link, state, duration_s=2.2, refresh_s=1.0, on_refresh=lambda st, now: seen.append(st.packets))
        assert link.bytes_out == 0
        assert (link.target_system, link.target_component) == (1, 1)
    assert len(seen) == 4 and seen[-1] == state.packets >= 3  # refreshes at 0, 1, 2 s and the end
    assert state.counts["HEARTBEAT"] >= 1 and state.counts["SUR_STATUS"] >= 1
    assert state.mode(0.0).startswith("IDLE disarmed")


def _arm_in_process(capsys, port):
    rc = main(["arm", "--port", port])
    out, err = capsys.readouterr()
    return rc, out, err


def test_a_robot_that_boots_as_the_port_opens_is_reported(robot, capsys, monkeypatch):
    # A pty has no DTR, so pretend it is a real serial device; the robot was just powered
    # (time_boot_ms near 0 when the port opens), as a Mega is right after a DTR reset.
    port = robot.open_pty(0)
    robot.start(pace=1.0)
    try:
        rc, out, err = _arm_in_process(capsys, port)
        assert rc == 0 and out == "MAV_CMD_COMPONENT_ARM_DISARM: MAV_RESULT_ACCEPTED\n"
        assert err == ""  # a pty: DTR does not apply, nothing to say
        monkeypatch.setattr("sur.link.dtr_applies", lambda url: True)
        robot.stop()
        robot.reset()  # the robot boots again ...
        robot.start(pace=1.0)  # ... and the port opens straight away
        rc, out, err = _arm_in_process(capsys, port)
        assert rc == 0
        # up at most a few tenths of a second when the port opened (or booted just after)
        assert re.match(r"sur: warning: the robot rebooted when the port opened \((it had been up 0\.\d s"
                        r"|it booted \d\.\d s after the port opened); reset cause: ", err), err
        assert err.count("\n") == 1
    finally:
        robot.stop()


def test_a_robot_that_kept_running_is_not_reported(robot, capsys, monkeypatch):
    port = robot.open_pty(0)
    robot.run_seconds(2.5)  # up 2.5 s of its own time before anybody opens the port
    robot.start(pace=1.0)
    try:
        monkeypatch.setattr("sur.link.dtr_applies", lambda url: True)
        infos = []
        real = Link.boot_info
        monkeypatch.setattr(Link, "boot_info", lambda self, wait_s=0.0: infos.append(real(self, wait_s)) or infos[-1])
        rc, out, err = _arm_in_process(capsys, port)
        assert (rc, err) == (0, "")
        # the check ran, on the robot's own uptime: 2.5 s and the little it ran paced since
        assert infos and infos[0] is not None
        assert 1.5 < infos[0].uptime_at_open_s < 5.0 and not infos[0].fresh
    finally:
        robot.stop()
