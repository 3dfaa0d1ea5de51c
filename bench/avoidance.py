"""Issue 9's figures: the encounter campaigns (every geometry of hil/scenarios/campaigns, cut
down to what this machine can run) on a LocalCluster, pooled with hil.campaign.combine, and
the paper's scenarios (Figs. 30-33) with the camera rendered, beside the paper's figures.

    python -m bench.avoidance --out build/bench/avoidance [--trials 12] [--sigmas 0.02]
        [--speeds 0.10] [--methods "timing k=1.5,immediate,none"] [--workers 2] [--no-paper]
        [--geometries head_on,static,...]

Writes per geometry a campaign folder (trials.csv, summary.csv, paired.csv, report.md), then
combined.json / combined.md (collision rate per method with its Wilson interval, over the
geometries the camera can see and over all; timing against immediate paired over the same
seeds), and paper.json / paper.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CAMPAIGNS = REPO / "hil" / "scenarios" / "campaigns"
SCENARIOS = REPO / "hil" / "scenarios"
# A forward camera with a 90 degree field of view cannot see these coming (from behind, or
# at the edge of the view until the zone): reported apart.
BLIND = ("cross45_left", "cross45_right", "overtaken")
PAPER = {"avoid_static_30": "Fig. 30", "avoid_dynamic_31": "Fig. 31", "avoid_mission_32": "Figs. 32-33"}


def geometries() -> list[str]:
    return sorted(p.name[:-len(".campaign.toml")] for p in CAMPAIGNS.glob("*.campaign.toml"))


def run_campaigns(out: Path, trials: int, sigmas, speeds, methods, workers: int, only=None) -> dict:
    from bench.campaign import subset_campaign
    from hil.campaign.combine import combine
    from hil.campaign.runner import connect, run_campaign
    from hil.campaign.spec import load_campaign
    out.mkdir(parents=True, exist_ok=True)
    client, cluster = connect(workers=workers)
    dirs = {}
    t0 = time.perf_counter()
    try:
        for g in only or geometries():
            p = out / f"{g}.campaign.toml"
            p.write_text(subset_campaign(g, trials, sigmas, speeds, methods))
            d = out / g
            run_campaign(load_campaign(p), d, client=client, show_progress=sys.stderr.isatty())
            dirs[g] = d
            print(f"  {g}: done ({time.perf_counter() - t0:.0f} s)", flush=True)
    finally:
        client.close()
        cluster.close()
    seen = [d for g, d in dirs.items() if g not in BLIND]
    blind = [d for g, d in dirs.items() if g in BLIND]
    res = {"trials_per_cell": trials, "sigmas": list(sigmas), "speeds": list(speeds), "methods": list(methods),
           "workers": workers, "wall_s": round(time.perf_counter() - t0, 1),
           "seen": combine(seen) if seen else None, "all": combine(list(dirs.values())),
           "blind": combine(blind) if blind else None,
           "per_geometry": {g: combine([d]) for g, d in dirs.items()}}
    return res


def run_paper(out: Path) -> dict:
    from hil.scenario import load
    from hil.sim.run import run_scenario
    res = {}
    for name in PAPER:
        for avoid in ("timing", "immediate", "none"):
            d = out / f"{name}-{avoid}"
            r = run_scenario(load(SCENARIOS / f"{name}.toml", [f'sim.avoid="{avoid}"']), d)
            res[f"{name}/{avoid}"] = {
                "result": r["result"], "collisions": r["collisions"], "min_clearance_m": r["min_clearance_m"],
                "path_length_m": r["path_length_m"], "mission_time_s": r["mission_time_s"],
                "targets_reached": sum(t["reached"] for t in r["targets"]), "targets": len(r["targets"]),
                "skipped": [t for _, t in r["statustext"] if "skipped" in t]}
            print(f"  {name} {avoid}: {res[f'{name}/{avoid}']}", flush=True)
    return res


def _m(x, unit="", scale=1.0, fmt=".2f"):
    return "-" if x is None else f"{x * scale:{fmt}}{unit}"


def markdown(camp: dict | None, paper: dict | None) -> str:
    lines = ["# Avoidance figures (`python -m bench.avoidance`)", ""]
    if camp:
        lines += [f"Encounter campaigns: {camp['trials_per_cell']} trials per cell, sigma_v {camp['sigmas']}, "
                  f"speeds {camp['speeds']}, methods {camp['methods']}, {camp['workers']} workers, "
                  f"{camp['wall_s']:.0f} s.", ""]
        from hil.campaign.combine import _md
        for part, what in (("seen", "geometries the camera sees coming"), ("blind", f"blind geometries {BLIND}"),
                           ("all", "all geometries")):
            if camp[part] is not None:
                lines += [f"## {what}", "", _md(camp[part]).split("\n", 2)[2]]
        lines += ["## Per geometry", "", "| geometry | method | trials | collided | before the mission was complete |",
                  "|---|---|---|---|---|"]
        for g, c in camp["per_geometry"].items():
            for m in c["methods"]:
                lines.append(f"| {g} | {m['method']} | {m['n']} | {m['collided']} | {m['collided_in_mission']} |")
        lines.append("")
    if paper:
        lines += ["## The paper's scenarios (camera rendered, native build)", "",
                  "| scenario | method | result | collisions | min clearance | path | time | targets | skipped |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for k, v in paper.items():
            name, avoid = k.split("/")
            lines.append(f"| {PAPER[name]} | {avoid} | {v['result']} | {v['collisions']} | "
                         f"{_m(v['min_clearance_m'], ' m')} | {_m(v['path_length_m'], ' m')} | "
                         f"{_m(v['mission_time_s'], ' s', fmt='.1f')} | {v['targets_reached']}/{v['targets']} | "
                         f"{len(v['skipped'])} |")
        lines += ["", "The paper (Figs. 32-34): 76 s and 1057 cm with the timing, 92 s and 1394 cm without; "
                  "minimum clearance 27 cm."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "build" / "bench" / "avoidance")
    ap.add_argument("--trials", type=int, default=12)
    ap.add_argument("--sigmas", default="0.02")
    ap.add_argument("--speeds", default="0.10")
    ap.add_argument("--methods", default="timing k=2.5,immediate,none")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--geometries", default="", help="comma-separated subset of the geometries (default: all)")
    ap.add_argument("--no-paper", action="store_true")
    ap.add_argument("--no-campaign", action="store_true")
    a = ap.parse_args(argv)
    only, known = [g for g in a.geometries.split(",") if g], geometries()
    unknown = sorted(set(only) - set(known))
    if unknown:
        ap.error(f"unknown geometries {unknown}; known: {known}")
    a.out.mkdir(parents=True, exist_ok=True)
    camp = paper = None
    if not a.no_campaign:
        camp = run_campaigns(a.out / "campaigns", a.trials, a.sigmas.split(","), a.speeds.split(","),
                             a.methods.split(","), a.workers, only)
        (a.out / "combined.json").write_text(json.dumps(camp, indent=2) + "\n")
    if not a.no_paper:
        paper = run_paper(a.out / "paper")
        (a.out / "paper.json").write_text(json.dumps(paper, indent=2) + "\n")
    md = markdown(camp, paper)
    (a.out / "avoidance.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
