"""Mission transfers through link faults (issue 10): 100 trials of a 30-item upload and
download per setting on the native build, in simulated time: success rate, simulated time
per successful trial, retries, and what the robot stored (never anything but the mission
sent or the one before), beside the clean link.

    python -m bench.link_faults [--out DIR] [--trials 100]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections import Counter
from pathlib import Path

from hil.link.faults import Faults
from hil.link.trials import run_trials
from hil.backends.native import NativeSim

REPO = Path(__file__).resolve().parent.parent
LOSSY = Faults(drop=0.01, flip=0.001)
# The CLI's `--timeout 0.3 --retries 15`, and the robot's retry budget for a lossy link
# (parameters MIS_RETRIES 15, MIS_TIMEOUT 4.5 s; the defaults are mavlink.io's 5 and 1.5 s),
# as tests/test_link_faults.py sets them.
TUNED = dict(timeout_s=0.3, retries=15, robot_params={"MIS_RETRIES": 15, "MIS_TIMEOUT": 4.5})
CLI_ONLY = dict(timeout_s=0.3, retries=15)
SETTINGS = {
    "clean": (None, None, {}),
    "1% loss + 0.1% flips, both ways, spec timing (1.5 s x 6), robot defaults": (LOSSY, LOSSY, {}),
    "1% loss + 0.1% flips, both ways, --timeout 0.3 --retries 15, robot defaults": (LOSSY, LOSSY, CLI_ONLY),
    "1% loss + 0.1% flips, both ways, --timeout 0.3 --retries 15, MIS_RETRIES 15 MIS_TIMEOUT 4.5": (LOSSY, LOSSY, TUNED),
    "1% loss + 0.1% flips, robot->host only, tuned both sides": (None, LOSSY, TUNED),
    "1% loss + 0.1% flips, host->robot only, tuned both sides": (LOSSY, None, TUNED),
    "60% loss, both ways": (Faults(drop=0.6), Faults(drop=0.6), {}),
}


def run(out: Path, trials: int = 100) -> dict:
    res = {}
    for k, (name, (up, down, kw)) in enumerate(SETTINGS.items()):
        n = trials if "60%" not in name else max(3, trials // 20)
        t0 = time.monotonic()
        with NativeSim() as sim:
            tr = run_trials(sim, n, up, down, seed=700 + k, **kw)
        ok = [t for t in tr if t.ok]
        res[name] = {
            "trials": n, "succeeded": len(ok), "success_rate": len(ok) / n,
            "median_sim_s_ok": statistics.median(t.sim_s for t in ok) if ok else None,
            "median_retries_ok": statistics.median(t.retries for t in ok) if ok else None,
            "stored": dict(Counter(t.stored for t in tr)),
            "other_mission_stored": sum(t.stored == "other" for t in tr),
            "failures": dict(Counter((t.error or "")[:60] for t in tr if not t.ok)),
            "wall_s": time.monotonic() - t0,
        }
    out.mkdir(parents=True, exist_ok=True)
    (out / "link_faults.json").write_text(json.dumps(res, indent=2))
    return res


def summary(res: dict) -> str:
    lines = []
    for name, r in res.items():
        t = "-" if r["median_sim_s_ok"] is None else f"{r['median_sim_s_ok']:.1f} s"
        rt = "-" if r["median_retries_ok"] is None else f"{r['median_retries_ok']:.0f}"
        lines.append(f"{name}: {r['succeeded']}/{r['trials']} ok, median {t} simulated, {rt} retries; "
                     f"a mission other than the one sent or the one before stored: {r['other_mission_stored']}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "build" / "bench")
    ap.add_argument("--trials", type=int, default=100)
    a = ap.parse_args(argv)
    print(summary(run(a.out, a.trials)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
