"""The MAVLink mission protocol, ground-station side (https://mavlink.io/en/services/mission.html).

    upload(link, items)          MISSION_COUNT -> (MISSION_REQUEST_INT -> MISSION_ITEM_INT)* -> MISSION_ACK
    download(link) -> items      MISSION_REQUEST_LIST -> MISSION_COUNT -> (MISSION_REQUEST_INT -> MISSION_ITEM_INT)* -> MISSION_ACK
    clear(link)                  MISSION_CLEAR_ALL -> MISSION_ACK

Every step sends one message and waits ``timeout_s`` (the spec's 1500 ms) for the answer; on
silence it sends the same message again, ``retries`` times (the spec's 5), then raises
:class:`~sur.errors.LinkTimeout` naming what it waited for. A MISSION_ACK other than
MAV_MISSION_ACCEPTED raises :class:`~sur.errors.MissionRejected` with the result's enum name and
the item it answered (when the ACK followed an item). When an operation fails after it started,
the robot is sent MISSION_ACK(MAV_MISSION_OPERATION_CANCELLED) so it stops its own retries.

The target is the system that sent the robot's HEARTBEAT (:meth:`Link.wait_heartbeat` is
called first when the link has no target yet). Mission type is MAV_MISSION_TYPE_MISSION.

Encoding in MISSION_ITEM_INT: for local frames (MAV_FRAME_LOCAL_NED, ...) x and y are int32
in units of 1e-4 m, for global frames int32 degrees * 1e7, for MAV_FRAME_MISSION the raw
integer; z and param1..4 are float32. Decoding gives x = x_int / 1e4 (the double nearest to the
decimal with 4 places) and every float32 as its shortest decimal that round-trips the float32,
so a mission with 4-decimal coordinates and float32-representable values comes back equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterable

import numpy as np

from .errors import InputFileError, LinkError, LinkTimeout, MissionRejected
from .wpl import MissionItem

TIMEOUT_S = 1.5  # the spec's default per-message timeout
RETRIES = 5  # the spec's default resends after a timeout
HEARTBEAT_TIMEOUT_S = 3.0  # the robot sends HEARTBEAT at 1 Hz

LOCAL_SCALE = 1e4  # MISSION_ITEM_INT x, y for local frames: metres * 1e4
GLOBAL_SCALE = 1e7  # degrees * 1e7

_LOCAL_FRAMES = ("MAV_FRAME_LOCAL_NED", "MAV_FRAME_LOCAL_ENU", "MAV_FRAME_LOCAL_OFFSET_NED",
                 "MAV_FRAME_BODY_NED", "MAV_FRAME_BODY_OFFSET_NED", "MAV_FRAME_BODY_FRD",
                 "MAV_FRAME_LOCAL_FRD", "MAV_FRAME_LOCAL_FLU")
_INT32 = (-2**31, 2**31 - 1)

Progress = Callable[[int, int], None]


@dataclass
class TransferStats:
    """What a transfer cost beyond the minimum, filled in as it goes (pass one to
    :func:`upload`, :func:`download` or :func:`clear` to read it afterwards, also after a
    failure)."""

    resends: int = 0  #: messages sent again because no answer came within the timeout
    rerequests: int = 0  #: items sent again because the robot asked for one it was sent already

    @property
    def retries(self) -> int:
        return self.resends + self.rerequests


# ---------------------------------------------------------------------- item encoding
def xy_scale(mav, frame: int) -> float:
    """The MISSION_ITEM_INT scale of x and y in ``frame`` (1e4 local, 1e7 global, 1 mission)."""
    if frame in {getattr(mav, n) for n in _LOCAL_FRAMES if hasattr(mav, n)}:
        return LOCAL_SCALE
    if frame == mav.MAV_FRAME_MISSION:
        return 1.0
    return GLOBAL_SCALE


def f32(v: float) -> float:
    """``v`` through float32, as the shortest decimal that names that float32 (0.3 -> 0.3)."""
    if math.isnan(v):
        return math.nan
    return float(str(np.float32(v)))


def encode_item(mav, item: MissionItem, seq: int, target_system: int, target_component: int):
    """The MISSION_ITEM_INT of ``item`` at ``seq``. Raises InputFileError when x or y is not a
    finite number or does not fit the int32 field."""
    scale = xy_scale(mav, item.frame)
    xy = []
    for label, v in (("x", item.x), ("y", item.y)):
        if not math.isfinite(v):
            raise InputFileError(f"item {seq}: {label} is {v}, must be a finite number")
        n = round(v * scale)
        if not _INT32[0] <= n <= _INT32[1]:
            raise InputFileError(f"item {seq}: {label} = {v} does not fit MISSION_ITEM_INT "
                                 f"(int32 in units of {1 / scale:g})")
        xy.append(n)
    if not math.isfinite(item.z):
        raise InputFileError(f"item {seq}: z is {item.z}, must be a finite number")
    return mav.MAVLink_mission_item_int_message(
        target_system, target_component, seq, item.frame, item.command, item.current,
        item.autocontinue, item.param1, item.param2, item.param3, item.param4,
        xy[0], xy[1], item.z, mav.MAV_MISSION_TYPE_MISSION)


def decode_item(mav, msg) -> MissionItem:
    """The MissionItem a MISSION_ITEM_INT carries (see the module docstring for the units)."""
    scale = xy_scale(mav, msg.frame)
    return MissionItem(x=msg.x / scale, y=msg.y / scale, z=f32(msg.z), command=msg.command,
                       frame=msg.frame, param1=f32(msg.param1), param2=f32(msg.param2),
                       param3=f32(msg.param3), param4=f32(msg.param4),
                       autocontinue=msg.autocontinue, current=msg.current)


# ---------------------------------------------------------------------- protocol steps
def result_name(mav, result: int) -> str:
    entry = mav.enums["MAV_MISSION_RESULT"].get(result)
    return entry.name if entry is not None and not entry.name.endswith("ENUM_END") else f"MAV_MISSION_RESULT {result}"


def _rejected(mav, result: int, seq: int | None, what: str) -> MissionRejected:
    name = result_name(mav, result)
    entry = mav.enums["MAV_MISSION_RESULT"].get(result)
    why = entry.description.strip().rstrip(".") if entry is not None and entry.description else ""
    where = f" at item {seq}" if seq is not None else ""
    text = f"robot rejected the {what}: {name}{where}" + (f" ({why})" if why else "")
    return MissionRejected(text, result_name=name, seq=seq)


def _target(link, heartbeat_timeout_s: float) -> tuple[int, int]:
    if link.target_system is None:
        link.wait_heartbeat(heartbeat_timeout_s)
    return link.target_system, link.target_component


def _exchange(link, msg, types: tuple[str, ...], what: str, timeout_s: float, retries: int,
              pred=None, stats: TransferStats | None = None):
    """Send ``msg`` and wait for an answer of ``types``; resend on silence, ``retries`` times.
    Only answers about the mission (MAV_MISSION_TYPE_MISSION) count."""
    mission_type = link.dialect.MAV_MISSION_TYPE_MISSION

    def ok(m):
        return getattr(m, "mission_type", mission_type) == mission_type and (pred is None or pred(m))

    for attempt in range(retries + 1):
        if attempt and stats is not None:
            stats.resends += 1
        link.send(msg)
        ans = link.recv(types, timeout_s, pred=ok)
        if ans is not None:
            return ans
    raise LinkTimeout(f"{link.name}: timeout: no {what} from the robot after {retries + 1} tries "
                      f"of {timeout_s:g} s each ({msg.get_type()} sent {retries + 1} times)")


def _cancel(link, target_system: int, target_component: int) -> None:
    """Tell the robot we gave up, best effort (the link may be what failed)."""
    mav = link.dialect
    try:
        link.send(mav.MAVLink_mission_ack_message(target_system, target_component,
                                                  mav.MAV_MISSION_OPERATION_CANCELLED,
                                                  mav.MAV_MISSION_TYPE_MISSION))
    except LinkError:
        pass


def _report(progress: Progress | None, done: int, total: int) -> None:
    if progress is not None:
        progress(done, total)


# ---------------------------------------------------------------------- operations
def upload(link, items: Iterable[MissionItem], progress: Progress | None = None,
           timeout_s: float = TIMEOUT_S, retries: int = RETRIES,
           heartbeat_timeout_s: float = HEARTBEAT_TIMEOUT_S, stats: TransferStats | None = None) -> None:
    """Write ``items`` as the robot's mission (replacing the stored one when it accepts).

    ``progress(done, total)`` is called with 0 first, then as the robot requests items, and
    with ``total`` when it accepted. Every item is encoded before anything is sent, so a bad
    item raises InputFileError with the robot untouched. ``stats`` counts the retries.
    """
    mav = link.dialect
    items = list(items)
    n = len(items)
    ts, tc = _target(link, heartbeat_timeout_s)
    msgs = [encode_item(mav, it, seq, ts, tc) for seq, it in enumerate(items)]
    types = ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK")
    _report(progress, 0, n)
    done = 0
    sent = mav.MAVLink_mission_count_message(ts, tc, n, mav.MAV_MISSION_TYPE_MISSION)
    last_seq = None
    what = "MISSION_REQUEST_INT for item 0" if n else "MISSION_ACK"
    requested: set[int] = set()
    try:
        while True:
            ans = _exchange(link, sent, types, what, timeout_s, retries, stats=stats)
            if ans.get_type() == "MISSION_ACK":
                if ans.type != mav.MAV_MISSION_ACCEPTED:
                    raise _rejected(mav, ans.type, last_seq, "mission")
                if n and last_seq != n - 1:
                    raise LinkError(f"{link.name}: robot accepted the mission after {done} of {n} items")
                _report(progress, n, n)
                return
            seq = ans.seq
            if not 0 <= seq < n:
                raise LinkError(f"{link.name}: robot requested item {seq} of a {n}-item mission")
            if seq > done:
                done = seq
                _report(progress, done, n)
            if seq in requested and stats is not None:
                stats.rerequests += 1
            requested.add(seq)
            sent, last_seq = msgs[seq], seq
            what = ("MISSION_ACK" if seq == n - 1
                    else f"MISSION_REQUEST_INT for item {seq + 1} or MISSION_ACK")
    except MissionRejected:
        raise  # the robot ended the transaction itself
    except BaseException:
        _cancel(link, ts, tc)
        raise


def download(link, progress: Progress | None = None, timeout_s: float = TIMEOUT_S,
             retries: int = RETRIES, heartbeat_timeout_s: float = HEARTBEAT_TIMEOUT_S,
             stats: TransferStats | None = None) -> list[MissionItem]:
    """Read the robot's stored mission. ``progress(done, total)`` after the count and each item;
    ``stats`` counts the retries."""
    mav = link.dialect
    ts, tc = _target(link, heartbeat_timeout_s)
    mt = mav.MAV_MISSION_TYPE_MISSION
    ans = _exchange(link, mav.MAVLink_mission_request_list_message(ts, tc, mt),
                    ("MISSION_COUNT", "MISSION_ACK"), "MISSION_COUNT", timeout_s, retries, stats=stats)
    if ans.get_type() == "MISSION_ACK":
        raise _rejected(mav, ans.type, None, "mission download")
    n = ans.count
    _report(progress, 0, n)
    items: list[MissionItem] = []
    try:
        for seq in range(n):
            ans = _exchange(link, mav.MAVLink_mission_request_int_message(ts, tc, seq, mt),
                            ("MISSION_ITEM_INT", "MISSION_ACK"), f"MISSION_ITEM_INT for item {seq}",
                            timeout_s, retries,
                            pred=lambda m, s=seq: m.get_type() == "MISSION_ACK" or m.seq == s, stats=stats)
            if ans.get_type() == "MISSION_ACK":
                raise _rejected(mav, ans.type, seq, "mission download")
            items.append(decode_item(mav, ans))
            _report(progress, seq + 1, n)
    except MissionRejected:
        raise
    except BaseException:
        _cancel(link, ts, tc)
        raise
    link.send(mav.MAVLink_mission_ack_message(ts, tc, mav.MAV_MISSION_ACCEPTED, mt))
    return items


def clear(link, timeout_s: float = TIMEOUT_S, retries: int = RETRIES,
          heartbeat_timeout_s: float = HEARTBEAT_TIMEOUT_S, stats: TransferStats | None = None) -> None:
    """Erase the robot's stored mission."""
    mav = link.dialect
    ts, tc = _target(link, heartbeat_timeout_s)
    mt = mav.MAV_MISSION_TYPE_MISSION
    ans = _exchange(link, mav.MAVLink_mission_clear_all_message(ts, tc, mt), ("MISSION_ACK",),
                    "MISSION_ACK", timeout_s, retries, stats=stats)
    if ans.type != mav.MAV_MISSION_ACCEPTED:
        raise _rejected(mav, ans.type, None, "clear")
