"""Issue 7's figures: the paper's 12-target tour swum closed-loop on both backends.

    python -m bench.swim --out build/bench/swim

- the AVR image's 50 Hz step with the whole control stack: worst and mean cycles (SUR_STATUS
  step_cycles, the longest step of each second), against the 80 000-cycle budget (25 %);
- flash and static RAM of the image; the stack's high-water after the tour (SUR_STATUS
  stack_free, the firmware's own painted-stack scan);
- speed of `sur-sim run`: simulated seconds per wall second, native and avr;
- the tour: path and time beside the plan (952.97 cm; 63.5 s at 0.15 m/s) and the paper
  (1215 cm, 63.7 s), targets within acceptance (truth), and the end error of the robot's own
  estimate in % of the 54 cm size beside the paper's 8.5 / 2.5 / 6.3 %.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SCEN = REPO / "hil" / "scenarios" / "tour12_4_3.toml"
PLANNED_M, CRUISE = 9.5297, 0.15


def _last_status(tlog: Path):
    from hil.sim.hostlink import read_tlog
    last = None
    for _, m in read_tlog(tlog):
        if m.get_type() == "SUR_STATUS":
            last = m
    return last


def _sizes(elf: Path) -> dict:
    out = subprocess.run(["avr-size", "-A", str(elf)], capture_output=True, text=True, check=True).stdout
    sec = {ln.split()[0]: int(ln.split()[1]) for ln in out.splitlines() if ln.startswith(".")}
    return {"flash_b": sec.get(".text", 0) + sec.get(".data", 0),
            "static_ram_b": sec.get(".data", 0) + sec.get(".bss", 0) + sec.get(".noinit", 0)}


def run(out: Path) -> dict:
    from hil.scenario import load
    from hil.sim.run import run_scenario
    res = {}
    for backend in ("native", "avr"):
        rep = run_scenario(load(SCEN, [f'sim.backend="{backend}"']), out / backend)
        st = _last_status(out / backend / "host.tlog")
        inner = rep["targets"][:-1]
        res[backend] = {
            "result": rep["result"], "speed_x": rep["sim_time_s"] / rep["wall_time_s"],
            "path_m": rep["path_length_m"], "time_s": rep["mission_time_s"],
            "targets_within": sum(t["miss_m"] <= t["accept_m"] for t in rep["targets"]),
            "targets": len(rep["targets"]), "worst_inner_miss_m": max(t["miss_m"] for t in inner),
            "return_miss_m": rep["targets"][-1]["miss_m"],
            "end_error_pct_of_54cm": [abs(e) / 0.54 * 100 for e in rep["end_position_error_m"]],
            "step_cycles_max": rep["firmware"]["step_cycles_max"],
            "step_cycles_mean": rep["firmware"]["step_cycles_mean"],
            "stack_free_b": st.stack_free if st is not None else None,
        }
    res["avr"].update(_sizes(REPO / "build" / "avr" / "sur.elf"))
    out.mkdir(parents=True, exist_ok=True)
    (out / "swim.json").write_text(json.dumps(res, indent=2) + "\n")
    return res


def summary(res: dict) -> str:
    a, n = res["avr"], res["native"]
    lines = [f"AVR 50 Hz step over the tour: worst {a['step_cycles_max']} cycles, mean {a['step_cycles_mean']:.0f} "
             f"(budget 80000 = 25 % of 320000)",
             f"flash {a['flash_b']} B of 65536, static RAM {a['static_ram_b']} B of 4096, stack free after the tour "
             f"{a['stack_free_b']} B",
             f"sur-sim run speed: native {n['speed_x']:.1f}x, avr {a['speed_x']:.1f}x real time (goals 20x, 2x)"]
    for k, r in (("native", n), ("avr", a)):
        lines.append(f"{k}: {r['result']}, path {r['path_m'] * 100:.1f} cm ({r['path_m'] / PLANNED_M:.3f} x plan; "
                     f"paper 1215 cm), time {r['time_s']:.1f} s ({r['time_s'] / (PLANNED_M / CRUISE):.3f} x plan/cruise; "
                     f"paper 63.7 s), {r['targets_within']}/{r['targets']} targets within acceptance "
                     f"(worst intermediate {r['worst_inner_miss_m']:.3f} m of 0.25, return {r['return_miss_m']:.3f} m of "
                     f"0.10), end error " + " / ".join(f"{v:.1f}" for v in r["end_error_pct_of_54cm"])
                     + " % of 54 cm (paper 8.5 / 2.5 / 6.3)")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "build" / "bench" / "swim")
    a = ap.parse_args(argv)
    print(summary(run(a.out)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
