"""Speed of `sur-sim run` on the native backend: simulated seconds per wall second.

    python -m bench.sim_speed --out build/bench/sim_speed [--repeat 3]

Two cases, each run ``--repeat`` times in this process (the median is reported):

- tour12: hil/scenarios/tour12_4_3.toml, camera off (issue 7's figure: native >= 20x);
- encounter: the short trial a Monte-Carlo campaign runs by the thousand: one sphere crossing
  the robot's path, ``camera = "model"``, avoid "timing" (the scenario is written next to
  the results as encounter.toml).

Figures per case:
- ``report_x``: sim_time_s / wall_time_s of report.json (the run loop: setup, planning, the
  simulation; the files are written after the clock stops), what `sur-sim run` prints;
- ``end_to_end_x``: sim_time_s / the whole run_scenario call (files and track.png included);
- ``campaign_x``: the same with ``plots=False`` (campaign mode: no track.png).
The first run of a process also pays the imports (numpy, scipy, matplotlib, the MAVLink
dialect): ``cold_cli_x`` is one `sur-sim run` subprocess, start to exit.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
TOUR = REPO / "hil" / "scenarios" / "tour12_4_3.toml"
ENCOUNTER = """\
# A short encounter trial as a campaign runs it (bench/sim_speed.py): one sphere crossing the
# robot's path, the camera's statistical model, the timing avoidance.
[sim]
duration_s = 60.0
seed = 1
camera = "model"
avoid = "timing"

[robot]
params = { WP_RADIUS = 0.25, CRUISE_SPD = 0.15 }

[mission]
targets_m = [[2.5, 0.0, 0.2]]

[[obstacle]]
shape = "sphere"
position_m = [1.4, -0.8, 0.2]
radius_m = 0.125
velocity_mps = [0.0, 0.05, 0.0]
color_rgb = [220, 40, 40]
"""


def _one(scn_path: Path, out: Path, plots: bool) -> dict:
    from hil.scenario import load
    from hil.sim.run import run_scenario
    t0 = time.perf_counter()
    rep = run_scenario(load(scn_path, ['sim.backend="native"']), out, plots=plots)
    wall = time.perf_counter() - t0
    return {"sim_s": rep["sim_time_s"], "report_wall_s": rep["wall_time_s"], "call_wall_s": wall,
            "result": rep["result"]}


def _cli(scn_path: Path, out: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import sys; from hil.cli import main; sys.exit(main(sys.argv[1:]))",
                    "run", str(scn_path), "--backend", "native", "--out", str(out)],
                   check=True, capture_output=True, cwd=REPO)
    return time.perf_counter() - t0


def run(out: Path, repeat: int = 3) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    enc = out / "encounter.toml"
    enc.write_text(ENCOUNTER)
    res = {}
    _one(TOUR, out / "warmup", plots=True)          # imports, the native build: not measured
    for name, path in (("tour12", TOUR), ("encounter", enc)):
        with_plots = [_one(path, out / name, plots=True) for _ in range(repeat)]
        campaign = [_one(path, out / f"{name}_campaign", plots=False) for _ in range(repeat)]
        sim_s = with_plots[0]["sim_s"]
        rw = statistics.median(r["report_wall_s"] for r in with_plots)
        cw = statistics.median(r["call_wall_s"] for r in with_plots)
        kw = statistics.median(r["call_wall_s"] for r in campaign)
        cli = _cli(path, out / f"{name}_cli")
        res[name] = {"result": with_plots[0]["result"], "sim_time_s": sim_s, "repeat": repeat,
                     "report_wall_s": round(rw, 3), "report_x": round(sim_s / rw, 1),
                     "end_to_end_wall_s": round(cw, 3), "end_to_end_x": round(sim_s / cw, 1),
                     "campaign_wall_s": round(kw, 3), "campaign_x": round(sim_s / kw, 1),
                     "cold_cli_wall_s": round(cli, 3), "cold_cli_x": round(sim_s / cli, 1)}
    (out / "sim_speed.json").write_text(json.dumps(res, indent=2) + "\n")
    return res


def summary(res: dict) -> str:
    lines = []
    for name, r in res.items():
        lines.append(f"{name:9s} {r['sim_time_s']:6.1f} s simulated ({r['result']}): report {r['report_x']:5.1f}x, "
                     f"whole run_scenario {r['end_to_end_x']:5.1f}x, campaign mode (no plots) {r['campaign_x']:5.1f}x, "
                     f"cold `sur-sim run` {r['cold_cli_x']:5.1f}x real time")
    lines.append("goal (issue 7): native >= 20x on tour12")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "build" / "bench" / "sim_speed")
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    print(summary(run(a.out, a.repeat)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
