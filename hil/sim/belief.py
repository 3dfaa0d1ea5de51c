"""What the robot believed about the obstacles, against the truth: the autopilot's obstacle
table as it tells it on the host link (SUR_TRACK, 10 Hz over the table's entries in turn,
app.c) matched to obstacles.csv.

An entry is in the table at time t when its camera track id was told within the last
``HEARD_S`` (4 entries at 10 Hz: each at least every 0.4 s). It stands where the avoidance
puts it (avoid.c): its position moved on with its velocity for its age, at most
``EXTRAP_S``. For each true obstacle and each of its samples, ``errors`` gives the distance
from its true centre to the nearest such entry, in the horizontal plane (the avoidance's
plane), or NaN when the table holds nothing within ``MATCH_M`` of it: the robot did not
know it was there. Used by avoid.png's table panel and its test.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

__all__ = ["HEARD_S", "EXTRAP_S", "MATCH_M", "Entry", "entry", "table_at", "errors"]

HEARD_S = 0.5
EXTRAP_S = 10.0          # avoid.h AVOID_EXTRAP_S
MATCH_M = 1.0

# (host time of the SUR_TRACK, id, x, y, vx, vy, age at that time in s, flags)
Entry = tuple


def entry(t: float, m) -> Entry:
    """One SUR_TRACK message heard at host time t."""
    return (t, int(m.id), float(m.x), float(m.y), float(m.vx), float(m.vy), int(m.age_ms) * 1e-3, int(m.flags))


def table_at(entries: list[Entry], times: list[float], t: float) -> list[tuple[float, float]]:
    """The entries' predicted horizontal positions at t (entries sorted by time, times their
    first fields)."""
    lo, hi = bisect.bisect_left(times, t - HEARD_S), bisect.bisect_right(times, t)
    last: dict[int, Entry] = {}
    for e in entries[lo:hi]:
        last[e[1]] = e
    out = []
    for ts, _id, x, y, vx, vy, age, _flags in last.values():
        a = min(age + (t - ts), EXTRAP_S)
        out.append((x + vx * a, y + vy * a))
    return out


def errors(entries: list[Entry], obstacles: list[tuple]) -> dict[int, np.ndarray]:
    """Per obstacle id, rows (t, distance to the nearest entry or NaN) at the obstacles'
    samples (obstacles.csv rows: t, id, shape, x, y, z, ...)."""
    entries = sorted(entries, key=lambda e: e[0])
    times = [e[0] for e in entries]
    out: dict[int, list] = {}
    for row in obstacles:
        t, oid, x, y = float(row[0]), int(row[1]), float(row[3]), float(row[4])
        best = math.inf
        for px, py in table_at(entries, times, t):
            best = min(best, math.hypot(px - x, py - y))
        out.setdefault(oid, []).append((t, best if best <= MATCH_M else math.nan))
    return {k: np.asarray(v, dtype=float) for k, v in out.items()}
