"""Limits of the robot that the host tools must respect (checked against the firmware's
sources by tests/test_limits.py)."""

from __future__ import annotations

#: Mission items the firmware stores (MSTORE_CAPACITY in firmware/atmega2560/core/mstore.h).
MISSION_CAPACITY = 128

#: The firmware's default work volume in W, metres: the WV_X_MIN .. WV_Z_MAX parameter
#: defaults in firmware/atmega2560/core/params.c (the paper's 3.0 x 2.0 x 0.6 m pool, the
#: start at a corner, z positive down so z < 0 is above the surface). A robot whose WV_*
#: parameters were changed rejects mission items against its own values.
WORK_VOLUME_M = {"x": (0.0, 3.0), "y": (0.0, 2.0), "z": (0.0, 0.6)}


def outside_work_volume(point, volume=None) -> list[str]:
    """Why ``point`` (x, y, z in metres) lies outside ``volume`` (default WORK_VOLUME_M):
    one text per coordinate out of bounds, e.g. 'x = 5 m is beyond WV_X_MAX = 3 m';
    empty when inside (bounds included)."""
    volume = WORK_VOLUME_M if volume is None else volume
    out = []
    for axis, v in zip("xyz", point):
        lo, hi = volume[axis]
        v = float(v)
        if v < lo:
            where = " (above the surface)" if axis == "z" and v < 0 <= lo else ""
            out.append(f"{axis} = {v:g} m is below WV_{axis.upper()}_MIN = {lo:g} m{where}")
        elif v > hi:
            out.append(f"{axis} = {v:g} m is beyond WV_{axis.upper()}_MAX = {hi:g} m")
    return out
