"""`sur-sim run`: the orchestration end to end on the real firmware (native build and the AVR
image), the output files' formats, the command line's exit codes, and - with a pure-Python
stand-in robot, ONLY for the bookkeeping - the end rules and the report's figures."""

from __future__ import annotations

import csv
import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hil import cli
from hil.scenario import load, loads
from hil.sim.backend import Backend
from hil.sim.hostlink import read_tlog
from hil.campaign.trial import collisions_after_complete
from hil.sim.run import run_world
from sur import dialect

REPO = Path(__file__).resolve().parents[1]
SCEN = REPO / "hil" / "scenarios"
REPORT_KEYS = {"scenario", "backend", "seed", "camera", "avoid", "sim_time_s", "wall_time_s", "result", "targets",
               "path_length_m", "mission_time_s", "min_clearance_m", "collisions", "end_position_error_m", "firmware"}
TRUTH_MIN = "t_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad,vx_mps,vy_mps,vz_mps".split(",")


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def tlog_messages(path) -> list[tuple[float, str, int]]:
    """(t_s, type, source system) of every packet, read by pymavlink's mavutil with the project
    dialect (in a subprocess: mavutil keeps its dialect in a module global)."""
    code = f"""
import json, sys
sys.path.insert(0, {str(REPO / 'host')!r})
from sur import dialect
from pymavlink import mavutil
mavutil.mavlink = dialect.load()
m = mavutil.mavlink_connection({str(path)!r})
out = []
while True:
    msg = m.recv_match()
    if msg is None:
        break
    if msg.get_type() != "BAD_DATA":
        out.append((msg._timestamp, msg.get_type(), msg.get_srcSystem()))
print(json.dumps(out))
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


# ---------------------------------------------------------------------- the real firmware
@pytest.mark.native
def test_native_run_end_to_end_writes_every_file(tmp_path):
    out = tmp_path / "run"
    rc = cli.main(["run", str(SCEN / "tour6_4_3.toml"), "--out", str(out), "--set", "sim.duration_s=12.0",
                   "--seed", "4"])
    assert rc == 0
    rep = json.loads((out / "report.json").read_text())
    assert REPORT_KEYS <= set(rep)
    assert (rep["backend"], rep["seed"], rep["camera"], rep["avoid"]) == ("native", 4, "off", "none")
    # today's firmware takes the mission and the start but does not swim: a timeout
    assert rep["host"]["mission_upload"] == "accepted" and rep["host"]["mission_items"] == 7
    assert rep["host"]["arm"] == "MAV_RESULT_ACCEPTED" and rep["host"]["start"] == "MAV_RESULT_ACCEPTED"
    assert rep["host"]["params"]["WP_RADIUS"] == {"sent": 0.25, "robot": 0.25}
    assert rep["result"] == "timeout" and rep["sim_time_s"] == pytest.approx(12.0)
    assert [t["seq"] for t in rep["targets"]] == list(range(7))
    assert rep["targets"][-1]["accept_m"] == 0.10 and rep["targets"][0]["accept_m"] == 0.25
    assert rep["collisions"] == 0 and rep["min_clearance_m"] is None
    assert rep["mission_time_s"] == pytest.approx(12.0 - rep["mission_start_t_s"], abs=1e-6)
    head, rows = read_csv(out / "truth.csv")
    assert head[:10] == TRUTH_MIN
    t = [float(r[0]) for r in rows]
    assert t[0] == 0.0 and t[1] == pytest.approx(0.02) and t[-1] == pytest.approx(12.0)
    motors = max(float(v) for r in rows for v in r[head.index("motor0_us"):head.index("motor3_us") + 1])
    if motors <= 1000.0:
        # no motor pulse above 1000 us (today's firmware): the plant floats from the surface down to 0.05 m
        # and stays where it was put (no current, no disturbance in this scenario)
        assert "actuators" in rep["backend_missing"] or rep["host"]["start"] == "MAV_RESULT_ACCEPTED"
        assert float(rows[-1][3]) == pytest.approx(0.05, abs=0.01)
        assert max(abs(float(r[1])) + abs(float(r[2])) for r in rows) == 0.0
        assert not any(tg["reached"] for tg in rep["targets"]) and rep["contacts"] == 0
    else:
        # a firmware that swims: the thrust in truth.csv follows the pulses it reports
        assert max(float(r[head.index("thrust0_n")]) for r in rows) > 0.0
    head, rows = read_csv(out / "obstacles.csv")
    assert head == "t_s,id,shape,x_m,y_m,z_m,radius_m,height_m".split(",") and rows == []
    # host.tlog: both directions, MAVProxy's layout, read by mavutil with the project dialect
    msgs = tlog_messages(out / "host.tlog")
    kinds_robot = {k for _, k, s in msgs if s == 1}
    kinds_host = {k for _, k, s in msgs if s == 255}
    assert {"HEARTBEAT", "SUR_STATUS", "MISSION_REQUEST_INT", "MISSION_ACK", "COMMAND_ACK", "PARAM_VALUE"} <= kinds_robot
    assert {"MISSION_COUNT", "MISSION_ITEM_INT", "COMMAND_LONG", "PARAM_SET"} <= kinds_host
    stamps = [m[0] for m in msgs]
    assert stamps == sorted(stamps) and 0.0 < stamps[0] < 1.5 and stamps[-1] <= 12.0
    assert sum(1 for _, k, s in msgs if k == "HEARTBEAT" and s == 1) == pytest.approx(12, abs=1)
    assert (out / "camera.tlog").stat().st_size == 0
    assert (out / "track.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.native
def test_native_run_is_deterministic_for_a_seed(tmp_path):
    scn = load(SCEN / "stability_4_1.toml", ["sim.duration_s=4.0", "sensors.depth.sigma_m=0.01"])
    from hil.sim.run import run_scenario
    a = run_scenario(scn, tmp_path / "a")
    b = run_scenario(scn, tmp_path / "b")
    for k in ("result", "targets", "path_length_m", "mission_time_s", "mission_start_t_s", "tlog_packets"):
        assert a[k] == b[k]
    assert (tmp_path / "a" / "truth.csv").read_bytes() == (tmp_path / "b" / "truth.csv").read_bytes()
    assert (tmp_path / "a" / "host.tlog").read_bytes() == (tmp_path / "b" / "host.tlog").read_bytes()
    # campaign mode (no plots) into the same folder: the same files, track.png gone
    assert (tmp_path / "a" / "track.png").exists()
    c = run_scenario(scn, tmp_path / "a", plots=False)
    assert c["tlog_packets"] == a["tlog_packets"] and not (tmp_path / "a" / "track.png").exists()
    assert (tmp_path / "a" / "truth.csv").read_bytes() == (tmp_path / "b" / "truth.csv").read_bytes()
    assert (tmp_path / "a" / "host.tlog").read_bytes() == (tmp_path / "b" / "host.tlog").read_bytes()


@pytest.mark.native
def test_model_camera_advanced_only_around_its_frames_sends_the_same_bytes(tmp_path, monkeypatch):
    # the world skips the model camera's advance() between frames (wants_advance); advanced
    # every slice instead, it must send the same reports at the same times
    from hil.sim import camera as sim_camera
    from hil.sim.run import run_scenario
    scn = loads("""
[sim]
duration_s = 8.0
camera = "model"
[mission]
targets_m = [[2.0, 0.0, 0.2]]
[[obstacle]]
position_m = [1.0, 0.0, 0.2]
velocity_mps = [0.0, 0.02, 0.0]
""", tmp_path / "enc.toml")
    skip = run_scenario(scn, tmp_path / "skip", plots=False)
    monkeypatch.delattr(sim_camera._OpenMvCamera, "wants_advance")
    every = run_scenario(scn, tmp_path / "every", plots=False)
    assert skip["tlog_packets"]["camera"] == every["tlog_packets"]["camera"] > 0
    for f in ("camera.tlog", "host.tlog", "truth.csv"):
        assert (tmp_path / "skip" / f).read_bytes() == (tmp_path / "every" / f).read_bytes()


@pytest.mark.avr
def test_avr_run_end_to_end(tmp_path):
    rc = cli.main(["run", str(SCEN / "tour12_4_3.toml"), "--backend", "avr", "--out", str(tmp_path),
                   "--set", "sim.duration_s=8.0"])
    assert rc == 0
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["backend"] == "avr" and rep["result"] == "timeout"
    assert rep["host"]["mission_upload"] == "accepted" and rep["host"]["mission_items"] == 11
    assert rep["host"]["start"] == "MAV_RESULT_ACCEPTED"
    # the real image measures its 50 Hz step in cycles
    assert rep["firmware"]["status_messages"] >= 6 and rep["firmware"]["step_cycles_max"] > 1000


@pytest.mark.native
def test_host_link_lost_before_the_heartbeat(tmp_path):
    scn = load(SCEN / "tour6_4_3.toml", ["sim.duration_s=6.0", "faults.host_link_lost_at_s=0.0"])
    from hil.sim.run import run_scenario
    rep = run_scenario(scn, tmp_path)
    assert rep["faults_injected"] == {"host_link_lost_at_s": 0.0} and rep["faults_not_applied"] == []
    assert rep["host"]["heartbeat"] is False and "no HEARTBEAT" in rep["host"]["errors"][0]
    assert rep["result"] == "timeout" and rep["mission_time_s"] is None
    assert (tmp_path / "host.tlog").stat().st_size == 0


# ---------------------------------------------------------------------- the command line
def test_bad_scenario_exits_2_naming_key_and_file_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "never"
    rc = cli.main(["run", str(SCEN / "tour6_4_3.toml"), "--out", str(out), "--set", "obstacle.1.velocity_mps=[0,1,0]"])
    err = capsys.readouterr().err
    assert rc == 2 and "obstacle.1.velocity_mps" in err and "tour6_4_3.toml" in err
    assert not out.exists()
    rc = cli.main(["run", str(tmp_path / "absent.toml"), "--out", str(out)])
    assert rc == 2 and "absent.toml" in capsys.readouterr().err


@pytest.mark.native
def test_camera_render_runs_the_camera_script_in_the_loop_and_logs_both_directions(tmp_path):
    rc = cli.main(["run", str(REPO / "tests" / "data" / "camera_table.toml"), "--out", str(tmp_path),
                   "--set", "sim.duration_s=5.0"])
    assert rc == 0
    msgs = tlog_messages(tmp_path / "camera.tlog")
    kinds = {(k, s) for _, k, s in msgs}
    assert ("SUR_OBSTACLE", 1) in kinds and ("HEARTBEAT", 1) in kinds     # the camera's reports
    assert ("ATTITUDE", 1) in kinds and ("LOCAL_POSITION_NED", 1) in kinds  # the autopilot's pose to it
    assert sum(1 for _, k, _ in msgs if k == "SUR_OBSTACLE") >= 20
    # tools/camera_errors.py on the run: the reports match the still sphere, within 10 % of its
    # 1.5 m range, and their velocity is small
    spec = importlib.util.spec_from_file_location("camera_errors", REPO / "tools" / "camera_errors.py")
    ce = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ce)
    r = ce.rows(tmp_path)
    assert len(r) >= 20 and float(np.median(r[:, 1])) < 0.15 and float(np.median(r[:, 2])) < 0.05, r[:5]
    assert ce.main([str(tmp_path)]) == 0 and ce.main([str(tmp_path / "nothing")]) == 2
    # the reports' frame times in the autopilot's clock: the emulated camera takes no time to
    # process, so a report is logged at its frame's time (and the autopilot's clock is the
    # simulation's). The camera's clock filter used to put every frame one frame (50 ms) early:
    # its 10 Hz pose stream arrived locked in phase just after each 20 Hz frame's read.
    lag = [t - m.time_boot_ms / 1000.0 for t, m in read_tlog(tmp_path / "camera.tlog")
           if m.get_type() == "SUR_OBSTACLE" and t > 3.0]
    assert len(lag) >= 10 and abs(float(np.median(lag))) < 0.015, (np.median(lag), min(lag), max(lag))


# ---------------------------------------------------------------------- bookkeeping (stand-in)
class StandInRobot:
    """A PURE-PYTHON STAND-IN for the firmware, for the orchestration's bookkeeping only (end
    rules, report figures). It accepts every parameter, mission and command; after the start
    it gives the four thrusters the forward configuration for swim_s, then reports the
    mission DONE (or FAULT). It is never used in place of the firmware's closed loop."""

    def __init__(self, swim_s: float, end_mode: int = 3, estimate=(1.0, 2.0, 3.0)):
        self.mav_mod = dialect.load()
        self.tx = self.mav_mod.MAVLink(None, srcSystem=1, srcComponent=1)
        self.rx = self.mav_mod.MAVLink(None)
        self.rx.robust_parsing = True
        self.t = 0.0
        self.out = bytearray()
        self.swim_s, self.end_mode, self.estimate = swim_s, end_mode, estimate
        self.start_t = None
        self.n_items = 0
        self.mode = 0
        self._next_hb = 0.5
        self._next_pos = 0.5
        self.fed: dict[int, list] = {}
        self.depth_calls: list = []
        self.hang_t = None

    time_s = property(lambda self: self.t)

    def _send(self, msg):
        self.out += msg.pack(self.tx)

    def feed(self, uart, data):
        self.fed.setdefault(uart, []).append((self.t, bytes(data)))
        if uart != 0:
            return
        m = self.mav_mod
        for msg in self.rx.parse_buffer(bytes(data)) or []:
            k = msg.get_type()
            if k == "PARAM_SET":
                self._send(m.MAVLink_param_value_message(msg.param_id.encode(), msg.param_value, 9, 3, 0))
            elif k == "PARAM_REQUEST_READ":
                self._send(m.MAVLink_param_value_message(msg.param_id.encode(), 0.25, 9, 3, 0))
            elif k == "MISSION_COUNT":
                self.n_items = msg.count
                self._send(m.MAVLink_mission_request_int_message(255, 190, 0, 0))
            elif k == "MISSION_ITEM_INT":
                if msg.seq + 1 < self.n_items:
                    self._send(m.MAVLink_mission_request_int_message(255, 190, msg.seq + 1, 0))
                else:
                    self._send(m.MAVLink_mission_ack_message(255, 190, 0, 0))
            elif k == "COMMAND_LONG":
                if msg.command == m.MAV_CMD_MISSION_START:
                    self.start_t, self.mode = self.t, 1
                self._send(m.MAVLink_command_ack_message(msg.command, 0, 0, 0, 255, 190))

    def take(self, uart):
        if uart != 0:
            return b""
        out, self.out = bytes(self.out), bytearray()
        return out

    def run_seconds(self, s):
        m = self.mav_mod
        self.t += s
        if self.start_t is not None and self.mode == 1 and self.t >= self.start_t + self.swim_s:
            self.mode = self.end_mode
        if self.t >= self._next_hb:
            self._next_hb += 1.0
            self._send(m.MAVLink_heartbeat_message(12, 0, 0, self.mode, 3, 3))
            self._send(m.MAVLink_sur_status_message(int(self.t * 1000), 1234 if self.mode else 1000, self.n_items,
                                                    0, 0, 0, 0, 0, self.mode, 0, 1))
        if self.t >= self._next_pos:
            self._next_pos += 0.1
            self._send(m.MAVLink_local_position_ned_message(int(self.t * 1000), *self.estimate, 0, 0, 0))

    def actuators(self):
        if self.mode == 1:
            return [2000.0, 2000.0, 1000.0, 1000.0], [2000.0] * 4
        return [0.0] * 4, [0.0] * 4

    def ms5837(self, d1, d2, present):
        self.depth_calls.append((self.t, d1, d2, present))

    def inject_hang(self):
        self.hang_t = self.t

    def uart_baud(self, uart):
        return 9600.0


STANDIN_SCENARIO = """
[sim]
duration_s = 120.0
camera = "off"
[robot]
start_m = [0.0, 0.0, 0.05]
[mission]
targets_m = [[0.8, 0.0, 0.05]]
[[obstacle]]
position_m = [1.5, 0.6, 0.05]
radius_m = 0.1
"""


def test_bookkeeping_mission_complete_ends_the_run_10_s_later(tmp_path):
    scn = loads(STANDIN_SCENARIO, tmp_path / "standin.toml")
    robot = StandInRobot(swim_s=6.0)
    rep = run_world(scn, Backend(robot, "stand-in"), tmp_path)
    assert rep["backend_missing"] == []
    start = rep["mission_start_t_s"]
    assert rep["result"] == "complete"
    # DONE is seen in the first SUR_STATUS after start + 6 s (1 Hz): the run ends 10 s later
    assert rep["mission_complete_t_s"] - (start + 6.0) < 1.0 + 1e-9
    assert rep["sim_time_s"] == pytest.approx(rep["mission_complete_t_s"] + 10.0, abs=0.003)
    assert rep["mission_time_s"] == pytest.approx(rep["mission_complete_t_s"] - start, abs=1e-6)
    head, rows = read_csv(tmp_path / "truth.csv")
    p = [(float(r[0]), float(r[1]), float(r[2]), float(r[3])) for r in rows]
    win = [q for q in p if start <= q[0] <= rep["mission_complete_t_s"]]
    # the path over the mission window: the 2 ms path against the 50 Hz polyline of truth.csv
    poly = sum(math.dist(a[1:], b[1:]) for a, b in zip(win, win[1:]))
    assert rep["path_length_m"] == pytest.approx(poly, rel=0.01)
    assert all(abs(q[2]) < 1e-12 for q in p)            # nothing sideways: a straight surge
    assert 1.0 < rep["path_length_m"] < 2.2
    tg, home = rep["targets"]
    assert tg["reached"] and tg["miss_m"] < 0.05 and start < tg["t_s"] < start + 6.0
    # the return to the start is looked for after the target was reached (entering its 0.25 m
    # sphere at x = 0.55): never approached again, missed by those 0.55 m
    assert not home["reached"] and home["miss_m"] == pytest.approx(0.55, abs=0.02)
    # obstacle (r 0.1) at (1.5, 0.6, 0.05): the closest centre distance minus R_B 0.27 and r 0.1
    closest = min(math.dist(q[1:], (1.5, 0.6, 0.05)) for q in p)
    assert rep["min_clearance_m"] == pytest.approx(closest - 0.37, abs=0.005) and rep["collisions"] == 0
    assert 0.6 - 0.37 <= rep["min_clearance_m"] < 0.35
    # the estimate (1, 2, 3) against the truth at the end
    x_end = float(rows[-1][1])
    assert rep["end_position_error_m"][0] == pytest.approx(1.0 - x_end, abs=0.01)
    assert rep["end_position_error_m"][1] == pytest.approx(2.0, abs=1e-6)
    assert rep["firmware"]["step_cycles_max"] == 1234


def test_bookkeeping_fault_ends_the_run_60_s_later(tmp_path):
    scn = loads(STANDIN_SCENARIO, tmp_path / "standin.toml")
    rep = run_world(scn, Backend(StandInRobot(swim_s=2.0, end_mode=4), "stand-in"), tmp_path)
    assert rep["result"] == "fault" and rep["mission_complete_t_s"] is None
    assert rep["sim_time_s"] == pytest.approx(rep["fault_t_s"] + 60.0, abs=0.003)


def test_bookkeeping_collision_counts_separate_contacts(tmp_path):
    text = STANDIN_SCENARIO.replace("position_m = [1.5, 0.6, 0.05]", "position_m = [1.0, 0.2, 0.05]")
    scn = loads(text, tmp_path / "standin.toml")
    rep = run_world(scn, Backend(StandInRobot(swim_s=7.0), "stand-in"), tmp_path)
    # passing 0.2 m beside a 0.1 m ball with R_B 0.27 (and rising on its way): one contact
    assert rep["collisions"] == 1 and rep["result"] == "collision"
    _, rows = read_csv(tmp_path / "truth.csv")
    closest = min(math.dist([float(v) for v in r[1:4]], (1.0, 0.2, 0.05)) for r in rows)
    assert rep["min_clearance_m"] == pytest.approx(closest - 0.37, abs=0.005) and rep["min_clearance_m"] < 0
    first = next(float(r[0]) for r in rows if math.dist([float(v) for v in r[1:4]], (1.0, 0.2, 0.05)) < 0.37)
    (c,) = rep["collisions_at"]
    assert c["obstacle"] == 0 and c["t_s"] == pytest.approx(first, abs=0.021)   # truth.csv: 50 Hz
    assert c["t_s"] < rep["mission_complete_t_s"] and collisions_after_complete(rep) == 0


def test_bookkeeping_a_contact_after_the_mission_is_told_apart(tmp_path):
    """An obstacle that sweeps the robot's line after the mission was complete: one contact,
    after it (the campaign counts it apart: collisions_after_complete)."""
    text = STANDIN_SCENARIO.replace("position_m = [1.5, 0.6, 0.05]",
                                    "path = [[0.0, 0.0, 1.2, 0.05], [12.0, 0.0, 1.2, 0.05], [13.0, 0.0, 0.0, 0.05], "
                                    "[16.0, 2.5, 0.0, 0.05]]")
    scn = loads(text, tmp_path / "standin.toml")
    rep = run_world(scn, Backend(StandInRobot(swim_s=6.0), "stand-in"), tmp_path)
    assert rep["result"] == "collision" and rep["collisions"] == 1
    (c,) = rep["collisions_at"]
    assert rep["mission_complete_t_s"] < c["t_s"] < 16.0 and collisions_after_complete(rep) == 1


def test_bookkeeping_faults_fire_at_their_times(tmp_path):
    text = STANDIN_SCENARIO.replace("[[obstacle]]", """[faults]
imu_silent_at_s = 2.0
depth_fail_at_s = 3.0
hang_at_s = 4.0
[sensors]
depth = { sigma_m = 0.0 }
[[obstacle]]""").replace("duration_s = 120.0", "duration_s = 6.0")
    scn = loads(text, tmp_path / "standin.toml")
    robot = StandInRobot(swim_s=100.0)
    rep = run_world(scn, Backend(robot, "stand-in"), tmp_path)
    assert rep["faults_injected"] == {"imu_silent_at_s": 2.0, "depth_fail_at_s": 3.0, "hang_at_s": 4.0}
    assert rep["faults_not_applied"] == []
    assert robot.hang_t == pytest.approx(4.0)
    imu = [t for t, d in robot.fed[2] if d]
    # 10 Hz x 44 bytes at 9600 baud until the IMU went silent at 2.0 s, nothing after
    assert imu and max(imu) <= 2.0 + 1e-9 and sum(len(d) for t, d in robot.fed[2]) == 20 * 44
    # the depth sensor: present at 50 Hz, then absent from 3.0 s on; raw values for ~0.05 m
    present = [c for c in robot.depth_calls if c[3]]
    assert all(c[0] < 3.0 + 1e-9 for c in present) and not robot.depth_calls[-1][3]
    from hil.sensors.ms5837 import compensate
    assert compensate(present[0][1], present[0][2]) == (2000, round((101325 + 997 * 9.80665 * 0.05) / 10))


def test_line_at_another_baud_carries_garbage():
    from hil.sim.world import line_carry
    rng = np.random.default_rng(1)
    data = bytes(range(100))
    assert line_carry(data, 115200, 115200 * 1.02, rng) == data       # within the 4.5 % tolerance
    assert line_carry(data, 9600, None, rng) == data                  # backend cannot say: as sent
    bad = line_carry(data, 9600, 115200, rng)
    assert bad != data[:len(bad)] and 1150 <= len(bad) <= 1201


class FakeCamera:
    """A stand-in camera runner for the hook's plumbing only: one SUR_OBSTACLE a second."""

    def __init__(self):
        m = dialect.load()
        self.m = m
        self.tx = m.MAVLink(None, srcSystem=1, srcComponent=100)
        self.next_t = 0.5
        self.out = b""
        self.seen_obstacles = None
        self.heard = 0

    def from_autopilot(self, data):
        self.heard += len(data)

    def advance(self, t, pose, obstacles):
        assert set(pose) == {"p", "q", "v"}
        self.seen_obstacles = [(o.shape, o.colour_rgb, tuple(p)) for o, p in obstacles]
        if t >= self.next_t:
            self.next_t += 1.0
            self.out += self.m.MAVLink_sur_obstacle_message(int(t * 1000), 1, 0, 0, 0, 0, 0, 0.1, 0.1, 0.01, 0.01,
                                                            0.01, 0, 0).pack(self.tx)

    def to_autopilot(self):
        out, self.out = self.out, b""
        return out


def test_camera_hook_is_served_on_usart1_and_logged(tmp_path):
    text = STANDIN_SCENARIO.replace("[[obstacle]]", "[faults]\ncamera_silent_at_s = 3.2\n[[obstacle]]") \
                           .replace("duration_s = 120.0", "duration_s = 6.0")
    scn = loads(text, tmp_path / "standin.toml")
    robot, cam = StandInRobot(swim_s=100.0), FakeCamera()
    rep = run_world(scn, Backend(robot, "stand-in"), tmp_path, camera=cam)
    # packets at 0.5, 1.5, 2.5 s reach USART1 and camera.tlog; after 3.2 s none is carried
    assert rep["tlog_packets"]["camera"] == 3
    assert [round(t, 3) for t, d in robot.fed[1] if d] == [0.5, 1.5, 2.5]
    assert cam.seen_obstacles == [("sphere", (220, 40, 40), (1.5, 0.6, 0.05))]
    head, rows = read_csv(tmp_path / "obstacles.csv")
    assert [float(r[0]) for r in rows] == pytest.approx([k / 10 for k in range(61)])
    assert rows[0][1:] == ["0", "sphere", "1.500000", "0.600000", "0.050000", "0.100000", "0.200000"]


@pytest.mark.native
def test_a_run_shorter_than_the_setup_still_reports_its_targets(tmp_path):
    from hil.sim.run import run_scenario
    rep = run_scenario(load(SCEN / "waypoints_4_2.toml", ["sim.duration_s=0.01"]), tmp_path)
    assert rep["result"] == "timeout" and rep["sim_time_s"] == pytest.approx(0.01)
    assert rep["host"]["heartbeat"] is False and rep["mission_time_s"] is None
    assert [t["seq"] for t in rep["targets"]] == [0, 1, 2, 3, 4]
    assert rep["targets"][0]["accept_m"] == 0.10       # a loiter item: the robot's WP_RADIUS (not read yet)


@pytest.mark.native
def test_faults_the_backend_cannot_do_yet_are_reported(tmp_path):
    from hil.sim.run import run_scenario
    from hil.backends.native import NativeSim
    scn = load(SCEN / "tour6_4_3.toml", ["sim.duration_s=2.0", "faults.hang_at_s=1.0", "faults.depth_fail_at_s=1.5"])
    rep = run_scenario(scn, tmp_path)
    missing = {m for m in ("inject_hang", "ms5837") if not hasattr(NativeSim, m)}
    want = sorted(f for f, m in (("hang_at_s", "inject_hang"), ("depth_fail_at_s", "ms5837")) if m in missing)
    assert rep["faults_not_applied"] == want
    assert set(rep["faults_injected"]) == {"hang_at_s", "depth_fail_at_s"}
    assert set(rep["backend_missing"]) >= missing
