"""A campaign's summary.csv, paired.csv, report.md and plots, from the trial rows.

summary.csv, one row per cell: the trials, errors, the collision rate (trials with at least one
collision over the trials that ran) with its Wilson 95 % interval, the clearance percentiles
(5 / 50 / 95) and the mean extra path and time against the same seeds without obstacles.

paired.csv: timing against immediate over the same seeds. For each cell whose sim.avoid is
"timing", the cell that differs from it only in the method (the axis that sets sim.avoid) and
whose sim.avoid is "immediate"; the pairs are trial i of both (the same seed). Per context and
pooled over all contexts ("all"), on extra path and on extra time: the means, the mean relative
reduction 1 - mean(timing) / mean(immediate), the median difference, and Wilcoxon's signed-rank
test (scipy, two-sided).
"""

from __future__ import annotations

import io
import math
from collections import Counter, defaultdict
from pathlib import Path

from .spec import Campaign
from .stats import paired_test, percentiles, wilson
from .trial import collided_in_mission

NO_PAIR = "(no method axis with both timing and immediate: no paired test)"

__all__ = ["write_report", "cell_summary", "paired_rows", "SUMMARY_COLUMNS", "PAIRED_COLUMNS"]

RESULTS = ("complete", "collision", "timeout", "fault", "error")
SUMMARY_STATS = ["avoid", "trials", "errors", "n", "collided", "collision_rate", "collision_ci_low",
                 "collision_ci_high", "collided_in_mission", "clearance_p5_m", "clearance_p50_m", "clearance_p95_m",
                 "mean_extra_path_m", "mean_extra_time_s", "mean_path_length_m", "mean_mission_time_s"] + [f"n_{r}" for r in RESULTS]
PAIRED_COLUMNS = ["timing", "immediate", "context", "metric", "n", "mean_timing", "mean_immediate",
                  "rel_reduction", "mean_diff", "median_diff", "wilcoxon_stat", "p", "note"]


def SUMMARY_COLUMNS(camp: Campaign) -> list[str]:  # noqa: N802 - a column list per campaign
    return ["cell"] + camp.columns + SUMMARY_STATS


def _mean(values):
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(sum(v) / len(v)) if v else math.nan


def _rate(rows):
    ran = [r for r in rows if r["result"] != "error"]
    hit = sum(1 for r in ran if (r.get("collisions") or 0) > 0)
    lo, hi = wilson(hit, len(ran))
    return len(ran), hit, (hit / len(ran) if ran else math.nan), lo, hi


def _hit_in_mission(rows) -> int:
    """Trials with a contact that began before the mission was complete."""
    return sum(1 for r in rows if r["result"] != "error" and collided_in_mission(r))


def cell_summary(camp: Campaign, rows: list[dict]) -> list[dict]:
    by_cell = defaultdict(list)
    for r in rows:
        by_cell[r["cell"]].append(r)
    out = []
    for cell in camp.cells:
        rs = by_cell.get(cell.index, [])
        n, hit, rate, lo, hi = _rate(rs)
        p5, p50, p95 = percentiles([r.get("min_clearance_m") for r in rs if r["result"] != "error"])
        counts = Counter(r["result"] for r in rs)
        s = {"cell": cell.index, **cell.coords, "avoid": cell.avoid, "trials": len(rs), "errors": counts["error"],
             "n": n, "collided": hit, "collision_rate": rate, "collision_ci_low": lo, "collision_ci_high": hi,
             "collided_in_mission": _hit_in_mission(rs),
             "clearance_p5_m": p5, "clearance_p50_m": p50, "clearance_p95_m": p95,
             "mean_extra_path_m": _mean([r.get("extra_path_m") for r in rs]),
             "mean_extra_time_s": _mean([r.get("extra_time_s") for r in rs]),
             "mean_path_length_m": _mean([r.get("path_length_m") for r in rs]),
             "mean_mission_time_s": _mean([r.get("mission_time_s") for r in rs])}
        s.update({f"n_{k}": counts[k] for k in RESULTS})
        out.append(s)
    return out


def _pairs(camp: Campaign):
    """[(timing cell, immediate cell, context label)] over the method axis."""
    if camp.method_axis is None:
        return []
    ctx = {}
    for c in camp.cells:
        key = tuple((k, v) for k, v in c.coords.items() if k != camp.method_axis)
        ctx.setdefault(key, []).append(c)
    out = []
    for key, cells in ctx.items():
        label = ", ".join(f"{k}={v}" for k, v in key) or "base"
        for t in (c for c in cells if c.avoid == "timing"):
            for i in (c for c in cells if c.avoid == "immediate"):
                out.append((t, i, label))
    return out


def paired_rows(camp: Campaign, rows: list[dict]) -> tuple[list[dict], dict]:
    """(paired.csv rows, {(timing, immediate, metric): [(immediate value, timing value)]} pooled)."""
    by = {(r["cell"], r["trial"]): r for r in rows}
    out, pooled = [], defaultdict(lambda: ([], []))
    for t, i, label in _pairs(camp):
        tn, im = t.coords[camp.method_axis], i.coords[camp.method_axis]
        for metric in ("extra_path_m", "extra_time_s"):
            a, b = [], []
            for k in range(camp.trials):
                rt, ri = by.get((t.index, k)), by.get((i.index, k))
                if rt is None or ri is None:
                    continue
                a.append(rt.get(metric))
                b.append(ri.get(metric))
            res = paired_test(a, b)
            out.append(_prow(tn, im, label, metric, res))
            pa, pb = pooled[(tn, im, metric)]
            pa += a
            pb += b
    pooled_pairs = {}
    for (tn, im, metric), (a, b) in pooled.items():
        out.append(_prow(tn, im, "all", metric, paired_test(a, b)))
        pooled_pairs[(tn, im, metric)] = [(y, x) for x, y in zip(a, b) if x is not None and y is not None]
    return out, pooled_pairs


def _prow(tn, im, label, metric, res):
    return {"timing": tn, "immediate": im, "context": label, "metric": metric, "n": res["n"],
            "mean_timing": res["mean_a"], "mean_immediate": res["mean_b"], "rel_reduction": res["rel_reduction"],
            "mean_diff": res["mean_diff"], "median_diff": res["median_diff"], "wilcoxon_stat": res["wilcoxon_stat"],
            "p": res["p"], "note": res["note"]}


def _methods(camp: Campaign, rows) -> list[dict]:
    """The collision rate per method value, pooled over every other axis."""
    col = camp.method_axis
    groups = defaultdict(list)
    for r in rows:
        groups[r.get(col, "all") if col else "all"].append(r)
    order = []
    for c in camp.cells:
        m = c.coords.get(col, "all") if col else "all"
        if m not in order:
            order.append(m)
    out = []
    for m in order:
        n, hit, rate, lo, hi = _rate(groups[m])
        hm = _hit_in_mission(groups[m])
        hlo, hhi = wilson(hm, n)
        out.append({"method": m, "n": n, "collided": hit, "rate": rate, "ci_low": lo, "ci_high": hi,
                    "collided_in_mission": hm, "in_mission_ci_low": hlo, "in_mission_ci_high": hhi,
                    "errors": sum(1 for r in groups[m] if r["result"] == "error")})
    return out


def _fmt(v, nd=3):
    if v is None:
        return ""
    if isinstance(v, float):
        if math.isnan(v):
            return "n/a"
        return f"{v:.{nd}g}" if abs(v) < 1e-3 and v != 0 else f"{v:.{nd}f}"
    return str(v)


def _plots(camp, summary, rows, pooled_pairs, out: Path) -> list[str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from .runner import write_atomic
    files = []
    labels = [", ".join(str(s[c]) for c in camp.columns) or "base" for s in summary]
    h = max(2.5, 0.22 * len(summary) + 1.0)
    # collision rate with its Wilson interval
    fig, ax = plt.subplots(figsize=(8, h))
    y = np.arange(len(summary))
    rate = np.array([s["collision_rate"] for s in summary], dtype=float)
    lo = np.array([s["collision_ci_low"] for s in summary], dtype=float)
    hi = np.array([s["collision_ci_high"] for s in summary], dtype=float)
    ax.errorbar(rate, y, xerr=[np.nan_to_num(rate - lo), np.nan_to_num(hi - rate)], fmt="o", ms=4, capsize=2)
    ax.set_yticks(y, labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(-0.02, 1.02)
    ax.set_xlabel("collision rate (Wilson 95 % interval)")
    ax.set_title(f"{camp.path.name}: {camp.trials} trials per cell")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    write_atomic(out / "collision_rate.png", buf.getvalue())
    files.append("collision_rate.png")
    # clearance distributions
    fig, ax = plt.subplots(figsize=(8, h))
    data = []
    for s in summary:
        v = [r["min_clearance_m"] for r in rows if r["cell"] == s["cell"] and r.get("min_clearance_m") is not None]
        data.append(v if v else [np.nan])
    ax.boxplot(data, orientation="horizontal", whis=(5, 95), showfliers=True, flierprops={"markersize": 2})
    ax.set_yticks(y + 1, labels, fontsize=7)
    ax.invert_yaxis()
    ax.axvline(0.0, color="r", lw=1)
    ax.set_xlabel("minimum surface clearance per trial, m (box: quartiles, whiskers: 5 / 95 %)")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    write_atomic(out / "clearance.png", buf.getvalue())
    files.append("clearance.png")
    # timing against immediate, paired
    if pooled_pairs:
        fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
        for ax, metric, unit in ((axes[0], "extra_path_m", "m"), (axes[1], "extra_time_s", "s")):
            allv = []
            for (tn, im, m), pts in pooled_pairs.items():
                if m != metric or not pts:
                    continue
                xs, ys = zip(*pts)
                ax.scatter(xs, ys, s=8, alpha=0.6, label=f"{tn} vs {im}")
                allv += list(xs) + list(ys)
            if allv:
                a, b = min(allv), max(allv)
                ax.plot([a, b], [a, b], "k--", lw=1)
            ax.set_xlabel(f"immediate: {metric} ({unit})")
            ax.set_ylabel(f"timing: {metric} ({unit})")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        fig.suptitle("timing against immediate, the same seeds (below the diagonal: timing is cheaper)")
        fig.tight_layout()
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90)
        plt.close(fig)
        write_atomic(out / "timing_vs_immediate.png", buf.getvalue())
        files.append("timing_vs_immediate.png")
    return files


def write_report(camp: Campaign, rows: list[dict], baseline_rows: list[dict], out, wall_s: float,
                 nthreads: int) -> dict:
    from .runner import _csv_text, write_atomic
    out = Path(out)
    summary = cell_summary(camp, rows)
    write_atomic(out / "summary.csv", _csv_text(SUMMARY_COLUMNS(camp), summary))
    paired, pooled_pairs = paired_rows(camp, rows)
    write_atomic(out / "paired.csv", _csv_text(PAIRED_COLUMNS, paired))
    methods = _methods(camp, rows)
    plots = _plots(camp, summary, rows, pooled_pairs, out)
    n_tasks = len(rows) + len(baseline_rows)
    errors = [r for r in rows + baseline_rows if r["result"] == "error"]
    cpu = [r["cpu_time_s"] for r in rows + baseline_rows if r.get("cpu_time_s") is not None]
    cpu_run = sum(cpu) / len(cpu) if cpu else math.nan
    unanswered = Counter(p for r in rows + baseline_rows for p in (r.get("params_unanswered") or "").split())
    figures = {"trials": len(rows), "baseline_runs": len(baseline_rows), "errors": len(errors),
               "wall_s": round(wall_s, 3), "threads": nthreads,
               "tasks_per_s": round(n_tasks / wall_s, 4) if wall_s > 0 else None,
               "tasks_per_s_per_worker": round(n_tasks / wall_s / nthreads, 4) if wall_s > 0 else None,
               "cpu_s_per_run": round(cpu_run, 3) if cpu else None,
               "methods": methods, "paired_all": [p for p in paired if p["context"] == "all"]}
    L = [f"# Campaign {camp.path.name}", "",
         f"- base: `{camp.base}`; {len(camp.cells)} cells x {camp.trials} trials (seeds {camp.seed} .. "
         f"{camp.seed + camp.trials - 1}, the same in every cell){'; a no-obstacle baseline per seed' if camp.baseline else ''}",
         f"- {n_tasks} runs in {wall_s:.1f} s on {nthreads} worker thread(s): "
         f"{figures['tasks_per_s']} runs/s, {figures['tasks_per_s_per_worker']} per worker; "
         f"{_fmt(cpu_run)} CPU s per run in the workers",
         f"- errors: {len(errors)}" + (f" (first: {errors[0]['error']})" if errors else ""), ""]
    if unanswered:
        L += ["Parameters the robot did not answer (PARAM_SET without PARAM_VALUE: unknown to this firmware, "
              "so they had no effect): " + ", ".join(f"{k} ({v} runs)" for k, v in sorted(unanswered.items())), ""]
    L += ["## Collision rate per method (pooled over the other axes)", "",
          "| method | trials | collided | rate | Wilson 95 % | collided before the mission was complete | Wilson 95 % "
          "| errors |", "|---|---|---|---|---|---|---|---|"]
    for m in methods:
        L.append(f"| {m['method']} | {m['n']} | {m['collided']} | {_fmt(m['rate'])} | "
                 f"{_fmt(m['ci_low'])} .. {_fmt(m['ci_high'])} | {m['collided_in_mission']} | "
                 f"{_fmt(m['in_mission_ci_low'])} .. {_fmt(m['in_mission_ci_high'])} | {m['errors']} |")
    L += ["", "## Timing against immediate (paired over the same seeds)", ""]
    if paired:
        L += ["| timing | immediate | context | metric | pairs | mean timing | mean immediate | relative reduction "
              "| median diff | Wilcoxon p | note |", "|---|---|---|---|---|---|---|---|---|---|---|"]
        for p in sorted(paired, key=lambda p: (p["context"] != "all", p["timing"], p["context"], p["metric"])):
            L.append(f"| {p['timing']} | {p['immediate']} | {p['context']} | {p['metric']} | {p['n']} | "
                     f"{_fmt(p['mean_timing'])} | {_fmt(p['mean_immediate'])} | {_fmt(p['rel_reduction'])} | "
                     f"{_fmt(p['median_diff'])} | {_fmt(p['p'])} | {p['note']} |")
    else:
        L.append(NO_PAIR)
    L += ["", "## Per cell", "", "| cell | " + " | ".join(camp.columns) + " | trials | errors | collision rate | "
          "Wilson 95 % | clearance p5 / p50 / p95 (m) | extra path (m) | extra time (s) |",
          "|---" * (len(camp.columns) + 8) + "|"]
    for s in summary:
        L.append(f"| {s['cell']} | " + " | ".join(str(s[c]) for c in camp.columns) +
                 f" | {s['trials']} | {s['errors']} | {_fmt(s['collision_rate'])} | {_fmt(s['collision_ci_low'])} .. "
                 f"{_fmt(s['collision_ci_high'])} | {_fmt(s['clearance_p5_m'])} / {_fmt(s['clearance_p50_m'])} / "
                 f"{_fmt(s['clearance_p95_m'])} | {_fmt(s['mean_extra_path_m'])} | {_fmt(s['mean_extra_time_s'])} |")
    L += ["", "## Plots", ""] + [f"![{p}]({p})" for p in plots]
    L += ["", "Files: trials.csv (a row per trial; `overrides` is what `sur-sim run BASE --seed SEED --set ...` "
          "needs to rerun it alone), baseline.csv, summary.csv, paired.csv."]
    write_atomic(out / "report.md", "\n".join(L) + "\n")
    return figures
