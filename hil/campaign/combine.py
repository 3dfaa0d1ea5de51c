"""The issue's headline figures over several campaigns (e.g. every encounter geometry): the
collision rate per method pooled over all their cells, with its Wilson 95 % interval, and
timing against immediate paired over the same seeds, pooled.

    python -m hil.campaign.combine --out build/combined build/c/head_on build/c/cross90_left ...

Reads each folder's trials.csv (the method is the column that sets sim.avoid: `variant` in
the encounter campaigns, else `sim.avoid`); a pair is trial i of a timing cell and of the
immediate cell with the same other coordinates in the same campaign. Writes combined.json and
combined.md into --out.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections import defaultdict
from pathlib import Path

from .report import NO_PAIR
from .stats import paired_test, wilson
from .trial import collided_in_mission

__all__ = ["combine", "main"]

FIGURE_COLUMNS = {"trial", "seed", "result", "min_clearance_m", "collisions", "collisions_after_complete",
                  "path_length_m", "mission_time_s",
                  "extra_path_m", "extra_time_s", "sim_time_s", "targets_reached", "targets", "contacts", "avoid",
                  "params_unanswered", "cell", "error", "overrides", "wall_time_s", "cpu_time_s"}


def _f(v):
    return float(v) if v not in ("", None) else None


def combine(dirs) -> dict:
    by_method = defaultdict(lambda: {"n": 0, "collided": 0, "in_mission": 0, "errors": 0})
    pairs = defaultdict(lambda: {"extra_path_m": ([], []), "extra_time_s": ([], [])})
    for d in dirs:
        with open(Path(d) / "trials.csv") as f:
            rows = list(csv.DictReader(f))
        if not rows:
            continue
        cols = [c for c in rows[0] if c not in FIGURE_COLUMNS]
        mcol = "variant" if "variant" in cols else ("sim.avoid" if "sim.avoid" in cols else None)
        ctx_cols = [c for c in cols if c != mcol]
        cells = defaultdict(dict)           # context -> method -> {trial: row}
        for r in rows:
            m = r[mcol] if mcol else "all"
            g = by_method[m]
            if r["result"] == "error":
                g["errors"] += 1
            else:
                g["n"] += 1
                g["collided"] += int((_f(r["collisions"]) or 0) > 0)
                g["in_mission"] += int(collided_in_mission(r))
            g.setdefault("avoid", r["avoid"])
            ctx = (str(d),) + tuple(r[c] for c in ctx_cols)
            cells[ctx].setdefault(m, {})[r["trial"]] = r
        for ctx, methods in cells.items():
            avoid = {m: next(iter(t.values()))["avoid"] for m, t in methods.items()}
            for tm in (m for m in methods if avoid[m] == "timing"):
                for im in (m for m in methods if avoid[m] == "immediate"):
                    for trial, rt in methods[tm].items():
                        ri = methods[im].get(trial)
                        if ri is None:
                            continue
                        for metric in ("extra_path_m", "extra_time_s"):
                            a, b = pairs[(tm, im)][metric]
                            a.append(_f(rt[metric]))
                            b.append(_f(ri[metric]))
    methods = []
    for m, g in by_method.items():
        lo, hi = wilson(g["collided"], g["n"])
        mlo, mhi = wilson(g["in_mission"], g["n"])
        methods.append({"method": m, "avoid": g.get("avoid"), "n": g["n"], "collided": g["collided"],
                        "collided_in_mission": g["in_mission"], "in_mission_ci_low": mlo, "in_mission_ci_high": mhi,
                        "errors": g["errors"], "rate": g["collided"] / g["n"] if g["n"] else math.nan,
                        "ci_low": lo, "ci_high": hi})
    paired = []
    for (tm, im), metrics in pairs.items():
        for metric, (a, b) in metrics.items():
            paired.append({"timing": tm, "immediate": im, "metric": metric, **paired_test(a, b)})
    return {"campaigns": [str(d) for d in dirs], "methods": methods, "paired": paired}


def _md(res) -> str:
    def f(v):
        return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else (
            f"{v:.4g}" if isinstance(v, float) else str(v))
    L = [f"# Pooled over {len(res['campaigns'])} campaigns", "", "| method | trials | collided | rate | Wilson 95 % | "
         "collided before the mission was complete | Wilson 95 % | errors |", "|---|---|---|---|---|---|---|---|"]
    for m in res["methods"]:
        L.append(f"| {m['method']} | {m['n']} | {m['collided']} | {f(m['rate'])} | {f(m['ci_low'])} .. "
                 f"{f(m['ci_high'])} | {m['collided_in_mission']} | {f(m['in_mission_ci_low'])} .. "
                 f"{f(m['in_mission_ci_high'])} | {m['errors']} |")
    L.append("")
    if not res["paired"]:
        L.append(NO_PAIR)
        return "\n".join(L) + "\n"
    L += ["| timing | immediate | metric | pairs | mean timing | mean immediate | relative reduction | p | note |",
          "|---|---|---|---|---|---|---|---|---|"]
    for p in res["paired"]:
        L.append(f"| {p['timing']} | {p['immediate']} | {p['metric']} | {p['n']} | {f(p['mean_a'])} | "
                 f"{f(p['mean_b'])} | {f(p['rel_reduction'])} | {f(p['p'])} | {p['note']} |")
    return "\n".join(L) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("dirs", nargs="+", type=Path, help="campaign output folders (with trials.csv)")
    a = ap.parse_args(argv)
    res = combine(a.dirs)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "combined.json").write_text(json.dumps(res, indent=2, default=str) + "\n")
    text = _md(res)
    (a.out / "combined.md").write_text(text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
