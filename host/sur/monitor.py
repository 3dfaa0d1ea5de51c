"""Live telemetry: what the robot says, as a state fed message by message and rendered as text.

    state = MonitorState(link.dialect)
    state.feed(msg, t_s)                  # any MAVLink message from the robot
    print(state.render(t_s))              # a few lines: mode, position, attitude, ...
    print(state.line(t_s))                # the same, one line

    with Tlog("flight.tlog") as tlog:     # every packet, as MAVProxy writes .tlog files
        link.add_listener(tlog.write)
        watch(link, state, duration_s=10, refresh_s=1.0, on_refresh=show)

:func:`watch` only reads: it never sends anything to the robot. Nothing here prints; the
caller turns ``on_refresh(state, t_s)`` into output.
"""

from __future__ import annotations

import collections
import math
import struct
import threading
import time

from .errors import InputFileError

STATUSTEXT_KEEP = 3
OBSTACLE_MAX_AGE_S = 3.0  # an obstacle report older than this is no longer shown
STALE_S = 3.0  # telemetry older than this is marked stale
SURFACE_HPA = 1013.25  # depth from SCALED_PRESSURE: standard atmosphere at the surface
WATER_RHO_G = 997.0 * 9.80665  # fresh water, Pa per metre


class MonitorState:
    """The latest of each kind of telemetry, with the (caller's) time it arrived."""

    def __init__(self, mav):
        self.mav = mav
        self.packets = 0
        self.counts: collections.Counter = collections.Counter()
        self.last: dict[str, tuple[object, float]] = {}
        self.texts: collections.deque = collections.deque(maxlen=STATUSTEXT_KEEP)
        self.obstacles: dict[int, tuple[object, float]] = {}

    def feed(self, msg, t_s: float) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            return
        self.packets += 1
        self.counts[kind] += 1
        self.last[kind] = (msg, t_s)
        if kind == "STATUSTEXT":
            text = msg.text.decode("utf-8", "replace") if isinstance(msg.text, bytes) else msg.text
            sev = _enum(self.mav, "MAV_SEVERITY", msg.severity).replace("MAV_SEVERITY_", "")
            self.texts.append((f"{sev}: {text.rstrip(chr(0)).strip()}", t_s))
        elif kind == "SUR_OBSTACLE":
            self.obstacles[msg.id] = (msg, t_s)

    def _get(self, kind: str, now: float):
        got = self.last.get(kind)
        return (None, None) if got is None else (got[0], now - got[1])

    # ---------------------------------------------------------------- fields, as text
    def mode(self, now: float) -> str:
        st, _ = self._get("SUR_STATUS", now)
        hb, hb_age = self._get("HEARTBEAT", now)
        if hb is None and st is None:
            return "no HEARTBEAT yet"
        code = st.mode if st is not None else hb.custom_mode
        text = _enum(self.mav, "SUR_MODE", code).replace("SUR_MODE_", "")
        if hb is not None:
            text += " armed" if hb.base_mode & self.mav.MAV_MODE_FLAG_SAFETY_ARMED else " disarmed"
            if hb_age > STALE_S:
                text += f" (no HEARTBEAT for {hb_age:.0f} s)"
        return text

    def position(self, now: float) -> str:
        p, age = self._get("LOCAL_POSITION_NED", now)
        if p is None:
            return "-"
        return f"x {p.x:.2f} y {p.y:.2f} z {p.z:.2f} m" + _stale(age)

    def attitude(self, now: float) -> str:
        a, age = self._get("ATTITUDE", now)
        if a is None:
            return "-"
        r, pt, y = (math.degrees(v) for v in (a.roll, a.pitch, a.yaw))
        return f"roll {r:.1f} pitch {pt:.1f} yaw {y:.1f} deg" + _stale(age)

    def depth_m(self, now: float) -> float | None:
        p, _ = self._get("LOCAL_POSITION_NED", now)
        if p is not None:
            return float(p.z)
        s, _ = self._get("SCALED_PRESSURE", now)
        if s is not None:
            return (s.press_abs - SURFACE_HPA) * 100.0 / WATER_RHO_G
        return None

    def depth(self, now: float) -> str:
        d = self.depth_m(now)
        if d is None:
            return "-"
        src = "LOCAL_POSITION_NED" if "LOCAL_POSITION_NED" in self.last else "SCALED_PRESSURE"
        return f"{d:.2f} m ({src})"

    def waypoint(self, now: float) -> str:
        mc, age = self._get("MISSION_CURRENT", now)
        if mc is None:
            return "-"
        state = _enum(self.mav, "MISSION_STATE", getattr(mc, "mission_state", 0)).replace("MISSION_STATE_", "")
        total = getattr(mc, "total", 0)
        return f"{mc.seq} of {total} ({state})" + _stale(age)

    def status(self, now: float) -> str:
        st, age = self._get("SUR_STATUS", now)
        if st is None:
            return "-"
        return (f"cpu {st.cpu_load / 10:.1f} %, stack free {st.stack_free} B, rx errors {st.rx_errors}, "
                f"up {st.time_boot_ms / 1000:.0f} s" + _stale(age))

    def signing(self, now: float) -> str | None:
        """The robot's SUR_SIGNING (MAVLink 2 signing), or None when it sent none."""
        sg, age = self._get("SUR_SIGNING", now)
        if sg is None:
            return None
        state = _enum(self.mav, "SUR_SIGNING_STATE", sg.state).replace("SUR_SIGNING_STATE_", "")
        flags = " (key removed by the jumper)" if sg.flags & 1 else ""
        return (f"{state}{flags}, accepted {sg.accepted}, refused unsigned {sg.refused_unsigned} "
                f"bad {sg.refused_bad} replay {sg.refused_replay} other {sg.refused_other}" + _stale(age))

    def avoidance(self, now: float) -> str:
        av, _ = self._get("SUR_AVOIDANCE", now)
        st, _ = self._get("SUR_STATUS", now)
        if av is None and st is None:
            return "-"
        code = av.state if av is not None else st.avoid_state
        text = _enum(self.mav, "SUR_AVOID_STATE", code).replace("SUR_AVOID_STATE_", "")
        if av is not None and code:
            text += f" obstacle {av.obstacle_id} clearance {av.clearance:.2f} m t_zone {av.t_zone:.1f} s"
        return text

    def obstacle_lines(self, now: float) -> list[str]:
        out = []
        for oid, (o, t) in sorted(self.obstacles.items()):
            if now - t > OBSTACLE_MAX_AGE_S:
                continue
            kind = "dynamic" if o.flags & 1 else "static"
            out.append(f"#{oid} {kind} at ({o.x:.2f}, {o.y:.2f}, {o.z:.2f}) m, r {o.radius:.2f} m, "
                       f"v ({o.vx:.2f}, {o.vy:.2f}, {o.vz:.2f}) m/s")
        return out

    def text_lines(self, now: float) -> list[str]:
        return [f"{now - t:4.0f} s ago  {text}" for text, t in self.texts]

    # ---------------------------------------------------------------- the views
    def render(self, now: float) -> str:
        """A block of lines for a terminal refreshed in place."""
        obstacles = self.obstacle_lines(now)
        lines = [f"mode       {self.mode(now)}",
                 f"position   {self.position(now)}",
                 f"attitude   {self.attitude(now)}",
                 f"depth      {self.depth(now)}",
                 f"waypoint   {self.waypoint(now)}",
                 f"status     {self.status(now)}"]
        sign = self.signing(now)
        if sign is not None:
            lines.append(f"signing    {sign}")
        lines += [f"avoidance  {self.avoidance(now)}",
                 f"obstacles  {len(obstacles) if obstacles else 'none'}"]
        lines += [f"  {o}" for o in obstacles]
        lines.append("messages   " + ("" if self.texts else "none"))
        lines += [f"  {t}" for t in self.text_lines(now)]
        lines.append(f"packets    {self.packets}")
        return "\n".join(lines)

    def line(self, now: float) -> str:
        """One line, for a log or a pipe."""
        parts = [f"mode {self.mode(now)}", f"pos {self.position(now)}", f"att {self.attitude(now)}",
                 f"depth {self.depth(now)}", f"wp {self.waypoint(now)}", self.status(now),
                 f"avoid {self.avoidance(now)}", f"obstacles {len(self.obstacle_lines(now))}",
                 f"packets {self.packets}"]
        sign = self.signing(now)
        if sign is not None:
            parts.insert(-1, f"signing {sign}")
        if self.texts:
            parts.append(f"text {self.texts[-1][0]!r}")
        return " | ".join(parts)


def _stale(age: float) -> str:
    return f" (stale, {age:.0f} s)" if age > STALE_S else ""


def _enum(mav, enum: str, value: int) -> str:
    entry = mav.enums.get(enum, {}).get(value)
    return entry.name if entry is not None and not entry.name.endswith("ENUM_END") else f"{enum} {value}"


# ---------------------------------------------------------------------- .tlog
class Tlog:
    """A telemetry log as MAVProxy writes it: for every packet, the time it was received as
    8 bytes big-endian microseconds since the Unix epoch, then the packet's bytes."""

    def __init__(self, path, clock=time.time):
        try:
            self.f = open(path, "wb")
        except OSError as e:
            raise InputFileError(f"{path}: cannot write: {e.strerror or e}") from None
        self.path = str(path)
        self.clock = clock
        self.packets = 0

    def write(self, msg) -> None:
        buf = msg.get_msgbuf()
        if not buf:
            return
        self.f.write(struct.pack(">Q", int(self.clock() * 1e6)) + bytes(buf))
        self.packets += 1

    def close(self) -> None:
        if self.f is not None:
            self.f.close()
            self.f = None

    def __enter__(self) -> "Tlog":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ---------------------------------------------------------------------- the loop
def watch(link, state: MonitorState, duration_s: float | None = None, refresh_s: float = 1.0,
          on_refresh=None, clock=time.monotonic, stop: threading.Event | None = None) -> None:
    """Feed every message from the robot into ``state`` until ``duration_s`` passed (None:
    until interrupted), calling ``on_refresh(state, now)`` every ``refresh_s`` and at the end.
    A set ``stop`` ends it (without a last refresh) between two messages, within
    ``refresh_s``.

    The first vehicle HEARTBEAT makes its sender the link's target, so other systems on the
    port are not mixed in. Sends nothing."""
    t0 = clock()
    end = None if duration_s is None else t0 + duration_s
    next_refresh = t0
    gcs = link.dialect.MAV_TYPE_GCS
    while True:
        if stop is not None and stop.is_set():
            return
        now = clock()
        if end is not None and now >= end:
            if on_refresh is not None:
                on_refresh(state, now)
            return
        if now >= next_refresh:
            if on_refresh is not None:
                on_refresh(state, now)
            next_refresh = now + refresh_s
        wait = min(next_refresh, end if end is not None else next_refresh) - now
        msg = link.recv(None, max(wait, 0.0))
        if msg is None:
            continue
        if link.target_system is None and msg.get_type() == "HEARTBEAT" and msg.type != gcs:
            link.target_system = msg.get_srcSystem()
            link.target_component = msg.get_srcComponent()
            link.heartbeat = msg
        if link.target_system is not None and msg.get_srcSystem() != link.target_system:
            continue
        state.feed(msg, clock())
