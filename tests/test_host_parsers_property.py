"""Property tests (hypothesis) of the host's file parsers: mission files (sur.wpl) and the
planner's targets CSV (sur.plan.problem). Valid input round-trips; any junk gives
InputFileError naming the file and the line, never another exception."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from sur import wpl
from sur.errors import InputFileError
from sur.plan.problem import parse_targets

SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# Characters str.splitlines() breaks at: a "line" of junk must not contain them.
LINE_BREAKS = "\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"
junk_line = st.text(st.characters(blacklist_characters=LINE_BREAKS, blacklist_categories=("Cs",)), max_size=80)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
any_float = st.floats(width=64)
u16 = st.integers(0, 65535)

items = st.builds(
    wpl.MissionItem, x=finite, y=finite, z=finite, command=u16, frame=st.integers(0, 255),
    param1=any_float, param2=any_float, param3=any_float, param4=any_float,
    autocontinue=st.integers(0, 1), current=st.integers(0, 1))


def _same(a: wpl.MissionItem, b: wpl.MissionItem) -> bool:
    def eq(u, v):
        return (math.isnan(u) and math.isnan(v)) or u == v
    return all(eq(getattr(a, f), getattr(b, f)) for f in ("x", "y", "z", "param1", "param2", "param3", "param4")) \
        and (a.command, a.frame, a.autocontinue, a.current) == (b.command, b.frame, b.autocontinue, b.current)


@SETTINGS
@given(st.lists(items, max_size=20))
@example([wpl.MissionItem(0.0, 0.0, 0.0, param1=math.inf, param4=-math.inf)])
def test_mission_file_round_trip(its):
    back = wpl.loads(wpl.dumps(its), "m.waypoints")
    assert len(back) == len(its)
    assert all(_same(a, b) for a, b in zip(its, back))


@SETTINGS
@given(st.lists(items, min_size=0, max_size=5), junk_line, st.data())
def test_junk_line_in_a_mission_file_names_its_line(its, junk, data):
    lines = wpl.dumps(its).splitlines()
    at = data.draw(st.integers(1, len(lines)), label="junk line index")
    lines.insert(at, junk)
    text = "\n".join(lines) + "\n"
    try:
        back = wpl.loads(text, "m.waypoints")
    except InputFileError as e:
        assert str(e).startswith(f"m.waypoints:{at + 1}: ") or (
            at + 1 > 2 and str(e).startswith("m.waypoints:")), str(e)
        line_no = int(str(e).split(":")[1])
        # The error is at the junk line, or later when the junk was a valid item that moved
        # the next indexes along (then the next line's index is the one that is wrong).
        assert line_no in (at + 1, at + 2), (str(e), at + 1)
    else:
        # Only a blank line or a well-formed item at the right index parses.
        assert not junk.strip() or len(back) == len(its) + 1 or len(back) == at


@SETTINGS
@given(st.text(max_size=300))
@example("QGC WPL 110\n0\t0\t1\t16\t0\t0\t0\t0\tinf\t0\t0\t1\n")
@example("QGC WPL 110\n0 0 1 16 0 0 0 0 1e999 0 0 1\n")
@example("QGC WPL 110\n0 0 1 16 0 0 0 0 0 0 0 99999999999999999999999\n")
def test_any_text_is_a_mission_or_an_input_file_error(text):
    try:
        wpl.loads(text, "m.waypoints")
    except InputFileError as e:
        assert str(e).startswith("m.waypoints:")


# ---------------------------------------------------------------- targets CSV
points = st.lists(st.tuples(finite, finite, finite), min_size=1, max_size=30, unique=True)


@SETTINGS
@given(points)
def test_targets_csv_round_trip(pts):
    text = "x_m,y_m,z_m\n" + "".join(f"{x!r},{y!r},{z!r}\n" for x, y, z in pts)
    got = parse_targets(text, "t.csv")
    assert got.shape == (len(pts), 3)
    assert np.array_equal(got, np.array(pts, dtype=float))


@SETTINGS
@given(points, junk_line, st.data())
def test_junk_row_in_a_targets_csv_names_its_line(pts, junk, data):
    rows = ["x_m,y_m,z_m"] + [f"{x!r},{y!r},{z!r}" for x, y, z in pts]
    at = data.draw(st.integers(1, len(rows)), label="junk row index")
    rows.insert(at, junk)
    text = "\n".join(rows) + "\n"
    try:
        parse_targets(text, "t.csv")
    except InputFileError as e:
        assert str(e).startswith("t.csv:"), str(e)
        where = str(e).split(":")[1]
        # The junk row, or (a junk row that happened to be a valid point) a later duplicate.
        assert where.isdigit() and int(where) >= at + 1, (str(e), at + 1)


@SETTINGS
@given(st.text(max_size=300))
@example('x_m,y_m,z_m\n"1\n2",3,4\n')
@example("x_m,y_m,z_m\n1,2,3\x00\n")
@example("x_m,y_m,z_m\n1e999,0,0\n")
def test_any_text_is_targets_or_an_input_file_error(text):
    try:
        parse_targets(text, "t.csv")
    except InputFileError as e:
        assert str(e).startswith("t.csv")
