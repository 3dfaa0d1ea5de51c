"""QGC WPL 110 mission files, the text format that QGroundControl and MAVProxy write.

One header line ``QGC WPL 110``, then one item per line, tab (or space) separated::

    INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 X Y Z AUTOCONTINUE

For this robot the items are in MAV_FRAME_LOCAL_NED (frame 1) of the world frame W of
DESIGN.md: x, y, z in metres, z positive down. Index 0 is the first waypoint (there is no
home item: the start point is the origin of W).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import InputFileError
from .fileio import read_text, write_atomic

HEADER = "QGC WPL 110"
MAV_FRAME_LOCAL_NED = 1
MAV_CMD_NAV_WAYPOINT = 16


@dataclass(frozen=True)
class MissionItem:
    """One mission item as it travels in MISSION_ITEM_INT (x, y, z in metres)."""

    x: float
    y: float
    z: float
    command: int = MAV_CMD_NAV_WAYPOINT
    frame: int = MAV_FRAME_LOCAL_NED
    param1: float = 0.0  # hold time, s
    param2: float = 0.0  # acceptance radius, m (0: the robot's default)
    param3: float = 0.0
    param4: float = 0.0
    autocontinue: int = 1
    current: int = 0

    def same_as(self, other: "MissionItem", tol_m: float = 0.0) -> bool:
        """True when both items mean the same; positions within ``tol_m`` metres.

        NaN parameters compare equal to NaN (QGC writes NaN for "unchanged" yaw).
        """
        def eq(a, b, tol=0.0):
            if math.isnan(a) or math.isnan(b):
                return math.isnan(a) and math.isnan(b)
            return abs(a - b) <= tol

        return (self.command == other.command and self.frame == other.frame
                and self.autocontinue == other.autocontinue
                and all(eq(getattr(self, p), getattr(other, p)) for p in ("param1", "param2", "param3", "param4"))
                and all(eq(getattr(self, c), getattr(other, c), tol_m) for c in ("x", "y", "z")))


def waypoints(points, hold_s: float = 0.0, accept_m: float = 0.0) -> list[MissionItem]:
    """Mission items for a sequence of (x, y, z) points in W, metres."""
    return [MissionItem(float(x), float(y), float(z), param1=hold_s, param2=accept_m) for x, y, z in points]


def _fmt(v: float) -> str:
    if not math.isfinite(v):  # a parameter read as inf (loads accepts it) is written back as such
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return repr(float(v)) if v != int(v) else f"{v:.1f}"


def dumps(items: list[MissionItem]) -> str:
    lines = [HEADER]
    for i, it in enumerate(items):
        fields = [str(i), str(it.current), str(it.frame), str(it.command),
                  _fmt(it.param1), _fmt(it.param2), _fmt(it.param3), _fmt(it.param4),
                  _fmt(it.x), _fmt(it.y), _fmt(it.z), str(it.autocontinue)]
        lines.append("\t".join(fields))
    return "\n".join(lines) + "\n"


def loads(text: str, name: str = "<mission>") -> list[MissionItem]:
    """Parse a QGC WPL 110 text; raises InputFileError naming the file and line."""
    lines = text.splitlines()
    if not lines or not lines[0].strip():
        raise InputFileError(f"{name}: empty file, expected the header '{HEADER}'")
    if lines[0].strip() != HEADER:
        raise InputFileError(f"{name}:1: expected the header '{HEADER}', found {lines[0].strip()[:40]!r}")
    items: list[MissionItem] = []
    for lineno, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        f = line.split()
        if len(f) != 12:
            raise InputFileError(f"{name}:{lineno}: expected 12 fields, found {len(f)}")
        try:
            index, current, frame, command, autocontinue = (int(f[i]) for i in (0, 1, 2, 3, 11))
        except ValueError:
            raise InputFileError(f"{name}:{lineno}: index, current, frame, command and autocontinue must be integers") from None
        try:
            p = [float(v) for v in f[4:11]]
        except ValueError as e:
            raise InputFileError(f"{name}:{lineno}: not a number: {e}") from None
        if index != len(items):
            raise InputFileError(f"{name}:{lineno}: item index {index}, expected {len(items)}")
        for label, v in zip(("x", "y", "z"), p[4:7]):
            if not math.isfinite(v):
                raise InputFileError(f"{name}:{lineno}: {label} is {v}, must be a finite number of metres")
        items.append(MissionItem(x=p[4], y=p[5], z=p[6], command=command, frame=frame,
                                 param1=p[0], param2=p[1], param3=p[2], param4=p[3],
                                 autocontinue=autocontinue, current=current))
    return items


def read(path) -> list[MissionItem]:
    return loads(read_text(path), str(path))


def write(path, items: list[MissionItem]) -> None:
    """Write atomically: a temporary file in the same folder, then a rename."""
    write_atomic(path, dumps(items).encode("utf-8"))
