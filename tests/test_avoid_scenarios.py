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
