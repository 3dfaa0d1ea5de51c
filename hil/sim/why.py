"""``sur-sim why RUN T``: why the robot did what it did at T, from what it told the host.

The avoidance's decision is replayed with the firmware's own code (avoid.c through cffi,
hil.core_units) on what the robot reported in ``host.tlog``, the file ``sur monitor --tlog``
records beside the pool as well as the one ``sur-sim run`` writes:

- the robot: its own estimate (LOCAL_POSITION_NED, ATTITUDE's heading and yaw rate),
  interpolated to each update;
- the target: the uploaded mission (MISSION_ITEM_INT) and the current item
  (MISSION_CURRENT); the avoidance runs while the mission is active and the item not reached
  (the guidance's GOTO phase), the desired course is the line of sight to the item at the
  guidance's speed (slower within GUIDE_SLOW_R);
- the obstacle table: SUR_TRACK, each entry told at least every 0.4 s (app.c), kept while it
  is told (hil.sim.belief.HEARD_S), one table slot per camera track id;
- the parameters: the PARAM_VALUEs the robot sent, else the firmware's defaults (params.c),
  which the robot holds unless someone set them before (``--param NAME=VALUE`` to say).

The replay starts ``window`` seconds before T with a fresh avoidance state and runs its 12.5
Hz updates to T, so the side's hysteresis and the end condition's hold have their history. A
manoeuvre the robot was in at T - window is replayed from its start: the replay begins at the
robot's last report before then that it was clear. Begun in the middle, a fresh state takes
its own side, and the replay follows another manoeuvre than the robot's (cross90_left at
0.05 m/s, seed 24, T 13.2 s: 25 % agreement from 3.2 s, 96 % from the last clear report at
2.2 s). Not from a report of watching: the replay, on the 50 Hz frames' times, runs about a
report ahead of the 10 Hz telemetry, and may have taken its side there already (27 %).
It is a reconstruction: the table's report counts (the young-track rule) come from
camera.tlog when it is there (else tracks count as mature), the firmware's updates run on its
50 Hz estimate rather than the 10 Hz telemetry. ``agreement`` says how often the replayed
state is the state the robot reported (SUR_AVOIDANCE) over the window: low agreement says
the explanation is not to be trusted. The code replayed is this tree's avoid.c: a tlog of
another firmware version is explained by today's rules (seed 12 of Figs. 32-33, swum by the
firmware before the passage rule, agrees in 84 % of its updates, against 96-97 % for runs
of the firmware replayed).

Where the run has truth.csv and obstacles.csv (a simulated run), the explanation adds the
truth at T: the robot's true position and each entry's nearest true obstacle.
"""

from __future__ import annotations

import bisect
import csv
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sur import dialect
from sur.mission import decode_item

from . import belief
from .hostlink import read_tlog
from .plots import AVOID_STATES as STATES
from .run import POSITION_COMMANDS

__all__ = ["WhyError", "Run", "Step", "load_run", "replay", "explain", "plot_png", "STATES", "UPDATE_S"]

UPDATE_S = 0.08                 # ctl.c: every 4th 50 Hz step
TRACK_S = 0.1                   # app.c: one SUR_TRACK every 5th step, the used entries in turn
TRACK_SLACK_S = 0.06
MISSION_STATE_ACTIVE = 3
IDLE_STATES = (0,)             # SUR_AVOIDANCE: clear (no obstacle in conflict)
EMERGENCY = 3                  # SUR_AVOIDANCE: emergency (sur.xml SUR_AVOID_STATE_EMERGENCY)
LOS_MIN_M = 0.05                # guide.h: nearer than this the line of sight keeps its heading
NEAR_M = 2.5                    # true obstacles this near the robot are listed (obst.h OBST_VIEW_FAR_M)
# the parameters the replay needs (avoid_cfg_t and the guidance's speed)
PARAM_NAMES = ["AVOID_MODE", "AVOID_K", "AVOID_KSIG", "AVOID_W_MAX", "AVOID_A_MAX", "CRUISE_SPD", "GUIDE_SLOW_R",
               "GUIDE_V_MIN", "WV_X_MIN", "WV_X_MAX", "WV_Y_MIN", "WV_Y_MAX", "WV_Z_MIN", "WV_Z_MAX"]


class WhyError(Exception):
    """The run cannot be explained as asked (no host.tlog, T outside the run, ...)."""


def _firmware_dir() -> Path:
    from hil.backends import native_build
    return native_build.FW


def firmware_defaults() -> dict[str, float]:
    """The parameters' defaults, read from the firmware's table (params.c)."""
    text = (_firmware_dir() / "core" / "params.c").read_text()
    return {m[1]: float(m[2]) for m in re.finditer(r'\[PARAM_\w+\]\s*=\s*\{"(\w+)",\s*([-+0-9.eE]+)f?', text)}


def firmware_constants(header: str = "avoid.h", prefix: str = "AVOID_") -> dict[str, float]:
    """A core header's numeric constants of one prefix (by default avoid.h's AVOID_MARGIN_M,
    AVOID_HOLD_S, ...)."""
    text = (_firmware_dir() / "core" / header).read_text()
    pat = r"#define\s+(" + re.escape(prefix) + r"\w+)\s+([-+0-9.eE]+)[fu]?\b"
    return {m[1]: float(m[2]) for m in re.finditer(pat, text)}


@dataclass
class Run:
    """What host.tlog holds that the replay needs (times in s of the tlog's clock)."""
    path: Path
    pos: np.ndarray                      # t, x, y, z (the robot's estimate, W)
    att: np.ndarray                      # t, yaw (unwrapped), yaw rate
    tracks: list                         # (t, SUR_TRACK message), in time order
    reports: list                        # (t, state, obstacle id, t_zone, t_left, t_right, yaw_cmd) of SUR_AVOIDANCE
    items: dict                          # seq -> (x, y, z) of the position items
    current: list                        # (t, seq, mission_state) of MISSION_CURRENT
    reached: list                        # (t, seq) of MISSION_ITEM_REACHED
    texts: list                          # (t, text) of STATUSTEXT
    params: dict                         # name -> value the replay uses
    param_source: dict                   # name -> "robot" | "default" | "given"
    clock_s: float                       # tlog time - autopilot time (its messages' time_boot_ms)
    camera_counts: dict | None = None    # camera track id -> sorted report times (camera.tlog)
    t_end: float = 0.0
    truth: np.ndarray | None = None      # t, x, y, z, yaw (truth.csv)
    obstacles: dict = field(default_factory=dict)   # true id -> array t, x, y, radius


def _robot(m) -> bool:
    return m.get_srcSystem() != 255       # the host tool's own messages are 255 (sur.link)


def load_run(run_dir, given: dict[str, float] | None = None) -> Run:
    run_dir = Path(run_dir)
    tlog = run_dir / "host.tlog" if run_dir.is_dir() else run_dir
    if not tlog.is_file():
        raise WhyError(f"{run_dir}: no host.tlog (a run folder of sur-sim run, or a .tlog of sur monitor)")
    pos, att, tracks, reports, current, reached, texts = [], [], [], [], [], [], []
    items: dict[int, tuple] = {}
    robot_params: dict[str, float] = {}
    clock = []
    mav = dialect.load()
    try:
        for t, m in read_tlog(tlog):
            ty = m.get_type()
            if ty == "MISSION_ITEM_INT":
                if not _robot(m) and m.command in POSITION_COMMANDS:
                    it = decode_item(mav, m)
                    items[m.seq] = (it.x, it.y, it.z)
                continue
            if not _robot(m):
                continue
            if ty == "LOCAL_POSITION_NED":
                pos.append((t, m.x, m.y, m.z))
            elif ty == "ATTITUDE":
                att.append((t, m.yaw, m.yawspeed))
                clock.append(t - m.time_boot_ms * 1e-3)
            elif ty == "SUR_TRACK":
                tracks.append((t, m))
            elif ty == "SUR_AVOIDANCE":
                reports.append((t, int(m.state), int(m.obstacle_id), m.t_zone, m.t_left, m.t_right, m.yaw_cmd))
            elif ty == "MISSION_CURRENT":
                current.append((t, int(m.seq), int(m.mission_state)))
            elif ty == "MISSION_ITEM_REACHED":
                reached.append((t, int(m.seq)))
            elif ty == "STATUSTEXT":
                texts.append((t, m.text))
            elif ty == "PARAM_VALUE":
                robot_params[m.param_id] = float(m.param_value)
    except (IndexError, ValueError) as e:
        raise WhyError(f"{tlog}: not a readable .tlog ({e})") from None
    if len(pos) < 2 or len(att) < 2:
        raise WhyError(f"{tlog}: no position and attitude telemetry from the robot")
    defaults = firmware_defaults()
    params, source = {}, {}
    given = dict(given or {})
    unknown = sorted(set(given) - set(defaults))
    if unknown:
        raise WhyError(f"--param: no such parameter: {', '.join(unknown)}")
    for name in PARAM_NAMES:
        if name in given:
            params[name], source[name] = float(given[name]), "given"
        elif name in robot_params:
            params[name], source[name] = robot_params[name], "robot"
        else:
            params[name], source[name] = defaults[name], "default"
    a = np.array(att, dtype=float)
    a[:, 1] = np.unwrap(a[:, 1])
    run = Run(path=run_dir, pos=np.array(pos, dtype=float), att=a, tracks=tracks, reports=reports, items=items,
              current=current, reached=reached, texts=texts, params=params, param_source=source,
              clock_s=float(np.median(clock)), t_end=max(pos[-1][0], att[-1][0]))
    if run_dir.is_dir():
        _load_camera(run, run_dir / "camera.tlog")
        _load_truth(run, run_dir)
    return run


def _load_camera(run: Run, path: Path) -> None:
    if not path.is_file():
        return
    counts: dict[int, list] = {}
    for t, m in read_tlog(path):
        if m.get_type() == "SUR_OBSTACLE":
            counts.setdefault(int(m.id), []).append(t)
    run.camera_counts = counts


def _load_truth(run: Run, run_dir: Path) -> None:
    tp, op = run_dir / "truth.csv", run_dir / "obstacles.csv"
    if tp.is_file():
        with open(tp) as f:
            rows = [(float(r["t_s"]), float(r["x_m"]), float(r["y_m"]), float(r["z_m"]), float(r["yaw_rad"]))
                    for r in csv.DictReader(f)]
        if rows:
            run.truth = np.array(rows)
    if op.is_file():
        obs: dict[int, list] = {}
        with open(op) as f:
            for r in csv.DictReader(f):
                obs.setdefault(int(r["id"]), []).append((float(r["t_s"]), float(r["x_m"]), float(r["y_m"]),
                                                         float(r["radius_m"])))
        run.obstacles = {k: np.array(v) for k, v in obs.items()}


@dataclass
class Entry:
    slot: int
    id: int
    x: float          # extrapolated to the update, as avoid.c moves it
    y: float
    z: float
    vx: float
    vy: float
    radius: float
    sigma_pos: float
    sigma_vel: float
    age_s: float      # since its last report (moved on for at most AVOID_EXTRAP_S of it)
    dynamic: bool
    reports: int


@dataclass
class Step:
    """One replayed update."""
    t: float
    active: bool                 # the avoidance ran (mission active, item not reached)
    seq: int
    robot: tuple                 # x, y, z, yaw, yaw rate (the estimate)
    des: tuple                   # des_x, des_y, des_yaw, des_speed
    state: int
    side: int
    side_id: int                 # the obstacle the side was taken against
    obst_id: int
    t_zone: float
    t_left: float
    t_right: float
    yaw_cmd: float
    clearance: float
    flips: int
    t_end_s: float
    entries: list                # Entry per table slot used
    geo: list                    # per slot: (in_way, px, py, r, rv, in conflict)
    sides: tuple                 # (yaw, worst time) of the best left (0) and right (1) candidate, or None
    prim: int
    skip: bool


def _interp(arr: np.ndarray, t: float) -> np.ndarray:
    return np.array([np.interp(t, arr[:, 0], arr[:, k]) for k in range(1, arr.shape[1])])


def _t(row) -> float:
    return row[0]


def _last(rows: list, t: float):
    """The last row of (t, ...) rows at or before t, or None."""
    i = bisect.bisect_right(rows, t, key=_t)
    return rows[i - 1] if i else None


def _mission_at(run: Run, t: float) -> tuple[int, bool]:
    """(current seq, avoidance running) at t: the mission active and the item not reached
    since it became current."""
    i = bisect.bisect_right(run.current, t, key=_t)
    if i == 0:
        return -1, False
    seq, state = run.current[i - 1][1:]
    if state != MISSION_STATE_ACTIVE or seq not in run.items:
        return seq, False
    k = i - 1
    while k > 0 and run.current[k - 1][1] == seq:
        k -= 1
    since = run.current[k][0]
    return seq, not any(s == seq and since - 0.5 <= tr <= t for tr, s in run.reached)


def _table(run: Run, ffi, tab, slots: dict, t: float, now_ms: int, extrap_s: float) -> list[Entry]:
    """Fill the cffi table with the entries told within HEARD_S before t (stable slots per id)."""
    lo = bisect.bisect_left(run.tracks, t - belief.HEARD_S, key=_t)
    hi = bisect.bisect_right(run.tracks, t, key=_t)
    told = {}
    for ts, m in run.tracks[lo:hi]:
        told[int(m.id)] = (ts, m)
    # app.c tells the used entries in turn, one every TRACK_S: an entry not told for a whole
    # turn (TRACK_S times the entries told lately) has left the table
    turn = TRACK_S * len(told) + TRACK_SLACK_S
    last = {tid: m for tid, (ts, m) in told.items() if t - ts <= turn}
    for tid in [k for k in slots if k not in last]:
        del slots[tid]
    for tid in sorted(last):
        if tid not in slots:
            free = [i for i in range(4) if i not in slots.values()]
            if not free:
                continue
            slots[tid] = free[0]
    out = []
    for i in range(4):
        tab.o[i].used = False
    for tid, i in slots.items():
        m = last[tid]
        o = tab.o[i]
        o.p = [m.x, m.y, m.z]
        o.v = [m.vx, m.vy, m.vz]
        o.radius_m, o.half_height_m, o.sigma_pos_m, o.sigma_vel_mps = m.radius, m.half_height, m.sigma_pos, m.sigma_vel
        o.t_ms, o.id, o.flags, o.used, o.lost = m.time_boot_ms, tid, m.flags, True, False
        n = 255
        if run.camera_counts is not None:
            tc = run.camera_counts.get(tid, [])
            n = min(255, bisect.bisect_right(tc, t))
        o.n = n
        age = max(0.0, (now_ms - m.time_boot_ms) * 1e-3)
        ea = min(age, extrap_s)              # avoid.c moves an entry on for AVOID_EXTRAP_S at most
        out.append(Entry(slot=i, id=tid, x=m.x + m.vx * ea, y=m.y + m.vy * ea, z=m.z, vx=m.vx, vy=m.vy,
                         radius=m.radius, sigma_pos=m.sigma_pos, sigma_vel=m.sigma_vel, age_s=age,
                         dynamic=bool(m.flags & 1), reports=n))
    return out


def replay_start(run: Run, t: float, window_s: float) -> float:
    """Where the replay of the window before t begins: t - window_s, or earlier, at the robot's
    last report of being clear before it, so that a manoeuvre in progress is replayed from its
    start (the run's start if the robot never reported clear)."""
    t0 = max(run.pos[0, 0], t - window_s)
    at = i = bisect.bisect_right(run.reports, t0, key=_t)
    while i > 0 and run.reports[i - 1][1] not in IDLE_STATES:
        i -= 1
    if i == at:
        return t0                      # clear at t0 (or nothing reported before it)
    return run.reports[i - 1][0] if i > 0 else float(run.pos[0, 0])


def replay(run: Run, t: float, window_s: float = 10.0) -> list[Step]:
    """The avoidance's updates from t - window_s (or the start of the manoeuvre the robot was in
    then, replay_start) to t, with the firmware's code."""
    if not run.pos[0, 0] <= t <= run.t_end:
        raise WhyError(f"T = {t:g} s is outside the run's telemetry ({run.pos[0, 0]:.1f} .. {run.t_end:.1f} s)")
    if window_s <= 0:
        raise WhyError(f"--window must be > 0, not {window_s:g}")
    from hil import core_units
    u = core_units.load()
    ffi, lib = u.ffi, u.lib
    p, k = run.params, firmware_constants()
    cfg = ffi.new("avoid_cfg_t *", {
        "mode": int(p["AVOID_MODE"]), "k_timing": p["AVOID_K"], "k_sigma": p["AVOID_KSIG"],
        "margin_m": k["AVOID_MARGIN_M"], "w_max": p["AVOID_W_MAX"], "a_max": p["AVOID_A_MAX"],
        "hold_s": k["AVOID_HOLD_S"], "speed_mps": p["CRUISE_SPD"],
        "x_min": p["WV_X_MIN"], "x_max": p["WV_X_MAX"], "y_min": p["WV_Y_MIN"], "y_max": p["WV_Y_MAX"],
        "z_min": p["WV_Z_MIN"], "z_max": p["WV_Z_MAX"]})
    av = ffi.new("avoid_t *")
    lib.avoid_init(av)
    tab = ffi.new("obst_table_t *")
    lib.obst_init(tab)
    slots: dict[int, int] = {}
    steps: list[Step] = []
    t0 = replay_start(run, t, window_s)
    n = int(math.floor((t - t0) / UPDATE_S + 1e-9))
    last_seq, was_active, last_ms = None, False, None
    for i in range(n + 1):
        s = t - (n - i) * UPDATE_S
        seq, active = _mission_at(run, s)
        x, y, z = _interp(run.pos, s)
        yaw, rate = _interp(run.att, s)
        yaw = math.remainder(yaw, 2 * math.pi)
        now_ms = int(round((s - run.clock_s) * 1000.0))
        entries = _table(run, ffi, tab, slots, s, now_ms, k["AVOID_EXTRAP_S"])
        des = (0.0, 0.0, yaw, 0.0)
        cur = _last(run.current, s)
        if was_active and (cur is None or cur[2] != MISSION_STATE_ACTIVE):
            lib.avoid_reset(av)               # the mission stopped (ctl_set_mode)
        if active:
            if seq != last_seq:
                lib.avoid_target_changed(av)
            tx, ty, tz = run.items[seq]
            dx, dy = tx - x, ty - y
            dh = math.hypot(dx, dy)
            v = p["CRUISE_SPD"]
            if 0.0 < p["GUIDE_SLOW_R"] and dh < p["GUIDE_SLOW_R"]:
                v = max(p["CRUISE_SPD"] * dh / p["GUIDE_SLOW_R"], p["GUIDE_V_MIN"])
            inv = 1.0 / dh if dh > 1e-3 else 0.0
            des = (dx * inv, dy * inv, math.atan2(dy, dx) if dh > LOS_MIN_M else yaw, v if inv > 0 else 0.0)
            robot = ffi.new("avoid_robot_t *", {"x": x, "y": y, "z": z, "yaw": yaw, "yaw_rate": rate,
                                                "des_x": des[0], "des_y": des[1], "des_yaw": des[2],
                                                "des_speed": des[3]})
            dt = UPDATE_S if last_ms is None or not was_active else (now_ms - last_ms) * 1e-3
            lib.avoid_update(av, cfg, tab, robot, tx, ty, tz, tz, now_ms, dt)
            last_ms = now_ms
            last_seq = seq
        w = av.w
        geo = []
        for e in entries:
            g = w.g[e.slot]
            geo.append((bool(g.in_way), g.px, g.py, g.r, g.rv, bool(w.conflicts >> e.slot & 1) and active))
        sides = tuple((w.s_yaw[j], w.s_t[j]) if w.s_t[j] > -2.0 else None for j in (0, 1))
        steps.append(Step(t=s, active=active, seq=seq, robot=(x, y, z, yaw, rate), des=des, state=int(av.state),
                          side=int(av.side), side_id=int(av.side_id), obst_id=int(av.obst_id), t_zone=av.t_zone,
                          t_left=av.t_left, t_right=av.t_right, yaw_cmd=av.yaw_cmd, clearance=av.clearance_m,
                          flips=int(av.flips), t_end_s=av.t_end_s, entries=entries, geo=geo,
                          sides=sides if active and av.state != 0 else (None, None), prim=int(w.prim),
                          skip=bool(w.skip)))
        was_active = active
    return steps


def reported_state(run: Run, t: float):
    """The last SUR_AVOIDANCE at or before t (its row) or None."""
    return _last(run.reports, t)


def agreement(run: Run, steps: list[Step]) -> tuple[float, int]:
    """(fraction of the replayed updates, while the avoidance ran, whose state is the robot's
    last reported one, number of such updates)."""
    n = same = 0
    for s in steps:
        if not s.active:
            continue
        r = reported_state(run, s.t)
        if r is None:
            continue
        n += 1
        same += r[1] == s.state
    return (same / n if n else float("nan")), n


def _fmt(v: float, unit: str = "s") -> str:
    return "inf" if not math.isfinite(v) else f"{v:.2f} {unit}"


def _deg(rad: float) -> str:
    return f"{math.degrees(rad):.0f} deg"


def _truth_at(run: Run, t: float):
    if run.truth is None:
        return None
    return _interp(run.truth, t)


def _true_obstacles(run: Run, t: float, near: tuple[float, float] | None = None) -> list[tuple]:
    """The true obstacles at t (id, x, y, radius), those within NEAR_M of ``near`` if given."""
    out = []
    for oid, a in run.obstacles.items():
        if a[0, 0] <= t <= a[-1, 0] + 0.2:
            x, y, r = _interp(a, t)
            if near is None or math.hypot(x - near[0], y - near[1]) <= NEAR_M:
                out.append((oid, x, y, r))
    return out


def explain(run: Run, steps: list[Step], window_s: float) -> str:
    """The explanation of the last step, as text."""
    s = steps[-1]
    p, k = run.params, firmware_constants()
    horizon = k["AVOID_HORIZON_S"]
    out = io.StringIO()
    w = out.write
    frac, n = agreement(run, steps)
    w(f"{run.path}: t = {s.t:.2f} s (autopilot {s.t - run.clock_s:.2f} s)\n")
    rep = reported_state(run, s.t)
    if rep is not None:
        w(f"robot reported (SUR_AVOIDANCE at {rep[0]:.2f} s): {STATES[rep[1]] if rep[1] < len(STATES) else rep[1]}"
          f", obstacle {rep[2] if rep[2] != 255 else '-'}, t_zone {_fmt(rep[3])}, t_L {_fmt(rep[4])}, "
          f"t_R {_fmt(rep[5])}, yaw_cmd {_deg(rep[6])}\n")
    else:
        w("robot reported: no SUR_AVOIDANCE yet\n")
    span = s.t - steps[0].t
    since = "" if span <= window_s + UPDATE_S else f", from {steps[0].t:.2f} s, before the robot's manoeuvre began"
    w(f"replayed (avoid.c, {span:.1f} s of 12.5 Hz updates before t{since}): {STATES[s.state]}, "
      f"obstacle {s.obst_id if s.obst_id != 255 else '-'}, side "
      f"{ {1: 'right', -1: 'left', 0: '-'}[s.side]}, yaw_cmd {_deg(s.yaw_cmd)}\n")
    w(f"agreement with the reported state over the window: "
      f"{'n/a' if n == 0 else f'{100 * frac:.0f} % of {n} updates'}\n")
    x, y, z, yaw, rate = s.robot
    w(f"\nrobot (its estimate): x {x:.2f} y {y:.2f} z {z:.2f} m, heading {_deg(yaw)}, yaw rate "
      f"{math.degrees(rate):.0f} deg/s\n")
    tr = _truth_at(run, s.t)
    if tr is not None:
        w(f"robot (truth):        x {tr[0]:.2f} y {tr[1]:.2f} z {tr[2]:.2f} m, heading {_deg(tr[3])} "
          f"(estimate off by {math.hypot(x - tr[0], y - tr[1]):.2f} m)\n")
    if not s.active:
        w(f"mission item {s.seq}: the avoidance is not running (mission not active, or the item reached)\n")
    else:
        tx, ty, tz = run.items[s.seq]
        w(f"mission item {s.seq} at ({tx:.2f}, {ty:.2f}, {tz:.2f}) m: desired course {_deg(s.des[2])} at "
          f"{s.des[3]:.3f} m/s\n")
    w(f"\nobstacle table ({len(s.entries)} entries, positions moved on to t with their velocities):\n")
    trues = _true_obstacles(run, s.t)
    for e, (in_way, px, py, r, rv, conf) in zip(s.entries, s.geo):
        dist = math.hypot(e.x - x, e.y - y)
        w(f"  id {e.id:3d}: at ({e.x:.2f}, {e.y:.2f}) m, {dist:.2f} m away, v ({e.vx:+.3f}, {e.vy:+.3f}) m/s "
          f"(sigma {e.sigma_vel:.3f}), {'dynamic' if e.dynamic else 'static'}, r {e.radius:.2f} m, "
          f"last report {e.age_s:.1f} s ago, {e.reports if e.reports < 255 else '255+'} reports\n")
        if in_way:
            w(f"          zone radius {r:.2f} m (R_B + R_O + R_T + sigma), velocity inflation {rv:.3f} m/s; "
              f"{'IN CONFLICT' if conf else 'no conflict'}{' (the primary)' if conf and e.slot == s.prim else ''}\n")
        elif s.active:
            w("          not in the way (out of the pool, or over / under it)\n")
        if trues:
            oid, ox, oy, orad = min(trues, key=lambda o: math.hypot(o[1] - e.x, o[2] - e.y))
            off = math.hypot(ox - e.x, oy - e.y)
            w(f"          truth: nearest obstacle {oid} at ({ox:.2f}, {oy:.2f}) m, {off:.2f} m from the entry\n")
    if tr is not None:
        for oid, ox, oy, orad in _true_obstacles(run, s.t, near=(tr[0], tr[1])):
            if not any(math.hypot(ox - e.x, oy - e.y) < belief.MATCH_M for e in s.entries):
                w(f"  (not in the table: true obstacle {oid} at ({ox:.2f}, {oy:.2f}) m, "
                  f"{math.hypot(ox - tr[0], oy - tr[1]) - orad - k['AVOID_R_B_M']:.2f} m surface clearance)\n")
    if s.active and s.state != 0:
        w("\nwhy:\n")
        tmax = max([v for v in (s.t_left, s.t_right) if math.isfinite(v)], default=0.0)
        w(f"  time to the zone {_fmt(s.t_zone)}; turn times t_L {_fmt(s.t_left)}, t_R {_fmt(s.t_right)}; ")
        if p["AVOID_MODE"] == 1:
            w(f"k max(t_L, t_R) = {p['AVOID_K']:g} x {tmax:.2f} = {p['AVOID_K'] * tmax:.2f} s (timing)\n")
        else:
            w(f"mode {int(p['AVOID_MODE'])} ({ {0: 'none', 2: 'immediate'}.get(int(p['AVOID_MODE']), '?')})\n")
        for j, name in ((0, "left"), (1, "right")):
            c = s.sides[j]
            if c is None:
                w(f"  {name}: no boundary velocity reachable\n")
            else:
                free = c[1] >= horizon
                how = "free" if free else f"blocked: a zone or the wall in {c[1]:.1f} s"
                w(f"  {name}: heading {_deg(c[0])}, {how}"
                  f" ({abs(math.degrees(math.remainder(c[0] - s.des[2], 2 * math.pi))):.0f} deg off the course)\n")
        prim = next((g for e, g in zip(s.entries, s.geo) if e.slot == s.prim), None)
        pe = next((e for e in s.entries if e.slot == s.prim), None)
        if pe is not None and prim is not None:
            cr = s.des[0] * pe.vy - s.des[1] * pe.vx
            crossing = abs(cr) > k["AVOID_CROSS_MPS"]
            how = "crossing: passed behind when both sides are free" if crossing else "not crossing"
            w(f"  the primary's speed across the course {cr:+.3f} m/s ({how})\n")
        if s.side != 0:
            k0 = len(steps) - 1
            while k0 > 0 and steps[k0 - 1].active and steps[k0 - 1].side == s.side:
                k0 -= 1
            first = steps[k0]
            sd = {1: "right", -1: "left"}[s.side]
            if k0 == 0 and len(steps) > 1:
                w(f"  side {sd}: taken before the window (replay with a longer --window to see when)\n")
            else:
                how = ", ".join(f"{nm} {'free' if c is not None and c[1] >= horizon else 'blocked'}"
                                for nm, c in zip(("left", "right"), first.sides))
                w(f"  side {sd}: taken at {first.t:.2f} s ({how} then), kept since (the side's hysteresis: "
                  f"it changes only when blocked while the other is free for {int(k['AVOID_FLIP_N'])} updates)\n")
            if s.state == EMERGENCY and pe is not None and pe.dynamic and s.side_id == s.obst_id:
                w(f"  in this emergency the side is kept whatever the other offers: it was taken against "
                  f"this moving obstacle (id {s.obst_id}), and the other side is across its path\n")
        if s.flips:
            w(f"  hysteresis: the other side wanted for {s.flips} update(s) in a row\n")
        if s.t_end_s > 0:
            w(f"  end condition held for {s.t_end_s:.2f} s of {k['AVOID_HOLD_S']:g} s\n")
    texts = [(tt, x_) for tt, x_ in run.texts if s.t - window_s <= tt <= s.t]
    for tt, x_ in texts:
        w(f"\nSTATUSTEXT at {tt:.2f} s: {x_}")
    if texts:
        w("\n")
    given = [f"{nm}={run.params[nm]:g}" for nm, src in run.param_source.items() if src == "given"]
    if given:
        w(f"\nparameters given: {', '.join(given)}\n")
    assumed = [nm for nm, src in run.param_source.items() if src == "default"]
    if assumed:
        w(f"\nparameters not in the tlog, firmware defaults assumed: {', '.join(assumed)}\n")
    if run.camera_counts is None:
        w("no camera.tlog: the tracks' report counts unknown, taken as mature\n")
    return out.getvalue()


def plot_png(run: Run, steps: list[Step]) -> bytes:
    """why.png: the geometry at t from above, and the states over the window."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Rectangle

    s = steps[-1]
    p, k = run.params, firmware_constants()
    fig = Figure(figsize=(12, 5))
    ax, at = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    ax.add_patch(Rectangle((p["WV_X_MIN"], p["WV_Y_MIN"]), p["WV_X_MAX"] - p["WV_X_MIN"],
                           p["WV_Y_MAX"] - p["WV_Y_MIN"], fill=False, ls="--", color="0.5", label="work volume"))
    x, y, _, yaw, _ = s.robot
    track = np.array([st.robot[:2] for st in steps])
    ax.plot(track[:, 0], track[:, 1], "-", color="tab:blue", lw=1, label="robot estimate (window)")
    ax.add_patch(Circle((x, y), k["AVOID_R_B_M"], fill=False, color="tab:blue"))
    L = 0.5

    def arrow(h, color, label, ls="-"):
        ax.plot([x, x + L * math.cos(h)], [y, y + L * math.sin(h)], ls, color=color, lw=2, label=label)

    arrow(yaw, "tab:blue", "heading")
    if s.active:
        arrow(s.des[2], "tab:green", "desired course", "--")
        tx, ty, _ = run.items[s.seq]
        ax.plot(tx, ty, "*", ms=12, color="tab:red", label=f"item {s.seq}")
    if s.state in (2, 3, 5) or (s.state == 4):
        arrow(s.yaw_cmd, "tab:orange", f"yaw_cmd ({STATES[s.state]})")
    for j, c in enumerate(s.sides):
        if c is not None:
            free = c[1] >= k["AVOID_HORIZON_S"]
            ax.plot([x, x + 0.8 * L * math.cos(c[0])], [y, y + 0.8 * L * math.sin(c[0])], ":",
                    color="tab:green" if free else "tab:red", lw=1.5,
                    label=f"{'left' if j == 0 else 'right'} boundary ({'free' if free else 'blocked'})")
    for e, (in_way, px, py, r, rv, conf) in zip(s.entries, s.geo):
        ax.add_patch(Circle((e.x, e.y), e.radius, color="tab:purple", alpha=0.5))
        if in_way:
            ax.add_patch(Circle((e.x, e.y), r, fill=False, color="tab:red" if conf else "tab:purple", ls="--"))
        ax.arrow(e.x, e.y, 5 * e.vx, 5 * e.vy, width=0.005, color="tab:purple")
        ax.annotate(f"id {e.id}", (e.x, e.y), fontsize=8, xytext=(4, 4), textcoords="offset points")
    for oid, ox, oy, orad in _true_obstacles(run, s.t):
        ax.add_patch(Circle((ox, oy), orad, fill=False, color="k", lw=1))
    tr = _truth_at(run, s.t)
    if tr is not None:
        ax.add_patch(Circle((tr[0], tr[1]), k["AVOID_R_B_M"], fill=False, color="k", ls=":", lw=1))
        ax.plot([], [], "k-", lw=1, label="truth (black)")
    ax.set_aspect("equal")
    ax.set_xlim(x - 1.6, x + 1.6)
    ax.set_ylim(y + 1.6, y - 1.6)     # W from above, z down: y drawn downwards
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"t = {s.t:.2f} s: the table (zones dashed, velocities x5 s)", fontsize=9)
    ax.legend(fontsize=7, loc="upper right", framealpha=0.6)
    ts = [st.t for st in steps]
    at.step(ts, [st.state for st in steps], where="post", color="tab:orange", label="replayed state")
    rep = [r for r in run.reports if ts[0] <= r[0] <= ts[-1]]
    if rep:
        at.step([r[0] for r in rep], [r[1] for r in rep], where="post", color="k", ls="--", lw=1,
                label="reported state (SUR_AVOIDANCE)")
    at.set_yticks(range(len(STATES)), STATES)
    at.set_xlabel("t (s)")
    at2 = at.twinx()
    tz = [min(st.t_zone, 30.0) if st.active else np.nan for st in steps]
    tk = [p["AVOID_K"] * max([v for v in (st.t_left, st.t_right) if math.isfinite(v)], default=np.nan)
          if st.active else np.nan for st in steps]
    at2.plot(ts, tz, color="tab:blue", lw=1, label="t_zone (capped 30 s)")
    at2.plot(ts, tk, color="tab:green", lw=1, label="k max(t_L, t_R)")
    at2.set_ylabel("s")
    at.legend(fontsize=7, loc="upper left")
    at2.legend(fontsize=7, loc="upper right")
    at.set_title("the window: states, time to the zone and its threshold", fontsize=9)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return buf.getvalue()
