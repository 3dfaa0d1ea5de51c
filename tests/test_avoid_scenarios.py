"""The paper's avoidance experiments (section 4.4, Figs. 30-33) as scenario files, run by
`sur-sim run` with the camera rendered (frames through the OpenMV scripts under the
emulation) on the native build: Figs. 30 and 31 with the paper's timing without collision
and both targets reached; with avoidance off every scenario collides. (The mission of Figs.
32-33 does not pass without contact yet, and whether it skips the targets S2 occupies
depends on the run: docs/avoidance.md, "What is not achieved"; the skip itself is tested in
tests/test_avoid.py.) The true clearance is computed here again from
truth.csv and obstacles.csv."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hil.world.pool import clearance_to_solid

REPO = Path(__file__).resolve().parent.parent
SCEN = REPO / "hil" / "scenarios"
R_B = 0.27


def run(tmp_path_factory, name: str, avoid: str) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp(f"{name}-{avoid}")
    r = subprocess.run([sys.executable, "-m", "hil.cli", "run", str(SCEN / f"{name}.toml"), "--out", str(out),
                        "--set", f'sim.avoid="{avoid}"'], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    return json.loads((out / "report.json").read_text()), out


def true_min_clearance(out: Path) -> float:
    """Surface clearance robot - obstacles over the run, from the two CSV files alone."""
    with open(out / "truth.csv") as f:
        tr = np.array([[float(row["t_s"]), float(row["x_m"]), float(row["y_m"]), float(row["z_m"])]
                       for row in csv.DictReader(f)])
    obs: dict[int, list] = {}
    with open(out / "obstacles.csv") as f:
        for row in csv.DictReader(f):
            obs.setdefault(int(row["id"]), []).append(row)
    best = np.inf
    for rows in obs.values():
        t = np.array([float(r["t_s"]) for r in rows])
        c = np.array([[float(r["x_m"]), float(r["y_m"]), float(r["z_m"])] for r in rows])
        shape, rad, h = rows[0]["shape"], float(rows[0]["radius_m"]), float(rows[0]["height_m"])
        for k in range(0, len(tr), 2):                  # 25 Hz of the 50 Hz truth
            ck = np.array([np.interp(tr[k, 0], t, c[:, j]) for j in range(3)])
            best = min(best, clearance_to_solid(shape, ck, rad, h, tr[k, 1:4]) - R_B)
    return best


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    cache = {}

    def get(name, avoid):
        if (name, avoid) not in cache:
            cache[(name, avoid)] = run(tmp_path_factory, name, avoid)
        return cache[(name, avoid)]
    return get


@pytest.mark.parametrize("name", ["avoid_static_30", "avoid_dynamic_31"])
def test_single_obstacle_avoided_with_timing(runs, name):
    rep, out = runs(name, "timing")
    assert rep["camera"] == "render"
    assert rep["result"] == "complete"
    assert rep["collisions"] == 0
    clearance = true_min_clearance(out)
    assert clearance > 0.0
    assert abs(clearance - rep["min_clearance_m"]) < 0.01     # the report says the same
    assert all(t["reported_t_s"] is not None for t in rep["targets"])   # the robot reached both
    assert rep["targets"][0]["reached"]                      # the target, in truth
    # the return, in truth: dead reckoning drifts in the avoidance's turns (0.1-0.3 m over the
    # 6-9 m of these runs; docs/avoidance.md): within the robot's own size of the start
    assert rep["targets"][-1]["miss_m"] <= 0.54
    assert (out / "avoid.png").stat().st_size > 10_000


@pytest.mark.parametrize("name", ["avoid_static_30", "avoid_dynamic_31", "avoid_mission_32"])
def test_without_avoidance_the_scenario_collides(runs, name):
    rep, out = runs(name, "none")
    assert rep["collisions"] >= 1
    assert true_min_clearance(out) < 0.0


# ------------------------------------------------------------------ sur-sim why
def why_cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hil.cli", "why", *map(str, args)], capture_output=True, text=True,
                          timeout=300)


@pytest.mark.parametrize("name", ["avoid_static_30", "avoid_dynamic_31"])
def test_why_replays_the_robots_own_decisions(runs, name):
    """`sur-sim why` replays avoid.c on the robot's telemetry (host.tlog alone): over the whole
    run its state is the one the robot reported in nearly every update, and at the robot's
    first manoeuvre it avoids the obstacle the robot named."""
    from hil.sim import why
    _rep, out = runs(name, "timing")
    run = why.load_run(out)
    assert run.param_source["AVOID_MODE"] == "robot" and run.params["AVOID_MODE"] == 1.0   # sim.avoid = timing
    assert run.param_source["AVOID_K"] == "default" and run.params["AVOID_K"] == 2.5       # params.c
    steps = why.replay(run, run.t_end, window_s=run.t_end)
    frac, n = why.agreement(run, steps)
    assert n >= 300 and frac >= 0.97, (frac, n)
    start = next(r for r in run.reports if r[1] in (2, 3))       # the first reported manoeuvre
    t = start[0] + 0.3
    last = why.replay(run, t)[-1]
    assert last.active and last.state in (2, 3) and last.obst_id == start[2]
    assert last.side in (-1, 1) and math.isfinite(last.t_zone)
    rep_now = why.reported_state(run, t)
    assert abs(math.remainder(last.yaw_cmd - rep_now[6], 2 * math.pi)) < 0.2      # the same heading, rad
    # the command line: the same, in words and a picture; the table entry beside the truth
    r = why_cli(out, f"{t:.2f}")
    assert r.returncode == 0, r.stderr
    assert f"obstacle {start[2]}, side" in r.stdout and "IN CONFLICT (the primary)" in r.stdout
    # the entry's age is the time since its last report (the frame's time in its SUR_TRACK),
    # not how far avoid.c moves it on (capped at 10 s)
    t_cli = float(f"{t:.2f}")
    told = [m for ts, m in run.tracks if ts <= t_cli and int(m.id) == start[2]]
    line = next(ln for ln in r.stdout.splitlines() if ln.strip().startswith(f"id {start[2]:3d}:"))
    shown = float(line.split("last report ")[1].split(" s ago")[0])
    assert shown == pytest.approx(t_cli - told[-1].time_boot_ms / 1000, abs=0.051)
    assert "truth: nearest obstacle 0" in r.stdout
    png = out / f"why_{float(f'{t:.2f}'):g}.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


@pytest.mark.parametrize("name", ["avoid_static_30", "avoid_dynamic_31"])
def test_why_replays_a_manoeuvre_in_progress_from_its_start(runs, name):
    """A window that begins in the middle of a manoeuvre is extended back to the robot's last
    report of being clear before it: a fresh state begun mid-manoeuvre would take its own side
    (cross90_left at 0.05 m/s, seed 24: 25 % agreement). The decision at T is then the one the
    whole run's replay makes."""
    from hil.sim import why
    _rep, out = runs(name, "timing")
    run = why.load_run(out)
    i0 = next(i for i, r in enumerate(run.reports) if r[1] in (2, 3))       # the first manoeuvre
    i1 = next(i for i in range(i0, len(run.reports)) if run.reports[i][1] in why.IDLE_STATES)
    begin, end = run.reports[i0][0], run.reports[i1][0]
    assert end - begin > 3.0, (begin, end)                     # long enough to begin inside it
    t = end - 0.5
    steps = why.replay(run, t, window_s=t - begin - 1.0)      # the window starts 1 s into it
    # (from clear, not from watch: the replay runs a report ahead of the telemetry, and at the
    # robot's last watch it may already have taken its side)
    clear = next(r for r in reversed(run.reports[:i0]) if r[1] == 0)
    assert steps[0].t == pytest.approx(clear[0], abs=why.UPDATE_S)
    whole = why.replay(run, t, window_s=t)
    a, b = steps[-1], whole[-1]
    assert (a.state, a.side, a.obst_id) == (b.state, b.side, b.obst_id)
    assert a.yaw_cmd == pytest.approx(b.yaw_cmd, abs=1e-3)
    frac, n = why.agreement(run, steps)
    assert n >= 30 and frac >= 0.9, (frac, n)
    # before the manoeuvre a window is what it says
    t = begin - 0.2
    assert why.replay(run, t, window_s=2.0)[0].t == pytest.approx(t - 2.0, abs=why.UPDATE_S)
    r = why_cli(out, f"{end - 0.5:.2f}", "--window", f"{end - begin - 1.5:.2f}", "--no-plot")
    assert r.returncode == 0, r.stderr
    shown = float(r.stdout.split(" s, before the robot's manoeuvre began")[0].rsplit("from ", 1)[1])
    assert shown == pytest.approx(clear[0], abs=why.UPDATE_S)


def test_why_refuses_what_it_cannot_explain(runs, tmp_path):
    _rep, out = runs("avoid_static_30", "timing")
    r = why_cli(tmp_path / "nothing", 5)
    assert r.returncode == 2 and "no host.tlog" in r.stderr
    r = why_cli(out, 500, "--no-plot")
    assert r.returncode == 2 and "outside the run's telemetry" in r.stderr
    r = why_cli(out, 10, "--param", "NO_SUCH=1", "--png", tmp_path / "w.png")
    assert r.returncode == 2 and "no such parameter: NO_SUCH" in r.stderr
    r = why_cli(out, 10, "--param", "AVOID_K", "--png", tmp_path / "w.png")
    assert r.returncode == 2 and "expected NAME=NUMBER" in r.stderr
    r = why_cli(out, 10, "--window", 0, "--png", tmp_path / "w.png")
    assert r.returncode == 2 and "--window must be > 0" in r.stderr
    assert not list(tmp_path.glob("w.png*"))                      # nothing written
    junk = tmp_path / "junk.tlog"
    junk.write_bytes(bytes(range(256)) * 40)
    r = why_cli(junk, 1)
    assert r.returncode == 2 and "no position and attitude telemetry" in r.stderr
    # a tlog cut off mid-record (a recorder stopped) is read up to the cut
    cut = tmp_path / "cut.tlog"
    data = (out / "host.tlog").read_bytes()
    cut.write_bytes(data[:len(data) // 2 + 5])
    r = why_cli(cut, 10, "--param", "AVOID_K=2.0")
    assert r.returncode == 0, r.stderr
    assumed = r.stdout.split("defaults assumed: ")[1].split("\n")[0].split(", ")
    assert "replayed (avoid.c" in r.stdout and "AVOID_KSIG" in assumed and "AVOID_K" not in assumed
    assert "parameters given: AVOID_K=2" in r.stdout
