"""Issue 9's campaign throughput: trials per second per worker with 1 and 2 workers, native
backend, camera "model", on a subset of the encounter campaigns, and what the full grid costs.

    python -m bench.campaign --out build/bench/campaign [--trials 4] [--geometries head_on,cross90_left]
        [--sigmas 0.0] [--speeds 0.10] [--methods "timing k=1.5,immediate"] [--workers 1,2]

Each subset campaign (every listed geometry, the chosen sigmas / speeds / methods, ``--trials``
per cell, its no-obstacle baseline) is written under --out as a campaign file and run with
`run_campaign` on a LocalCluster of N workers (processes, one thread each); the throughput is
the runs (trials + baseline runs) over the wall time from the first submission to the last
row (the cluster's start is not counted), per worker. The full grid (every geometry x 3 speeds
x 3 sigmas x 6 methods x 300 trials, + 300 baseline runs per geometry) is then priced at the
measured 2-worker rate.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CAMPAIGNS = REPO / "hil" / "scenarios" / "campaigns"


def _dump(doc: dict) -> str:
    from hil.campaign.spec import toml_text
    out = []
    for k in ("base", "trials", "seed", "timeout_s", "baseline"):
        if k in doc:
            out.append(f"{k} = {toml_text(doc[k])}")
    if doc.get("grid"):
        out.append("[grid]")
        out += [f'"{k}" = {toml_text(v)}' for k, v in doc["grid"].items()]
    if doc.get("jitter"):
        out.append("[jitter]")
        out += [f'"{k}" = {toml_text(v)}' for k, v in doc["jitter"].items()]
    for e in doc.get("variant", []):
        out.append("[[variant]]")
        out += [f'"{k}" = {toml_text(v)}' for k, v in e.items()]
    for name, entries in doc.get("axis", {}).items():
        for e in entries:
            out.append(f"[[axis.{name}]]")
            out += [f'"{k}" = {toml_text(v)}' for k, v in e.items()]
    return "\n".join(out) + "\n"


def subset_campaign(geometry: str, trials: int, sigmas=None, speeds=None, methods=None, seed: int = 1,
                    duration_s: float | None = None, baseline: bool = True) -> str:
    """A campaign file's text: the geometry's campaign cut down to the subset (``duration_s``:
    a shorter sim.duration_s for the trials, for smoke tests)."""
    doc = tomllib.loads((CAMPAIGNS / f"{geometry}.campaign.toml").read_text())
    doc["base"] = str(CAMPAIGNS / doc["base"])
    doc["trials"] = trials
    doc["seed"] = seed
    doc["baseline"] = baseline
    if duration_s is not None:
        doc["grid"]["sim.duration_s"] = [float(duration_s)]
    if sigmas is not None:
        doc["grid"]["sensors.camera.velocity_sigma_mps"] = [float(s) for s in sigmas]
    if methods is not None:
        doc["variant"] = [v for v in doc["variant"] if v["name"] in methods]
    if speeds is not None and "axis" in doc:
        doc["axis"]["speed"] = [e for e in doc["axis"]["speed"] if e["name"].split()[0] in speeds]
    return _dump(doc)


def full_grid_runs() -> dict:
    from hil.campaign.spec import load_campaign
    cells = trials = baseline = 0
    for f in sorted(CAMPAIGNS.glob("*.campaign.toml")):
        c = load_campaign(f)
        cells += len(c.cells)
        trials += len(c.cells) * c.trials
        baseline += c.trials if c.baseline else 0
    return {"cells": cells, "trials": trials, "baseline_runs": baseline, "runs": trials + baseline}


def run(out: Path, trials: int = 4, geometries=("head_on", "cross90_left"), sigmas=("0.0",), speeds=("0.10",),
        methods=("timing k=1.5", "immediate"), workers=(1, 2), duration_s=None, baseline=True) -> dict:
    from hil.campaign.runner import connect, run_campaign
    from hil.campaign.spec import load_campaign
    out.mkdir(parents=True, exist_ok=True)
    camps = []
    for g in geometries:
        p = out / f"{g}.campaign.toml"
        p.write_text(subset_campaign(g, trials, sigmas, speeds, methods, duration_s=duration_s, baseline=baseline))
        camps.append(load_campaign(p))
    res = {"trials_per_cell": trials, "geometries": list(geometries), "sigmas": list(sigmas), "speeds": list(speeds),
           "methods": list(methods), "by_workers": {}}
    for n in workers:
        client, cluster = connect(workers=n)
        try:
            runs = wall = 0.0
            sim = 0.0
            cpu: list[float] = []
            results: dict = {}
            for c in camps:
                t0 = time.perf_counter()
                fig = run_campaign(c, out / f"w{n}" / c.path.stem, client=client, show_progress=False)
                wall += time.perf_counter() - t0
                runs += fig["trials"] + fig["baseline_runs"]
                d = out / f"w{n}" / c.path.stem
                with open(d / "trials.csv") as f:
                    for r in csv.DictReader(f):
                        results[r["result"]] = results.get(r["result"], 0) + 1
                        sim += float(r["sim_time_s"] or 0.0)
                        cpu.append(float(r["cpu_time_s"]))
                if (d / "baseline.csv").is_file():
                    with open(d / "baseline.csv") as f:
                        cpu += [float(r["cpu_time_s"]) for r in csv.DictReader(f)]
        finally:
            client.close()
            cluster.close()
        res["by_workers"][str(n)] = {"runs": int(runs), "wall_s": round(wall, 2), "runs_per_s": round(runs / wall, 4),
                                     "runs_per_s_per_worker": round(runs / wall / n, 4),
                                     "sim_s_per_trial": round(sim / max(1, sum(results.values())), 2),
                                     "cpu_s_per_run": round(sum(cpu) / max(1, len(cpu)), 3),
                                     "results": results}
    full = full_grid_runs()
    rate = res["by_workers"][str(max(workers))]["runs_per_s"]
    full["hours_at_measured_rate"] = round(full["runs"] / rate / 3600, 1)
    full["workers"] = max(workers)
    cpu_run = res["by_workers"][str(max(workers))]["cpu_s_per_run"]
    full["cpu_s_per_run"] = cpu_run
    full["core_hours"] = round(full["runs"] * cpu_run / 3600, 1)
    res["full_grid"] = full
    (out / "campaign.json").write_text(json.dumps(res, indent=2) + "\n")
    return res


def summary(res: dict) -> str:
    lines = [f"campaign throughput (native, camera model; {len(res['geometries'])} geometries x "
             f"{len(res['methods'])} methods x {res['trials_per_cell']} trials + baselines):"]
    for n, r in res["by_workers"].items():
        lines.append(f"  {n} worker(s): {r['runs']} runs in {r['wall_s']:.1f} s = {r['runs_per_s']:.3f} runs/s, "
                     f"{r['runs_per_s_per_worker']:.3f} per worker ({r['sim_s_per_trial']:.1f} simulated s per trial, "
                     f"{r['cpu_s_per_run']:.2f} CPU s per run in the worker: {1 / r['cpu_s_per_run']:.3f} runs/s "
                     f"per uncontended worker)")
    f = res["full_grid"]
    lines.append(f"  full grid: {f['cells']} cells, {f['trials']} trials + {f['baseline_runs']} baseline runs = "
                 f"{f['runs']} runs: {f['hours_at_measured_rate']} h at the {f['workers']}-worker rate; "
                 f"{f['core_hours']} core-hours of worker CPU")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "build" / "bench" / "campaign")
    ap.add_argument("--trials", type=int, default=4)
    ap.add_argument("--geometries", default="head_on,cross90_left")
    ap.add_argument("--sigmas", default="0.0")
    ap.add_argument("--speeds", default="0.10")
    ap.add_argument("--methods", default="timing k=1.5,immediate")
    ap.add_argument("--workers", default="1,2")
    a = ap.parse_args(argv)
    res = run(a.out, a.trials, a.geometries.split(","), a.sigmas.split(","), a.speeds.split(","),
              a.methods.split(","), [int(w) for w in a.workers.split(",")])
    print(summary(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
