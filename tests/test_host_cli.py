"""The host tool `sur` on bad input and unhelpful robots, and its exact item encoding.

Mission *success* is tested against the real firmware (native build and simavr) elsewhere.
Here the far end is either nothing (`loop://`, a missing port) or a scripted pty peer that
only ever fails the protocol in one chosen way (silent, rejecting, stalling), so each test
shows one failure: its exit code, the message on stderr naming the cause, and that nothing
was written (no output file, the robot's port untouched when the input is bad).
"""

from __future__ import annotations

import math
import os
import select
import subprocess
import sys
import threading
import time
import tty
from pathlib import Path

import pytest

from sur import dialect, mission, wpl
from sur.cli import main
from sur.errors import InputFileError, LinkTimeout, MissionRejected, SurError
from sur.link import Link
from sur.wpl import MissionItem

REPO = Path(__file__).resolve().parents[1]
MAV = dialect.load()

GOOD = ("QGC WPL 110\n"
        "0\t0\t1\t16\t0\t0\t0\t0\t0.5\t0.25\t0.3\t1\n"
        "1\t0\t1\t16\t0\t0\t0\t0\t2.5\t1.5\t0.3\t1\n"
        "2\t0\t1\t16\t0\t0\t0\t0\t0.0\t0.0\t0.1\t1\n")


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def write(tmp_path, text, name="m.waypoints"):
    p = tmp_path / name
    p.write_text(text)
    return p


# ---------------------------------------------------------------------- a scripted peer on a pty
class Peer(threading.Thread):
    """A MAVLink node (system 1, component 1, MAV_TYPE_SUBMARINE) on the master side of a pty.

    It records every message the host sends and answers through ``script``: a dict from a
    message type to a function(msg) returning the messages to send back. With ``heartbeat``
    it sends HEARTBEAT every ``hb_period_s``. It never completes a mission transfer.
    """

    def __init__(self, script=None, heartbeat=True, hb_period_s=0.1):
        super().__init__(daemon=True)
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.path = os.ttyname(self.slave)
        self.mav = MAV.MAVLink(None, srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True
        self.script = script or {}
        self.heartbeat = heartbeat
        self.hb_period_s = hb_period_s
        self.received = []
        self.rx_bytes = 0
        self._halt = threading.Event()

    def send(self, msg):
        os.write(self.master, msg.pack(self.mav))
        self.mav.seq = (self.mav.seq + 1) % 256

    def types(self):
        return [m.get_type() for m in self.received]

    def run(self):
        next_hb = 0.0
        while not self._halt.is_set():
            now = time.monotonic()
            if self.heartbeat and now >= next_hb:
                self.send(MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_SUBMARINE, MAV.MAV_AUTOPILOT_GENERIC,
                                                        0, 0, MAV.MAV_STATE_STANDBY, 3))
                next_hb = now + self.hb_period_s
            r, _, _ = select.select([self.master], [], [], 0.01)
            if not r:
                continue
            data = os.read(self.master, 4096)
            self.rx_bytes += len(data)
            for m in self.mav.parse_buffer(data) or []:
                if m.get_type() == "BAD_DATA":
                    continue
                self.received.append(m)
                for reply in self.script.get(m.get_type(), lambda m: [])(m):
                    self.send(reply)

    def close(self):
        self._halt.set()
        self.join(2)
        os.close(self.master)
        os.close(self.slave)


@pytest.fixture
def peer_factory():
    peers = []

    def make(**kw):
        p = Peer(**kw)
        p.start()
        peers.append(p)
        return p

    yield make
    for p in peers:
        p.close()


def ack(result):
    return lambda m: [MAV.MAVLink_mission_ack_message(255, 190, result, MAV.MAV_MISSION_TYPE_MISSION)]


# ---------------------------------------------------------------------- malformed mission files
@pytest.mark.parametrize("text, cause", [
    ("QGC WPL 100\n0\t0\t1\t16\t0\t0\t0\t0\t0.5\t0.25\t0.3\t1\n",
     ":1: expected the header 'QGC WPL 110', found 'QGC WPL 100'"),
    ("", ": empty file, expected the header 'QGC WPL 110'"),
    (GOOD + "3\t0\t1\t16\t0\t0\t0\t0.5\t0.25\t0.3\t1\n", ":5: expected 12 fields, found 11"),
    (GOOD.replace("2.5", "2,5"), ":3: not a number: could not convert string to float: '2,5'"),
    (GOOD.replace("0.5\t0.25", "nan\t0.25"), ":2: x is nan, must be a finite number of metres"),
    (GOOD.replace("1.5\t0.3", "1.5\tinf"), ":3: z is inf, must be a finite number of metres"),
    (GOOD.replace("2\t0\t1", "3\t0\t1"), ":4: item index 3, expected 2"),
])
def test_upload_malformed_file_exits_3_names_line_and_never_touches_the_port(capsys, tmp_path, peer_factory,
                                                                            text, cause):
    robot = peer_factory()
    f = write(tmp_path, text)
    rc, out, err = run(capsys, "upload", str(f), "--port", robot.path, "--timeout", "0.2")
    assert rc == 3
    assert err == f"sur: {f}{cause}\n"
    assert out == ""
    time.sleep(0.05)
    assert robot.rx_bytes == 0  # the file is checked before the port is opened: nothing sent


def test_upload_missing_mission_file_exits_3(capsys, tmp_path):
    rc, _, err = run(capsys, "upload", str(tmp_path / "nope.txt"), "--port", "loop://")
    assert rc == 3
    assert err == f"sur: {tmp_path / 'nope.txt'}: no such file\n"


# ---------------------------------------------------------------------- ports and silent robots
@pytest.mark.parametrize("cmd", [["upload", "MISSION"], ["download", "-o", "OUT"], ["clear"]])
def test_missing_port_exits_4_no_such_port(capsys, tmp_path, cmd):
    f = write(tmp_path, GOOD)
    argv = [str(f) if a == "MISSION" else str(tmp_path / "out.txt") if a == "OUT" else a for a in cmd]
    rc, out, err = run(capsys, *argv, "--port", "/dev/ttyDOESNOTEXIST")
    assert rc == 4
    assert err == "sur: cannot open /dev/ttyDOESNOTEXIST: no such port\n"
    assert sorted(os.listdir(tmp_path)) == ["m.waypoints"]


@pytest.mark.parametrize("cmd", [["upload", "MISSION"], ["download", "-o", "OUT"], ["clear"]])
def test_robot_that_never_answers_times_out_on_heartbeat_within_bound(capsys, tmp_path, cmd):
    # loop:// echoes what we send: the echo comes from our own system id and must not count.
    f = write(tmp_path, GOOD)
    argv = [str(f) if a == "MISSION" else str(tmp_path / "out.txt") if a == "OUT" else a for a in cmd]
    t0 = time.monotonic()
    rc, out, err = run(capsys, *argv, "--port", "loop://", "--timeout", "0.2")
    elapsed = time.monotonic() - t0
    assert rc == 5
    assert "timeout: no HEARTBEAT from the robot within 1.2 s" in err  # (5 retries + 1) x --timeout
    assert err.startswith("sur: loop://: ")
    assert 1.15 <= elapsed < 2.5
    assert sorted(os.listdir(tmp_path)) == ["m.waypoints"]


def test_python_dash_m_sur_reports_missing_port_on_stderr_with_exit_4(tmp_path):
    f = write(tmp_path, GOOD)
    env = dict(os.environ, PYTHONPATH=str(REPO / "host"))
    r = subprocess.run([sys.executable, "-m", "sur", "upload", str(f), "--port", "/dev/ttyDOESNOTEXIST"],
                       capture_output=True, text=True, env=env, timeout=30)
    assert r.returncode == 4
    assert r.stderr == "sur: cannot open /dev/ttyDOESNOTEXIST: no such port\n"
    assert r.stdout == ""


def test_bad_option_value_is_a_usage_error_exit_2(capsys, tmp_path):
    f = write(tmp_path, GOOD)
    rc, _, err = run(capsys, "upload", str(f), "--port", "loop://", "--timeout", "-1")
    assert rc == 2
    assert "--timeout: must be a positive number of seconds, got -1" in err


# ---------------------------------------------------------------------- robots that fail the protocol
def test_upload_to_heartbeat_only_robot_resends_count_then_times_out(capsys, tmp_path, peer_factory):
    robot = peer_factory()  # heartbeats, but ignores the mission protocol
    f = write(tmp_path, GOOD)
    t0 = time.monotonic()
    rc, out, err = run(capsys, "upload", str(f), "--port", robot.path, "--timeout", "0.15", "--retries", "2")
    elapsed = time.monotonic() - t0
    assert rc == 5
    assert "timeout: no MISSION_REQUEST_INT for item 0 from the robot after 3 tries of 0.15 s" in err
    time.sleep(0.05)
    counts = [m for m in robot.received if m.get_type() == "MISSION_COUNT"]
    assert len(counts) == 3  # 1 + --retries
    assert {(m.count, m.target_system, m.target_component, m.mission_type) for m in counts} == {(3, 1, 1, 0)}
    assert robot.types()[-1] == "MISSION_ACK"  # the host cancels so the robot can stop waiting
    assert robot.received[-1].type == MAV.MAV_MISSION_OPERATION_CANCELLED
    assert 0.45 <= elapsed < 1.5  # 3 x 0.15 s after the first heartbeat


def test_upload_rejected_at_count_names_the_result(capsys, tmp_path, peer_factory):
    robot = peer_factory(script={"MISSION_COUNT": ack(MAV.MAV_MISSION_NO_SPACE)})
    f = write(tmp_path, GOOD)
    rc, out, err = run(capsys, "upload", str(f), "--port", robot.path, "--timeout", "0.3")
    assert rc == 6
    assert err.startswith("sur: robot rejected the mission: MAV_MISSION_NO_SPACE (")
    assert " at item" not in err
    assert robot.types().count("MISSION_COUNT") == 1


def test_upload_rejected_item_names_result_and_seq(capsys, tmp_path, peer_factory):
    # Requests items 0 and 1, then rejects item 1 with INVALID_PARAM5_X (x out of the pool).
    def on_item(m):
        if m.seq == 0:
            return [MAV.MAVLink_mission_request_int_message(255, 190, 1, 0)]
        return ack(MAV.MAV_MISSION_INVALID_PARAM5_X)(m)

    robot = peer_factory(script={
        "MISSION_COUNT": lambda m: [MAV.MAVLink_mission_request_int_message(255, 190, 0, 0)],
        "MISSION_ITEM_INT": on_item})
    f = write(tmp_path, GOOD)
    rc, out, err = run(capsys, "upload", str(f), "--port", robot.path, "--timeout", "0.3")
    assert rc == 6
    assert "sur: robot rejected the mission: MAV_MISSION_INVALID_PARAM5_X at item 1" in err
    items = [m for m in robot.received if m.get_type() == "MISSION_ITEM_INT"]
    assert [(m.seq, m.x, m.y, round(m.z, 6), m.frame, m.command) for m in items] == [
        (0, 5000, 2500, 0.3, 1, 16), (1, 25000, 15000, 0.3, 1, 16)]


def test_download_stalled_after_count_writes_nothing_and_keeps_old_file(capsys, tmp_path, peer_factory):
    robot = peer_factory(script={
        "MISSION_REQUEST_LIST": lambda m: [MAV.MAVLink_mission_count_message(255, 190, 3, 0)]})
    out_file = tmp_path / "out.waypoints"
    out_file.write_text("old\n")
    rc, out, err = run(capsys, "download", "--port", robot.path, "-o", str(out_file),
                       "--timeout", "0.1", "--retries", "3")
    assert rc == 5
    assert "timeout: no MISSION_ITEM_INT for item 0 from the robot after 4 tries of 0.1 s" in err
    assert out_file.read_text() == "old\n"
    assert sorted(os.listdir(tmp_path)) == ["out.waypoints"]  # no temporary file left behind
    time.sleep(0.05)
    reqs = [m.seq for m in robot.received if m.get_type() == "MISSION_REQUEST_INT"]
    assert reqs == [0, 0, 0, 0]


def test_download_silent_robot_writes_no_file(capsys, tmp_path, peer_factory):
    robot = peer_factory()
    out_file = tmp_path / "out.waypoints"
    rc, out, err = run(capsys, "download", "--port", robot.path, "-o", str(out_file), "--timeout", "0.1",
                       "--retries", "1")
    assert rc == 5
    assert "no MISSION_COUNT from the robot after 2 tries" in err
    assert not out_file.exists()
    assert os.listdir(tmp_path) == []


def test_download_into_missing_folder_fails_before_opening_the_port(capsys, tmp_path, peer_factory):
    robot = peer_factory()
    rc, out, err = run(capsys, "download", "--port", robot.path, "-o", str(tmp_path / "no" / "m.txt"))
    assert rc == 2
    assert err == f"sur: {tmp_path / 'no' / 'm.txt'}: cannot write: no such folder {tmp_path / 'no'}\n"
    time.sleep(0.05)
    assert robot.rx_bytes == 0


@pytest.mark.parametrize("where, cause", [
    ("DIR", ": cannot write: it is a folder (give a file name, e.g. DIR/mission.waypoints)"),
    ("FILE/m.waypoints", ": cannot write: no such folder FILE"),  # the 'folder' is a file
    ("/proc/m.waypoints", ": cannot write in /proc: "),  # nobody creates files there, not even root
])
def test_download_to_an_unusable_output_exits_2_before_any_transfer(capsys, tmp_path, peer_factory, where, cause):
    robot = peer_factory()
    (tmp_path / "f").write_text("x")
    sub = {"DIR": str(tmp_path), "FILE": str(tmp_path / "f")}
    path = where.replace("DIR", sub["DIR"]).replace("FILE", sub["FILE"])
    rc, out, err = run(capsys, "download", "--port", robot.path, "-o", path)
    assert rc == 2
    assert err.startswith(f"sur: {path}" + cause.replace("DIR", sub["DIR"]).replace("FILE", sub["FILE"]))
    assert out == ""
    time.sleep(0.05)
    assert robot.rx_bytes == 0  # the port was never written: no transfer started
    assert sorted(os.listdir(tmp_path)) == ["f"]  # no probe or temporary file left


def test_clear_refused_names_the_result(capsys, peer_factory):
    robot = peer_factory(script={"MISSION_CLEAR_ALL": ack(MAV.MAV_MISSION_DENIED)})
    rc, out, err = run(capsys, "clear", "--port", robot.path, "--timeout", "0.3")
    assert rc == 6
    assert err.startswith("sur: robot rejected the clear: MAV_MISSION_DENIED")


# ---------------------------------------------------------------------- the link
def test_link_ignores_its_own_echo_and_takes_the_robot_as_target():
    with Link("loop://") as link:
        link.send(MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_SUBMARINE, 0, 0, 0, 0, 3))
        with pytest.raises(LinkTimeout):
            link.wait_heartbeat(0.1)  # our own (echoed) heartbeat is not the robot's
        robot = MAV.MAVLink(None, srcSystem=7, srcComponent=42)
        link.ser.write(MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_GCS, 0, 0, 0, 0, 3).pack(robot))
        link.ser.write(MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_SUBMARINE, 0, 0, 0, 0, 3).pack(robot))
        hb = link.wait_heartbeat(0.5)  # the GCS-type heartbeat is skipped
        assert (hb.type, link.target_system, link.target_component) == (MAV.MAV_TYPE_SUBMARINE, 7, 42)
        # a message addressed to another ground station is not for us
        link.ser.write(MAV.MAVLink_mission_ack_message(254, 190, 0, 0).pack(robot))
        assert link.recv("MISSION_ACK", 0.1) is None
        link.ser.write(MAV.MAVLink_mission_ack_message(255, 190, 0, 0).pack(robot))
        assert link.recv("MISSION_ACK", 0.5).target_system == 255


def test_link_from_serial_wraps_an_open_port_and_closes_it():
    import serial
    ser = serial.serial_for_url("loop://", timeout=0.02)
    link = Link.from_serial(ser, name="loop")
    assert link.name == "loop"
    link.close()
    assert not ser.is_open


# ---------------------------------------------------------------------- wpl and item encoding
def _items():
    return [MissionItem(0.0, 0.0, 0.3),
            MissionItem(2.5, 1.5, 0.3, param1=2.0, param2=0.15),
            MissionItem(-1.2345, 2999.9999, 0.6, param4=math.nan),
            MissionItem(0.0001, -0.0001, 0.05, autocontinue=0, current=1)]


def test_wpl_round_trip_text_and_values(tmp_path):
    items = _items()
    p = tmp_path / "m.waypoints"
    wpl.write(p, items)
    text = p.read_text()
    assert text.splitlines()[0] == "QGC WPL 110"
    assert text.splitlines()[3] == "2\t0\t1\t16\t0.0\t0.0\t0.0\tnan\t-1.2345\t2999.9999\t0.6\t1"
    back = wpl.read(p)
    assert len(back) == 4 and all(a.same_as(b) for a, b in zip(items, back))
    assert wpl.dumps(back) == text


def _through_the_wire(item, seq=0):
    msg = mission.encode_item(MAV, item, seq, 1, 1)
    peer = MAV.MAVLink(None, srcSystem=255, srcComponent=190)
    got = MAV.MAVLink(None).parse_buffer(msg.pack(peer))
    assert len(got) == 1
    return msg, mission.decode_item(MAV, got[0])


def test_mission_item_int_encoding_is_exact_for_4_decimal_coordinates():
    msg, back = _through_the_wire(MissionItem(1.2345, -2.0001, 0.3))
    assert (msg.x, msg.y) == (12345, -20001)  # int32 units of 1e-4 m
    assert (back.x, back.y, back.z) == (1.2345, -2.0001, 0.3)  # float32 z shown as its shortest decimal
    # every 4-decimal value on a pool-sized grid, and depths with up to 6 significant digits
    for k in range(-30000, 30001, 7):
        x = float(f"{k / 1e4:.4f}")
        z = float(f"{abs(k) / 1e5:.5f}")
        _, back = _through_the_wire(MissionItem(x, -x, z, param1=2.5, param2=0.15))
        assert (back.x, back.y, back.z, back.param1, back.param2) == (x, -x, z, 2.5, 0.15), k
    for it in _items():
        _, back = _through_the_wire(it)
        assert back.same_as(it)


def test_encoding_rounds_to_the_field_and_rejects_what_does_not_fit():
    msg, back = _through_the_wire(MissionItem(1.23456, 0.00004, 0.1))
    assert (msg.x, msg.y, back.x, back.y) == (12346, 0, 1.2346, 0.0)
    with pytest.raises(InputFileError, match="item 5: x = 300000.0 does not fit MISSION_ITEM_INT"):
        mission.encode_item(MAV, MissionItem(300000.0, 0.0, 0.0), 5, 1, 1)
    with pytest.raises(InputFileError, match="item 0: y is nan"):
        mission.encode_item(MAV, MissionItem(0.0, math.nan, 0.0), 0, 1, 1)


# ---------------------------------------------------------------------- the dialect module
def test_dialect_is_the_project_dialect_loaded_under_its_own_name():
    assert MAV.__name__ == "sur_mavlink" and sys.modules["sur_mavlink"] is MAV
    assert MAV.MAVLINK_MSG_ID_SUR_OBSTACLE == 43000
    assert "pymavlink.mavutil" not in sys.modules
    assert "MAVLINK_DIALECT" not in os.environ


def test_dialect_override_that_does_not_exist_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setenv("SUR_MAVLINK_MODULE", str(tmp_path / "none.py"))
    with pytest.raises(SurError, match=f"SUR_MAVLINK_MODULE={tmp_path / 'none.py'}: no such file"):
        dialect.load()


def test_dialect_generate_writes_a_module_with_the_sur_messages(tmp_path):
    out = tmp_path / "gen" / "sur_mavlink.py"
    dialect.generate(dialect.xml_path(), out)
    text = out.read_text()
    assert "class MAVLink_sur_obstacle_message" in text and "MAVLINK_MSG_ID_MISSION_ITEM_INT = 73" in text
    assert os.listdir(out.parent) == ["sur_mavlink.py"]  # the temporary folder is gone


def test_library_upload_reports_progress_and_rejection_fields(peer_factory):
    # The robot takes items 0 and 1 of 3, then rejects item 2 as outside the work volume (z).
    def on_item(m):
        if m.seq < 2:
            return [MAV.MAVLink_mission_request_int_message(255, 190, m.seq + 1, 0)]
        return ack(MAV.MAV_MISSION_INVALID_PARAM7)(m)

    robot = peer_factory(script={
        "MISSION_COUNT": lambda m: [MAV.MAVLink_mission_request_int_message(255, 190, 0, 0)],
        "MISSION_ITEM_INT": on_item})
    seen = []
    with Link(robot.path) as link:
        with pytest.raises(MissionRejected) as e:
            mission.upload(link, wpl.loads(GOOD), progress=lambda d, t: seen.append((d, t)), timeout_s=0.3)
        assert (link.target_system, link.target_component) == (1, 1)
    assert (e.value.result_name, e.value.seq, e.value.exit_code) == ("MAV_MISSION_INVALID_PARAM7", 2, 6)
    assert seen == [(0, 3), (1, 3), (2, 3)]  # never (3, 3): the mission was not accepted


def test_help_lists_the_transfer_commands_and_the_planner_ones(capsys):
    import sur.plan.cli  # noqa: F401  (the planner registers its commands)
    rc, out, _ = run(capsys, "--help")
    assert rc == 0
    listed = [line.split()[0] for line in out.splitlines() if line.startswith("    ") and line.split()]
    assert listed[:3] == ["upload", "download", "clear"]
    assert {"plan", "bench"} <= set(listed)


# ---------------------------------------------------------------------- opening without a reset
class _OpenSpy:
    """Records dtr, rts and is_open of every serial object at the moment open() is called."""

    def __init__(self, monkeypatch, cls):
        self.seen = []
        real = cls.open

        def spy(ser):
            self.seen.append((type(ser).__name__, ser.is_open, ser.dtr, ser.rts))
            return real(ser)

        monkeypatch.setattr(cls, "open", spy)


def test_no_reset_sets_dtr_and_rts_low_before_open_on_loop_and_on_a_pty(monkeypatch, peer_factory):
    import serial
    from serial.urlhandler import protocol_loop

    loop_spy = _OpenSpy(monkeypatch, protocol_loop.Serial)
    tty_spy = _OpenSpy(monkeypatch, serial.Serial)
    with Link("loop://", reset=False) as link:
        assert (link.reset, link.ser.is_open, link.ser.dtr, link.ser.rts) == (False, True, False, False)
    with Link("loop://") as link:  # the default: pyserial's, DTR and RTS raised (a Mega resets)
        assert link.reset is True
    robot = peer_factory()
    with Link(robot.path, reset=False) as link:
        assert link.ser.is_open and (link.ser.dtr, link.ser.rts) == (False, False)
        assert link.wait_heartbeat(1.0).type == MAV.MAV_TYPE_SUBMARINE  # and the port works
    assert loop_spy.seen == [("Serial", False, False, False), ("Serial", False, True, True)]
    assert tty_spy.seen == [("Serial", False, False, False)]


def test_no_reset_and_reset_options_reach_the_link(monkeypatch, capsys, tmp_path):
    opened = []
    real = Link.__init__

    def record(self, url, baudrate=115200, **kw):
        opened.append(kw.get("reset", True))
        real(self, url, baudrate, **kw)

    monkeypatch.setattr(Link, "__init__", record)
    quick = ["--timeout", "0.05", "--retries", "0"]  # loop:// never answers: fail fast
    for argv in (["clear", *quick], ["clear", "--no-reset", *quick], ["arm", *quick], ["arm", "--reset", *quick],
                 ["stop", "--disarm", *quick], ["monitor", "--duration", "0.05"],
                 ["monitor", "--duration", "0.05", "--reset"]):
        assert run(capsys, *argv, "--port", "loop://")[0] == 5  # no HEARTBEAT
    # upload/download/clear reset by default, robot commands and the monitor do not
    assert opened == [True, False, False, True, False, False, True]
    rc, _, err = run(capsys, "clear", "--port", "loop://", "--reset", "--no-reset")
    assert rc == 2 and "not allowed with argument" in err


def test_dtr_applies_to_serial_devices_not_to_urls_or_ptys(peer_factory):
    from sur.link import dtr_applies

    robot = peer_factory()
    assert [dtr_applies(u) for u in ("loop://", "socket://localhost:5760", "spy://loop://", robot.path)] == \
        [False, False, False, False]
    assert dtr_applies("/dev/ttyACM0") and dtr_applies("/dev/ttyUSB7") and dtr_applies("COM3")


def _status(mav, time_boot_ms, reset_cause):
    return MAV.MAVLink_sur_status_message(time_boot_ms, 0, 0, 0, 0, 0, 0, 0, 0, 0, reset_cause).pack(mav)


def test_boot_info_tells_a_fresh_boot_from_a_robot_that_kept_running():
    robot = MAV.MAVLink(None, srcSystem=1, srcComponent=1)
    with Link("loop://") as link:
        assert link.boot_info(0.05) is None  # no SUR_STATUS: nothing to tell
        link.ser.write(_status(robot, 300, 0b10))  # up 0.3 s, external reset
        info = link.boot_info(0.5)
        assert info.fresh and info.reset_cause == 2 and info.cause.startswith("external reset")
        assert -1.7 < info.uptime_at_open_s <= 0.3  # 0.3 s less the time the frame took to arrive
    with Link("loop://") as link:
        link.ser.write(_status(robot, 3_600_000, 0b1))  # up an hour, power-on
        info = link.boot_info(0.5)
        assert not info.fresh and info.cause == "power-on"
        assert 3598.0 < info.uptime_at_open_s <= 3600.0


def test_reboot_warning_names_the_boot_time_and_cause():
    from sur.cli import reboot_warning
    from sur.link import BootInfo

    text = reboot_warning(BootInfo(uptime_at_open_s=-0.9, reset_cause=0b10))
    assert text.startswith("the robot rebooted when the port opened (it booted 0.9 s after the port opened; "
                           "reset cause: external reset (RESET pin: DTR or the reset button));")
    assert "Connecting without a reset" in text


# ---------------------------------------------------------------------- target_component
def test_link_drops_messages_for_another_component_of_ours():
    robot = MAV.MAVLink(None, srcSystem=1, srcComponent=1)
    with Link("loop://") as link:
        for comp in (191, 1, 255):  # another component of system 255: not for us
            link.ser.write(MAV.MAVLink_command_ack_message(400, 0, 0, 0, 255, comp).pack(robot))
        assert link.recv("COMMAND_ACK", 0.15) is None
        for comp in (0, 190):  # broadcast to our system, or to us
            link.ser.write(MAV.MAVLink_command_ack_message(400, 0, 0, 0, 255, comp).pack(robot))
        got = [link.recv("COMMAND_ACK", 0.5), link.recv("COMMAND_ACK", 0.5)]
        assert [m.target_component for m in got] == [0, 190]
        # messages without a target_component field (HEARTBEAT) are for everyone
        link.ser.write(MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_SUBMARINE, 0, 0, 0, 0, 3).pack(robot))
        assert link.recv("HEARTBEAT", 0.5) is not None


# ---------------------------------------------------------------------- commands against a scripted robot
def cmd_ack(result, texts=()):
    def answer(m):
        out = [MAV.MAVLink_statustext_message(MAV.MAV_SEVERITY_WARNING, t.encode()) for t in texts]
        return out + [MAV.MAVLink_command_ack_message(m.command, result, 0, 0, m.get_srcSystem(),
                                                      m.get_srcComponent())]
    return answer


def test_arm_prints_accepted_and_sends_one_command_long(capsys, peer_factory):
    robot = peer_factory(script={"COMMAND_LONG": cmd_ack(MAV.MAV_RESULT_ACCEPTED)})
    rc, out, err = run(capsys, "arm", "--port", robot.path)
    assert (rc, out, err) == (0, "MAV_CMD_COMPONENT_ARM_DISARM: MAV_RESULT_ACCEPTED\n", "")
    time.sleep(0.05)
    cmds = [m for m in robot.received if m.get_type() == "COMMAND_LONG"]
    assert [(m.command, m.param1, m.confirmation, m.target_system, m.target_component) for m in cmds] == [
        (MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0, 1, 1)]


def test_denied_start_shows_the_robots_statustext_and_exits_7(capsys, peer_factory):
    robot = peer_factory(script={"COMMAND_LONG": cmd_ack(MAV.MAV_RESULT_DENIED, ["START: no mission stored"])})
    rc, out, err = run(capsys, "start", "--port", robot.path)
    assert rc == 7 and out == ""
    assert err == ("sur: robot refused MAV_CMD_MISSION_START: MAV_RESULT_DENIED; "
                   "robot says: START: no mission stored\n")


def test_silent_robot_gets_the_command_resent_with_counted_confirmation(capsys, peer_factory):
    robot = peer_factory()  # heartbeats only
    rc, out, err = run(capsys, "disarm", "--port", robot.path, "--timeout", "0.1", "--retries", "2")
    assert rc == 5
    assert "timeout: no COMMAND_ACK for MAV_CMD_COMPONENT_ARM_DISARM from the robot after 3 tries of 0.1 s" in err
    time.sleep(0.05)
    cmds = [m for m in robot.received if m.get_type() == "COMMAND_LONG"]
    assert [(m.confirmation, m.param1) for m in cmds] == [(0, 0.0), (1, 0.0), (2, 0.0)]


def test_in_progress_then_accepted_waits_without_resending(capsys, peer_factory):
    def answer(m):
        yield MAV.MAVLink_command_ack_message(m.command, MAV.MAV_RESULT_IN_PROGRESS, 50, 0, 255, 190)
        time.sleep(0.15)  # longer than --timeout: IN_PROGRESS extended the wait to 4 x 0.1 s
        yield MAV.MAVLink_command_ack_message(m.command, MAV.MAV_RESULT_ACCEPTED, 0, 0, 255, 190)

    robot = peer_factory(script={"COMMAND_LONG": answer})
    rc, out, _ = run(capsys, "start", "--port", robot.path, "--timeout", "0.1")
    assert (rc, out) == (0, "MAV_CMD_MISSION_START: MAV_RESULT_ACCEPTED\n")
    assert robot.types().count("COMMAND_LONG") == 1


def test_ack_for_another_command_is_not_the_answer(capsys, peer_factory):
    wrong = lambda m: [MAV.MAVLink_command_ack_message(m.command + 1, 0, 0, 0, 255, 190)]  # noqa: E731
    robot = peer_factory(script={"COMMAND_LONG": wrong})
    rc, _, err = run(capsys, "arm", "--port", robot.path, "--timeout", "0.1", "--retries", "1")
    assert rc == 5 and "no COMMAND_ACK for MAV_CMD_COMPONENT_ARM_DISARM" in err


def test_stop_disarm_disarms_even_when_the_hold_is_refused(capsys, peer_factory):
    def answer(m):
        ok = m.command == MAV.MAV_CMD_COMPONENT_ARM_DISARM
        return cmd_ack(MAV.MAV_RESULT_ACCEPTED if ok else MAV.MAV_RESULT_DENIED)(m)

    robot = peer_factory(script={"COMMAND_LONG": answer})
    rc, out, err = run(capsys, "stop", "--disarm", "--port", robot.path)
    assert (rc, err) == (0, "")
    assert out == ("MAV_CMD_DO_PAUSE_CONTINUE: MAV_RESULT_DENIED\n"
                   "MAV_CMD_COMPONENT_ARM_DISARM: MAV_RESULT_ACCEPTED\n")
    time.sleep(0.05)
    cmds = [(m.command, m.param1) for m in robot.received if m.get_type() == "COMMAND_LONG"]
    assert cmds == [(MAV.MAV_CMD_DO_PAUSE_CONTINUE, 0.0), (MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0.0)]
    rc, out, err = run(capsys, "stop", "--port", robot.path)  # without --disarm a refused hold fails
    assert rc == 7 and err == "sur: robot refused MAV_CMD_DO_PAUSE_CONTINUE: MAV_RESULT_DENIED\n"


@pytest.mark.parametrize("sigint", ["default", "ignored"])
def test_monitor_ends_on_ctrl_c_with_exit_0_and_a_complete_tlog(tmp_path, peer_factory, sigint):
    """Also when started with SIGINT ignored (a script's background job; in the full suite
    something leaves the pytest process so, and a child inherits it): Python then leaves
    SIGINT ignored, and the monitor used to run on until killed."""
    import signal

    robot = peer_factory(hb_period_s=0.05)
    tlog = tmp_path / "m.tlog"
    env = dict(os.environ, PYTHONPATH=str(REPO / "host"))
    disposition = signal.SIG_IGN if sigint == "ignored" else signal.SIG_DFL
    # -X faulthandler: should it not end, SIGABRT makes it print where it is
    p = subprocess.Popen([sys.executable, "-X", "faulthandler", "-m", "sur", "monitor", "--port", robot.path,
                          "--tlog", str(tlog)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, disposition))
    try:
        first = p.stdout.readline()  # the first refresh: the monitor is running
        second = p.stdout.readline()  # a second later, with heartbeats seen
        p.send_signal(signal.SIGINT)
        try:
            out, err = p.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            p.send_signal(signal.SIGABRT)
            out, err = p.communicate(timeout=10)
            raise AssertionError(f"the monitor did not end 20 s after SIGINT; where it was:\n{err}")
    finally:
        p.kill()
    assert p.returncode == 0
    assert first.startswith("mode ") and second.startswith("mode IDLE disarmed | ")  # custom_mode 0, base_mode 0
    assert "packets " in second and int(second.rsplit("packets ", 1)[1].split()[0]) >= 5  # 20 Hz for ~1 s
    n = int(err.split()[1])
    assert err == f"sur: {n} packets recorded to {tlog}\n" and n >= 5
    data = tlog.read_bytes()
    assert len(data) == n * (8 + len(MAV.MAVLink_heartbeat_message(12, 0, 0, 0, 0, 3).pack(MAV.MAVLink(None))))
    assert robot.rx_bytes == 0  # it sent nothing


def test_monitor_counts_every_packet_it_records_when_ctrl_c_falls_after_a_write(tmp_path, peer_factory,
                                                                                 monkeypatch, capsys):
    """Ctrl-C used to raise KeyboardInterrupt wherever it fell: between the .tlog's write of a
    packet and its count, the monitor said one packet less than the file held (seen once in a
    full suite under load). Here SIGINT arrives as the 10th packet's bytes are written, the
    worst moment: the count is the file's, and the monitor ends with 0 (after the message it
    was handling: no KeyboardInterrupt, no last refresh)."""
    import signal

    from sur import monitor

    class Writer:                            # the .tlog's file, sending Ctrl-C after its 10th write
        def __init__(self, f):
            self.f, self.n = f, 0

        def write(self, b):
            r = self.f.write(b)
            self.n += 1
            if self.n == 10:
                os.kill(os.getpid(), signal.SIGINT)
            return r

        def close(self):
            self.f.close()

    opened = monitor.Tlog.__init__

    def init(self, path, *a, **kw):
        opened(self, path, *a, **kw)
        self.f = Writer(self.f)

    monkeypatch.setattr(monitor.Tlog, "__init__", init)
    robot = peer_factory(hb_period_s=0.01)
    tlog = tmp_path / "m.tlog"
    before = signal.getsignal(signal.SIGINT)
    rc, out, err = run(capsys, "monitor", "--port", robot.path, "--tlog", str(tlog), "--duration", "20")
    assert rc == 0 and signal.getsignal(signal.SIGINT) is before      # the handler is put back
    n = int(err.split()[1])
    record = 8 + len(MAV.MAVLink_heartbeat_message(12, 0, 0, 0, 0, 3).pack(MAV.MAVLink(None)))  # the peer's
    assert len(tlog.read_bytes()) == n * record and n >= 10
