"""Speed of `sur-sim run` on the native backend: simulated seconds per wall second.

    python -m bench.sim_speed --out build/bench/sim_speed [--repeat 3]

Two cases, each run ``--repeat`` times in this process (the median is reported):

- tour12: hil/scenarios/tour12_4_3.toml, camera off (issue 7's figure: native >= 20x);
- encounter: the short trial a Monte-Carlo campaign runs by the thousand: one sphere crossing
  the robot's path, ``camera = "model"``, avoid "timing" (the scenario is written next to
  the results as encounter.toml).

Figures per case (medians; "x" = simulated seconds per second):
- ``report_x``: sim_time_s / wall_time_s of report.json (the run loop: setup, planning, the
  simulation; the files are written after that clock stops), what `sur-sim run` prints;
- ``run_x``: the whole run_scenario call (the files and track.png included);
- ``campaign_x``: the same with ``plots=False`` (campaign mode: no track.png), as a campaign
  worker runs trial after trial in one process;
- ``cli_x``: one `sur-sim run` process, start to exit (it also pays the imports: numpy,
  scipy, matplotlib, the MAVLink dialect);
- ``*_cpu_x``: the same against CPU seconds instead of wall seconds (steadier on a shared
  machine).
"""

from __future__ import annotations

import argparse
import inspect
import json
import resource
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
    scn = load(scn_path, ['sim.backend="native"'])
    t0, c0 = time.perf_counter(), time.process_time()
    if "plots" in inspect.signature(run_scenario).parameters:
        rep = run_scenario(scn, out, plots=plots)
    else:                       # a run_scenario from before plots=False (to measure the old code)
        rep = run_scenario(scn, out)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"sim_s": rep["sim_time_s"], "report_wall_s": rep["wall_time_s"], "call_wall_s": wall,
            "call_cpu_s": cpu, "result": rep["result"]}


def _cli(scn_path: Path, out: Path) -> tuple[float, float]:
    """(wall, cpu) seconds of one `sur-sim run` process, start to exit."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import sys; from hil.cli import main; sys.exit(main(sys.argv[1:]))",
                    "run", str(scn_path), "--backend", "native", "--out", str(out)],
                   check=True, capture_output=True, cwd=REPO)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def run(out: Path, repeat: int = 3) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    enc = out / "encounter.toml"
    enc.write_text(ENCOUNTER)
    res = {}
    _one(TOUR, out / "warmup", plots=True)          # imports, the native build: not measured
    med = statistics.median
    for name, path in (("tour12", TOUR), ("encounter", enc)):
        runs = [_one(path, out / name, plots=True) for _ in range(repeat)]
        camp = [_one(path, out / f"{name}_campaign", plots=False) for _ in range(repeat)]
        clis = [_cli(path, out / f"{name}_cli") for _ in range(repeat)]
        sim_s = runs[0]["sim_s"]
        fig = {}
        for key, wall in (("report", med(r["report_wall_s"] for r in runs)),
                          ("run", med(r["call_wall_s"] for r in runs)),
                          ("run_cpu", med(r["call_cpu_s"] for r in runs)),
                          ("campaign", med(r["call_wall_s"] for r in camp)),
                          ("campaign_cpu", med(r["call_cpu_s"] for r in camp)),
                          ("cli", med(c[0] for c in clis)), ("cli_cpu", med(c[1] for c in clis))):
            fig[f"{key}_s"] = round(wall, 3)
            fig[f"{key}_x"] = round(sim_s / wall, 1)
        res[name] = {"result": runs[0]["result"], "sim_time_s": sim_s, "repeat": repeat, **fig}
    (out / "sim_speed.json").write_text(json.dumps(res, indent=2) + "\n")
    return res


def summary(res: dict) -> str:
    lines = ["real-time factor = simulated s / wall s (cpu: / the process's CPU s; medians)"]
    for name, r in res.items():
        lines.append(f"{name:9s} {r['sim_time_s']:5.1f} s simulated ({r['result']}): report.json {r['report_x']:5.1f}x | "
                     f"run_scenario {r['run_x']:5.1f}x (cpu {r['run_cpu_x']:5.1f}x) | campaign mode, no plots "
                     f"{r['campaign_x']:5.1f}x (cpu {r['campaign_cpu_x']:5.1f}x) | `sur-sim run` process "
                     f"{r['cli_x']:5.1f}x (cpu {r['cli_cpu_x']:5.1f}x)")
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
