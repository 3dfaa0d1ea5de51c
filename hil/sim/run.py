"""``sur-sim run``: one scenario, simulated to its end, driven through the host tool's API.

    report = run_scenario(load("hil/scenarios/tour6_4_3.toml"), "build/run")

The firmware backend is powered on, the world (hil.sim.world) steps in one simulated clock,
and the host side is the `sur` package itself over a serial-like object bridged to USART0
(hil.sim.hostlink): it waits for the heartbeat, sets the parameters (``robot.params``, and
``sim.avoid`` as AVOID_MODE), uploads the mission (the waypoints file as it is, or the tour
``sur plan`` makes of ``targets_m``), arms and starts it with COMMAND_LONG. Then the run goes
on to its end (SCENARIO.md): 10 s after the mission completed, 60 s after a failsafe stopped
it, or at ``duration_s``. It writes report.json, truth.csv, obstacles.csv, host.tlog,
camera.tlog and track.png into the output folder (created if missing; files replaced);
``plots=False`` (campaign mode, ``sur-sim run --no-plots``) leaves out track.png.

Library code: nothing is printed; progress goes to ``progress(t_s, duration_s)``.
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from hil.scenario import Scenario
from sur import dialect, wpl
from sur.errors import LinkError, SurError

from .backend import Backend, open_backend
from .belief import entry as belief_entry
from .hostlink import PacketTap, SimClockLink, SimSerial, TlogWriter
from .world import OBSTACLES_HZ, TRUTH_HZ, World

__all__ = ["SimError", "run_scenario", "run_world", "AVOID_PARAM", "AVOID_CODES", "mission_items",
           "POSITION_COMMANDS"]

AVOID_PARAM = "AVOID_MODE"                       # the robot parameter sim.avoid sets
AVOID_CODES = {"none": 0, "timing": 1, "immediate": 2}
POSITION_COMMANDS = {16, 17, 18, 19, 31, 82}     # NAV_WAYPOINT, LOITER_*, SPLINE_WAYPOINT
COMPLETE_GRACE_S = 10.0
START_RETRY_S = 5.0     # a start refused for a sensor is tried again this long
FAULT_GRACE_S = 60.0
DEFAULT_WP_RADIUS_M = 0.10                       # the firmware's default (README)
HOST_TIMEOUT_S = 1.5
RELEASE_M = 1e-3
MAV_STATE_COMPLETE = 5
SUR_MODE_DONE, SUR_MODE_FAULT = 3, 4


class SimError(Exception):
    """A run that could not be done (not a bad scenario: that is hil.scenario.ScenarioError)."""


class _RunOver(Exception):
    """The simulated time ran out during the host-side setup."""


def mission_items(scn: Scenario) -> list:
    """The mission the host uploads: the waypoints file as it is, or the planned closed tour
    start -> targets -> start (sur plan's default algorithm, seed sim.seed)."""
    m = scn.mission
    if m is None:
        return []
    if m.waypoints is not None:
        try:
            return wpl.read(m.waypoints)
        except SurError as e:
            raise SimError(str(e)) from None
    from sur.plan import Problem, plan
    start = tuple(float(v) for v in scn.robot.start_m)
    problem = Problem.from_targets(np.asarray(m.targets_m, dtype=float), start)
    res = plan(problem, seed=scn.sim.seed)
    pts = [tuple(problem.points[i]) for i in res.tour[1:]]
    return wpl.waypoints(pts, accept_m=m.accept_m) + [wpl.MissionItem(*start, param2=m.final_accept_m)]


class _Telemetry:
    """What the robot said, from the robot -> host packet stream."""

    def __init__(self, world: World):
        self.world = world
        self.mode = None
        self.mission_state = None
        self.complete_t = None
        self.fault_t = None
        self.step_cycles: list[int] = []
        self.reset_causes: list[int] = []   # SUR_STATUS.reset_cause, each change
        self.local_pos = None               # (t, (x, y, z) estimate, (x, y, z) truth)
        self.reached: dict[int, float] = {}
        self.texts: list[tuple[float, str]] = []
        self.avoid: list[tuple] = []        # SUR_AVOIDANCE: (t, state, t_zone, t_left, t_right, clearance)
        self.track: list[tuple] = []        # SUR_TRACK: the obstacle table's entries (belief.entry)

    def __call__(self, t: float, m) -> None:
        kind = m.get_type()
        if kind == "SUR_AVOIDANCE":
            self.avoid.append((t, int(m.state), m.t_zone, m.t_left, m.t_right, m.clearance))
            return
        if kind == "SUR_TRACK":
            self.track.append(belief_entry(t, m))
            return
        if kind == "SUR_STATUS":
            self.mode = m.mode
            self.step_cycles.append(int(m.step_cycles))
            if not self.reset_causes or self.reset_causes[-1] != m.reset_cause:
                self.reset_causes.append(int(m.reset_cause))
            if m.mode == SUR_MODE_DONE and self.complete_t is None:
                self.complete_t = t
            if m.mode == SUR_MODE_FAULT and self.fault_t is None:
                self.fault_t = t
        elif kind == "MISSION_CURRENT":
            self.mission_state = getattr(m, "mission_state", None)
            if self.mission_state == MAV_STATE_COMPLETE and self.complete_t is None:
                self.complete_t = t
        elif kind == "HEARTBEAT" and m.get_srcSystem() != 255:
            if m.custom_mode == SUR_MODE_FAULT and self.fault_t is None:
                self.fault_t = t
        elif kind == "LOCAL_POSITION_NED":
            self.local_pos = (t, (m.x, m.y, m.z), tuple(self.world.state.p.tolist()))
        elif kind == "MISSION_ITEM_REACHED":
            self.reached.setdefault(int(m.seq), t)
        elif kind == "STATUSTEXT":
            self.texts.append((round(t, 3), m.text))


class _Recorder:
    """Truth and obstacle logs, clearances, contacts, the mission window's path."""

    def __init__(self, world: World):
        self.world = world
        self.truth_every = max(1, round(1.0 / (TRUTH_HZ * world.dt)))
        self.obst_every = max(1, round(1.0 / (OBSTACLES_HZ * world.dt)))
        self.truth: list[tuple] = []
        self.obstacles: list[tuple] = []
        self.min_clearance = math.inf
        self.collisions = 0
        self.collision_t: list[tuple[float, int]] = []   # (t, obstacle) of each contact's start
        self._in_contact = [False] * len(world.env.obstacles)
        self.window_open = False
        self.path_length = 0.0
        self._last_p = None
        self.targets: list[dict] = []       # {seq, p, radius, miss, t}
        self.clearance: list[tuple[float, float]] = []   # (t, the smallest true surface clearance)
        self._sample(world)
        self._sample_obstacles(world)

    def set_targets(self, items, wp_radius: float) -> None:
        for seq, it in enumerate(items):
            if it.command in POSITION_COMMANDS:
                r = it.param2 if it.command == 16 and it.param2 > 0 else wp_radius
                self.targets.append({"seq": seq, "p": np.array([it.x, it.y, it.z]), "radius": float(r),
                                     "miss": math.inf, "t": None})

    def _sample_obstacles(self, w: World) -> None:
        for i, o in enumerate(w.env.obstacles):
            c = o.position(w.t)
            self.obstacles.append((w.t, i, o.shape, *c.tolist(), o.radius_m, o.height_m))

    def _sample(self, w: World) -> None:
        s = w.state
        roll, pitch, yaw = s.euler()
        self.truth.append((w.t, *s.p.tolist(), roll, pitch, yaw, *s.v.tolist(), *s.w.tolist(),
                           *s.thrust_n.tolist(), *s.nozzle_rad.tolist(), *w.servo_us, *w.motor_us))

    def __call__(self, w: World) -> None:
        k = w.k
        if k % self.truth_every == 0:
            self._sample(w)
        if k % self.obst_every == 0:
            self._sample_obstacles(w)
        if w.env.obstacles:
            p = w.state.p.tolist()
            cl = w.env.clearances(p, w.t)
            if w.k % self.truth_every == 0:
                self.clearance.append((w.t, float(min(cl))))
            for i, c in enumerate(cl):
                if c < self.min_clearance:
                    self.min_clearance = c
                if c < 0.0 and not self._in_contact[i]:
                    self._in_contact[i] = True
                    self.collisions += 1
                    self.collision_t.append((w.t, i))
                elif c > RELEASE_M:
                    self._in_contact[i] = False
        if self.window_open:
            p = w.state.p.tolist()
            if self._last_p is not None:
                self.path_length += math.dist(p, self._last_p)
            self._last_p = p


def score_targets(targets: list[dict], truth, t0: float, t1: float) -> None:
    """Fills each target's ``t`` (first entry into its acceptance sphere) and ``miss`` (true
    closest approach) from the truth rows (t, x, y, z, ...) in the mission window [t0, t1],
    in mission order: target k is looked for only after target k-1 was reached (or, if it
    was missed, after its closest approach), and an entry needs the robot outside the sphere
    first, so the return to the start is not "reached" while the robot waits at the start
    (the first target excepted: a robot that starts inside its sphere has reached it)."""
    tr = np.asarray(truth, dtype=float)
    if tr.size == 0:
        return
    tr = tr[(tr[:, 0] >= t0 - 1e-9) & (tr[:, 0] <= t1 + 1e-9)]
    since = 0
    for k, tg in enumerate(targets):
        seg = tr[since:]
        if len(seg) == 0:
            break
        d = np.linalg.norm(seg[:, 1:4] - tg["p"], axis=1)
        k_min = int(np.argmin(d))
        tg["miss"] = float(d[k_min])
        outside = np.nonzero(d > tg["radius"])[0]
        inside = np.nonzero(d <= tg["radius"])[0]
        if k == 0 and len(inside) and inside[0] == 0:
            pass                         # the first target is where the robot starts (e.g. a dive)
        elif len(outside):               # an entry: inside after having been outside
            inside = inside[inside > outside[0]]
        else:
            inside = inside[:0]
        if len(inside):
            tg["t"] = float(seg[inside[0], 0])
            since += int(inside[0])
        else:
            since += k_min


def _set_param(link, mav, name: str, value: float) -> float | None:
    """PARAM_SET and the robot's PARAM_VALUE (the value now in force), None when it never
    answered (an unknown name: the protocol's convention)."""
    for _ in range(2):
        link.send(mav.MAVLink_param_set_message(link.target_system, link.target_component, name.encode(),
                                                float(value), mav.MAV_PARAM_TYPE_REAL32))
        ans = link.recv("PARAM_VALUE", HOST_TIMEOUT_S, pred=lambda m: m.param_id == name)
        if ans is not None:
            return float(ans.param_value)
    return None


def _read_param(link, mav, name: str) -> float | None:
    link.send(mav.MAVLink_param_request_read_message(link.target_system, link.target_component, name.encode(), -1))
    ans = link.recv("PARAM_VALUE", HOST_TIMEOUT_S, pred=lambda m: m.param_id == name)
    return None if ans is None else float(ans.param_value)


class _AvoidCycles:
    """Cycles of each avoidance update on the AVR image: the spans between the GPIOR0 marks 5
    and 6 the firmware writes around it (hal_trace), drained every second of simulated time
    (the simulator keeps 65536 marks)."""

    def __init__(self, backend):
        inner = getattr(backend, "fw", None)
        self.sim = inner if inner is not None and type(inner).__name__ == "AvrSim" else None
        self.spans: list[int] = []      # cycles of each call (an update is done in parts)
        self.updates: list[int] = []    # cycles of each whole update (its calls summed)
        self.steps: list[int] = []      # cycles of each 50 Hz step (GPIOR0 1 -> 2), interrupts included
        self.next_t = 0.0
        self._open = None
        self._step_open = None
        self._last_end = None

    def poll(self, t: float, force: bool = False) -> None:
        if self.sim is None or not hasattr(self.sim, "markers") or (t < self.next_t and not force):
            return
        self.next_t = t + 1.0
        for cycle, value in self.sim.markers():
            if value == 1:
                self._step_open = cycle
            elif value == 2 and self._step_open is not None:
                self.steps.append(cycle - self._step_open)
                self._step_open = None
            elif value == 5:
                self._open = cycle
            elif value == 6 and self._open is not None:
                d = cycle - self._open
                self.spans.append(d)
                # the parts of one update follow each other within a few ms; updates are
                # 80 ms apart (12.5 Hz): a gap of 20 ms (320 000 cycles) starts a new one
                if self._last_end is None or self._open - self._last_end > 320_000:
                    self.updates.append(d)
                else:
                    self.updates[-1] += d
                self._last_end = cycle
                self._open = None


def _command(link, mav, command: int, *params) -> int | None:
    p = list(params) + [0.0] * (7 - len(params))
    for _ in range(3):
        link.send(mav.MAVLink_command_long_message(link.target_system, link.target_component, command, 0, *p))
        ack = link.recv("COMMAND_ACK", HOST_TIMEOUT_S, pred=lambda m: m.command == command)
        if ack is not None:
            return int(ack.result)
    return None


def _result_name(mav, enum: str, value) -> str | None:
    if value is None:
        return None
    e = mav.enums[enum].get(value)
    return e.name if e is not None else str(value)


def run_world(scn: Scenario, backend: Backend, out_dir, camera=None, progress=None, plots: bool = True,
              write_files: bool = True) -> dict:
    """Runs a scenario on an opened backend into out_dir; returns the report (also written).
    plots=False (campaign mode) skips track.png (a stale one in out_dir is removed).
    ``write_files=False`` (campaigns): the same run, nothing written (out_dir may be None; the
    tlogs go to os.devnull), only the report returned."""
    wall0 = time.perf_counter()
    out = Path(out_dir) if write_files else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    mav = dialect.load()
    world = World(scn, backend, camera)
    duration = scn.sim.duration_s
    host_tlog = TlogWriter(out / "host.tlog" if out is not None else os.devnull)
    cam_tlog = TlogWriter(out / "camera.tlog" if out is not None else os.devnull)
    tele = _Telemetry(world)
    rec = _Recorder(world)
    world.tap_up = PacketTap(host_tlog)
    world.tap_down = PacketTap(host_tlog, tele)
    world.camera_tap = PacketTap(cam_tlog)
    world.camera_tap_down = PacketTap(cam_tlog)
    world.observers.append(rec)
    next_progress = [0.0]

    def tick(w):
        if progress is not None and w.t >= next_progress[0]:
            next_progress[0] += 1.0
            progress(w.t, duration)
        if w.t >= duration - 1e-9:
            raise _RunOver()
    world.observers.append(tick)

    ser = SimSerial(world)
    world.host_rx = ser.rx
    link = SimClockLink.over(ser, lambda: world.t)
    host = {"heartbeat": False, "params": {}, "wp_radius_m": None, "mission_upload": None,
            "mission_items": 0, "arm": None, "start": None, "errors": []}
    items = mission_items(scn)
    start_t = None
    over = False
    targets_set = False
    avoid_cycles = _AvoidCycles(backend)
    try:
        try:
            link.wait_heartbeat(3.0)
            host["heartbeat"] = True
            wanted = {AVOID_PARAM: AVOID_CODES[scn.sim.avoid], **scn.robot.params}
            for name, value in wanted.items():
                host["params"][name] = {"sent": value, "robot": _set_param(link, mav, name, value)}
            host["wp_radius_m"] = _read_param(link, mav, "WP_RADIUS")
            if items:
                from sur import mission
                mission.upload(link, items)
                host["mission_upload"] = "accepted"
                host["mission_items"] = len(items)
                arm = _command(link, mav, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
                host["arm"] = _result_name(mav, "MAV_RESULT", arm)
                # The sensors come up within ~2 s of power-on (the IMU is configured first):
                # a start refused for a sensor is tried again, as the lab would, for 5 s.
                res = _command(link, mav, mav.MAV_CMD_MISSION_START, 0.0, 0.0)
                t_first = world.t
                while res == mav.MAV_RESULT_DENIED and world.t - t_first < START_RETRY_S:
                    link.recv("NO_SUCH_MESSAGE", 0.5)
                    res = _command(link, mav, mav.MAV_CMD_MISSION_START, 0.0, 0.0)
                host["start"] = _result_name(mav, "MAV_RESULT", res)
                if res == mav.MAV_RESULT_ACCEPTED:
                    start_t = world.t
                    rec.window_open = True
        except (LinkError, SurError) as e:      # LinkTimeout, MissionRejected: the run goes on
            host["errors"].append(f"t={world.t:.3f} s: {e}")
            if host["mission_upload"] is None and items:
                host["mission_upload"] = str(e)
        world.host_rx = None                    # the host stops listening; the tlog goes on
        ser.rx.clear()
        rec.set_targets(items, host["wp_radius_m"] or DEFAULT_WP_RADIUS_M)
        targets_set = True
        if start_t is not None:
            rec._last_p = world.state.p.tolist()
        # ---- the run proper
        while True:
            end = duration
            if tele.complete_t is not None:
                end = min(end, tele.complete_t + COMPLETE_GRACE_S)
            if tele.fault_t is not None and start_t is not None:
                end = min(end, tele.fault_t + FAULT_GRACE_S)
            if world.t >= end - 1e-9:
                break
            if tele.complete_t is not None and rec.window_open and start_t is not None:
                rec.window_open = False
            world.step()
            avoid_cycles.poll(world.t)
        avoid_cycles.poll(world.t, force=True)
    except _RunOver:
        over = True
    finally:
        host_tlog.close()
        cam_tlog.close()
        link.close()

    if not targets_set:                         # the time ran out during the setup
        rec.set_targets(items, host["wp_radius_m"] or DEFAULT_WP_RADIUS_M)
    complete = tele.complete_t is not None and start_t is not None
    if start_t is not None:
        score_targets(rec.targets, rec.truth, start_t, tele.complete_t if complete else world.t)
    if complete:
        result = "collision" if rec.collisions else "complete"
    elif tele.fault_t is not None and start_t is not None:
        result = "fault"
    else:
        result = "timeout"
    mission_time = None
    if start_t is not None:
        mission_time = (tele.complete_t if complete else world.t) - start_t
    end_err = None
    if tele.local_pos is not None:
        _, est, tru = tele.local_pos
        end_err = [float(e - t) for e, t in zip(est, tru)]
    steps = [c for c in tele.step_cycles]
    report = {
        "scenario": str(scn.path), "backend": backend.name, "seed": scn.sim.seed, "camera": scn.sim.camera,
        "avoid": scn.sim.avoid, "sim_time_s": round(world.t, 6), "wall_time_s": round(time.perf_counter() - wall0, 3),
        "result": result,
        "targets": [{"seq": tg["seq"], "x_m": float(tg["p"][0]), "y_m": float(tg["p"][1]), "z_m": float(tg["p"][2]),
                     "accept_m": tg["radius"], "reached": tg["t"] is not None,
                     "t_s": None if tg["t"] is None else round(tg["t"], 6),
                     "miss_m": None if not math.isfinite(tg["miss"]) else round(tg["miss"], 6),
                     "reported_t_s": tele.reached.get(tg["seq"])} for tg in rec.targets],
        "path_length_m": round(rec.path_length, 6) if start_t is not None else None,
        "mission_time_s": None if mission_time is None else round(mission_time, 6),
        "min_clearance_m": round(rec.min_clearance, 6) if math.isfinite(rec.min_clearance) else None,
        "collisions": rec.collisions,
        "collisions_at": [{"t_s": round(t, 6), "obstacle": i} for t, i in rec.collision_t],
        "contacts": world.env.contacts, "contacts_by_surface": dict(world.env.contacts_by_surface),
        "end_position_error_m": end_err,
        "firmware": {"step_cycles_max": max(steps) if steps else None,
                     "step_cycles_mean": round(float(np.mean(steps)), 1) if steps else None,
                     "status_messages": len(steps), "reset_causes": tele.reset_causes,
                     "step_cycles_marked_max": max(avoid_cycles.steps) if avoid_cycles.steps else None,
                     "step_cycles_marked_p99": (int(np.percentile(avoid_cycles.steps, 99))
                                                if avoid_cycles.steps else None),
                     "avoid_updates": len(avoid_cycles.updates) if avoid_cycles.sim is not None else None,
                     "avoid_call_cycles_max": max(avoid_cycles.spans) if avoid_cycles.spans else None,
                     "avoid_update_cycles_max": max(avoid_cycles.updates) if avoid_cycles.updates else None,
                     "avoid_update_cycles_mean": (round(float(np.mean(avoid_cycles.updates)), 1)
                                                  if avoid_cycles.updates else None)},
        "mission_start_t_s": start_t, "mission_complete_t_s": tele.complete_t, "fault_t_s": tele.fault_t,
        "host": host, "faults_injected": world.faults_fired,
        "faults_not_applied": sorted(f for f, need in (("hang_at_s", "inject_hang"), ("depth_fail_at_s", "ms5837"))
                                     if f in world.faults_fired and need in backend.missing),
        "backend_missing": backend.missing, "bytes_dropped": {"imu": backend.dropped[2], "camera": backend.dropped[1],
                                                              "host": backend.dropped[0]},
        "imu": {"baud": world.jy.baud, "rate_hz": world.jy.rate_hz, "commands": len(world.jy.commands)},
        "statustext": tele.texts[-20:],
        "tlog_packets": {"host": host_tlog.packets, "camera": cam_tlog.packets},
        "ended_by": "duration" if over or world.t >= duration - 1e-9 else ("complete" if complete else "fault"),
    }
    if out is None:
        return report
    _write_csv(out / "truth.csv", TRUTH_COLUMNS, rec.truth)
    _write_csv(out / "obstacles.csv", OBSTACLE_COLUMNS, rec.obstacles)
    if plots:
        from .plots import avoid_png, track_png
        (out / "track.png").write_bytes(track_png(scn, rec, world))
        if world.env.obstacles:
            (out / "avoid.png").write_bytes(avoid_png(scn, rec, tele, start_t))
    else:
        (out / "track.png").unlink(missing_ok=True)
        (out / "avoid.png").unlink(missing_ok=True)
    (out / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    return report


TRUTH_COLUMNS = ("t_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad,vx_mps,vy_mps,vz_mps,p_rps,q_rps,r_rps,"
                 "thrust0_n,thrust1_n,thrust2_n,thrust3_n,nozzle0_rad,nozzle1_rad,nozzle2_rad,nozzle3_rad,"
                 "servo0_us,servo1_us,servo2_us,servo3_us,motor0_us,motor1_us,motor2_us,motor3_us").split(",")
OBSTACLE_COLUMNS = "t_s,id,shape,x_m,y_m,z_m,radius_m,height_m".split(",")


def _write_csv(path: Path, header, rows) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([f"{v:.6f}" if isinstance(v, float) else v for v in r])


def run_scenario(scn: Scenario, out_dir, backend: str | None = None, camera_factory=None, progress=None,
                 plots: bool = True, write_files: bool = True) -> dict:
    """Power on the scenario's backend (or ``backend``), run, close. Raises SimError.
    camera_factory(scn) -> runner (hil.sim.camera); default: the one registered for sim.camera.
    plots=False (campaign mode): no track.png, every other file as usual.
    ``write_files=False``: only the report is returned, no file is written (campaign trials)."""
    if camera_factory is None:
        from .camera import factory_for
        camera_factory = factory_for(scn.sim.camera)
    if scn.sim.camera != "off" and camera_factory is None:
        raise SimError(f"{scn.path}: sim.camera = {scn.sim.camera!r} needs the camera emulation, which this "
                       f"build does not have yet; run with --set 'sim.camera=\"off\"'")
    kind = backend or scn.sim.backend
    try:
        fw = open_backend(kind)
    except Exception as e:      # a missing image or build: the user can act on the message
        raise SimError(f"cannot power on the {kind} backend: {e}") from None
    camera = None
    try:
        camera = camera_factory(scn) if camera_factory is not None else None
        return run_world(scn, fw, out_dir, camera=camera, progress=progress, plots=plots, write_files=write_files)
    finally:
        if camera is not None and callable(getattr(camera, "close", None)):
            camera.close()
        fw.close()
