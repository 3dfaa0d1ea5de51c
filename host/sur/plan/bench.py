"""``sur bench planners``: the paper's Tables 1-2 and Figs 13-15 redone against the optimum.

Instances: the start at the origin and n targets uniform in the paper's 2.5 x 1.5 x 0.3 m
volume, drawn from ``numpy.random.default_rng(1000 n + run)``; algorithm seeds are the run
index. Every algorithm runs with and without local search; for PSO, GA and GWO local
search polishes the final tour, so their "with" run is the "without" run plus the polish
(same seed, same result as ``plan(..., local_search=True)``), timed as the sum. The
reference is LKH (``elkai``) on the distances rounded to micrometres; gaps are
``length / LKH - 1`` on the exact float distances (so a gap can be a hair below 0).

Outputs in the chosen folder:

- ``sizes.csv``: n, run, algo, local_search, length_m, lkh_m, gap_pct, time_s, for
  n = 5..100 step 5, 5 runs (Tables 1-2 and Figs 13-14 of the paper).
- ``fig13_length.png``, ``fig14_time.png``: mean length (and LKH) and mean time by n.
- ``convergence.csv``, ``fig15_convergence.png``: best length by iteration at n = 100,
  drawn against the tours built so far (iterations times population size), so that the
  algorithms' very different iteration sizes compare fairly.
- ``ablation.csv``: the improved ACO without local search with one of the paper's
  mechanisms switched off at a time (the 20 headline instances).
- ``headline.csv``: origin + 100 targets, 20 instances: every algorithm's mean and worst
  gap and mean time; improved ACO with local search at 1000 targets.
- ``summary.txt``: the tables that the command prints.
"""

from __future__ import annotations

import csv
import os
import platform
import time

import numpy as np

from . import plan
from .common import polish
from .problem import Problem, random_targets

ALGOS = ("improved-aco", "aco", "pso", "pso-rk", "ga", "gwo")
POLISHED = ("pso", "pso-rk", "ga", "gwo")  # local search = polish of the final tour
#: The paper's Table 1 (cm) and Table 2 (s) averages at 100 targets.
PAPER_TABLE = {"aco": (4487.35, 22.15), "pso": (8230.32, 29.38), "pso-rk": (8230.32, 29.38), "ga": (3015.58, 40.18),
               "gwo": (4348.72, 51.62), "improved-aco": (2057.87, 14.27)}


def lkh(problem: Problem, runs: int = 10) -> tuple[float, float]:
    """(length of LKH's tour in metres, seconds LKH took)."""
    import elkai

    m = np.rint(problem.d * 1e6).astype(np.int64).tolist()
    t0 = time.perf_counter()
    tour = elkai.DistanceMatrix(m).solve_tsp(runs=runs)
    dt = time.perf_counter() - t0
    return problem.length(tour[:-1]), dt


def instance(n: int, run: int) -> Problem:
    return Problem.from_targets(random_targets(n, np.random.default_rng(1000 * n + run)))


def run_pair(problem: Problem, algo: str, seed: int):
    """[(local_search, length, time, history)] for one algorithm, without and with LS."""
    out = []
    if algo in POLISHED:
        r = plan(problem, algo=algo, seed=seed, local_search=False)
        out.append((False, r.length_m, r.elapsed_s, r.history))
        from .common import Result
        t0 = time.perf_counter()
        p = polish(problem, Result(tour=r.tour.copy(), length=r.length_m, history=r.history.copy()), True)
        out.append((True, p.length, r.elapsed_s + time.perf_counter() - t0, p.history))
    else:
        for ls in (False, True):
            r = plan(problem, algo=algo, seed=seed, local_search=ls)
            out.append((ls, r.length_m, r.elapsed_s, r.history))
    return out


def tours_per_iteration() -> dict:
    """algo -> (tours built per iteration, tours built before the first iteration)."""
    from .aco import ASParams
    from .ga import GAParams
    from .gwo import GWOParams
    from .improved_aco import ImprovedACOParams
    from .pso import PSOParams
    from .spso import SPSOParams

    ia = ImprovedACOParams()
    return {"improved-aco": (ia.ants, ia.pso.particles * (ia.pso.iterations + 1)),
            "aco": (ASParams().ants, 0), "pso": (SPSOParams().particles, SPSOParams().particles),
            "pso-rk": (PSOParams().particles, PSOParams().particles),
            "ga": (GAParams().population, GAParams().population), "gwo": (GWOParams().wolves, GWOParams().wolves)}


def _label(algo, ls):
    return f"{algo}{'+LS' if ls else ''}"


def run(out_dir, quick: bool = False, progress=None) -> str:
    """Run the benchmark, write CSV + PNG into out_dir, return the summary text."""
    say = progress or (lambda msg: None)
    os.makedirs(out_dir, exist_ok=True)
    sizes = (5, 10) if quick else tuple(range(5, 101, 5))
    runs = 1 if quick else 5
    head_n, head_seeds = (30, 3) if quick else (100, 20)
    big_n, big_seeds = (150, 1) if quick else (1000, 3)
    conv_n = 20 if quick else 100
    t_start = time.perf_counter()

    # ---- Tables 1-2, Figs 13-14
    rows = []
    for n in sizes:
        for r in range(runs):
            problem = instance(n, r)
            ref, ref_t = lkh(problem)
            rows.append(dict(n=n, run=r, algo="lkh", local_search=False, length_m=ref, lkh_m=ref,
                             gap_pct=0.0, time_s=ref_t))
            for algo in ALGOS:
                for ls, length, el, _ in run_pair(problem, algo, r):
                    rows.append(dict(n=n, run=r, algo=algo, local_search=ls, length_m=length, lkh_m=ref,
                                     gap_pct=100 * (length / ref - 1), time_s=el))
        say(f"bench planners: sizes {n}/{sizes[-1]} done ({time.perf_counter() - t_start:.0f} s)")
    _write_csv(os.path.join(out_dir, "sizes.csv"), rows)

    # ---- Fig 15: convergence at conv_n (first instance)
    problem = instance(conv_n, 0)
    conv_ref, _ = lkh(problem)
    conv = []
    tpi = tours_per_iteration()
    for algo in ALGOS:
        per, before = tpi[algo]
        for ls, _, _, hist in run_pair(problem, algo, 0):
            for i, L in enumerate(hist, start=1):
                conv.append(dict(algo=algo, local_search=ls, iteration=i, tours_built=before + per * i,
                                 best_length_m=L, lkh_m=conv_ref))
    _write_csv(os.path.join(out_dir, "convergence.csv"), conv)
    say(f"bench planners: convergence done ({time.perf_counter() - t_start:.0f} s)")

    # ---- headline: origin + head_n targets, head_seeds instances
    head = {}
    lkh_times, lkh1_times, refs = [], [], []
    for s in range(head_seeds):
        problem = Problem.from_targets(random_targets(head_n, np.random.default_rng(90_000 + s)))
        ref, ref_t = lkh(problem)
        _, t1 = lkh(problem, runs=1)
        refs.append(ref)
        lkh_times.append(ref_t)
        lkh1_times.append(t1)
        for algo in ALGOS:
            for ls, length, el, _ in run_pair(problem, algo, s):
                head.setdefault((algo, ls), []).append((100 * (length / ref - 1), el))
        say(f"bench planners: headline instance {s + 1}/{head_seeds} ({time.perf_counter() - t_start:.0f} s)")
    big = []
    for s in range(big_seeds):
        problem = Problem.from_targets(random_targets(big_n, np.random.default_rng(95_000 + s)))
        ref, ref_t = lkh(problem, runs=1)
        r = plan(problem, algo="improved-aco", seed=s, local_search=True)
        big.append((100 * (r.length_m / ref - 1), r.elapsed_s, ref_t))
        say(f"bench planners: {big_n} targets, instance {s + 1}/{big_seeds} ({time.perf_counter() - t_start:.0f} s)")

    head_rows = []
    for (algo, ls), v in head.items():
        a = np.array(v)
        head_rows.append(dict(n=head_n, instances=len(v), algo=algo, local_search=ls,
                              mean_gap_pct=a[:, 0].mean(), worst_gap_pct=a[:, 0].max(),
                              mean_time_s=a[:, 1].mean(), max_time_s=a[:, 1].max()))
    head_rows.append(dict(n=head_n, instances=head_seeds, algo="lkh(runs=10)", local_search=False,
                          mean_gap_pct=0.0, worst_gap_pct=0.0, mean_time_s=float(np.mean(lkh_times)),
                          max_time_s=float(np.max(lkh_times))))
    head_rows.append(dict(n=head_n, instances=head_seeds, algo="lkh(runs=1)", local_search=False,
                          mean_gap_pct=float("nan"), worst_gap_pct=float("nan"),
                          mean_time_s=float(np.mean(lkh1_times)), max_time_s=float(np.max(lkh1_times))))
    b = np.array(big)
    head_rows.append(dict(n=big_n, instances=big_seeds, algo="improved-aco", local_search=True,
                          mean_gap_pct=b[:, 0].mean(), worst_gap_pct=b[:, 0].max(),
                          mean_time_s=b[:, 1].mean(), max_time_s=b[:, 1].max()))
    _write_csv(os.path.join(out_dir, "headline.csv"), head_rows)

    # ---- ablation: each improvement of the paper switched off in turn (no local search)
    abl_rows = ablation(head_n, 4 if quick else head_seeds, say)
    _write_csv(os.path.join(out_dir, "ablation.csv"), abl_rows)

    _plots(out_dir, rows, conv, conv_n)
    summary = _summary(rows, head_rows, refs, head_n, sizes, runs, time.perf_counter() - t_start)
    summary += "\n\n" + _ablation_text(abl_rows)
    with open(os.path.join(out_dir, "summary.txt"), "w", encoding="utf-8") as f:
        f.write(summary + "\n")
    return summary


def ablation_variants():
    """(name, ImprovedACOParams) with one of the paper's mechanisms switched off each."""
    from .improved_aco import ImprovedACOParams
    from .pso import PSOParams

    full = ImprovedACOParams()
    return [
        ("improved-aco (all five)", full),
        ("fixed rho = 0.5 (no eq. 14)", ImprovedACOParams(rho_min=full.rho)),
        ("fixed alpha 1, beta 5", ImprovedACOParams(alpha0=1.0, alpha1=1.0, beta0=5.0, beta1=5.0)),
        ("fixed alpha 1, beta 2", ImprovedACOParams(alpha0=1.0, alpha1=1.0, beta0=2.0, beta1=2.0)),
        ("no PSO-trained pheromone", ImprovedACOParams(pso=PSOParams(particles=0, iterations=0))),
        ("every elite ant deposits (no eq. 18 draw)", ImprovedACOParams(probabilistic_deposit=False)),
        ("no elite selection: all 20 ants deposit", ImprovedACOParams(elite_fraction=1.0, best_weight=4.0)),
        ("no best-so-far deposit (e = 0)", ImprovedACOParams(best_weight=0.0)),
    ]


def ablation(n: int, instances: int, say=lambda m: None):
    """Mean gap to LKH of the improved ACO without local search, one mechanism off at a time."""
    from .improved_aco import ImprovedACO

    problems = []
    for s in range(instances):
        p = Problem.from_targets(random_targets(n, np.random.default_rng(90_000 + s)))
        problems.append((p, lkh(p)[0]))
    rows = []
    for name, params in ablation_variants():
        gaps, times = [], []
        for s, (p, ref) in enumerate(problems):
            t0 = time.perf_counter()
            r = ImprovedACO(p, np.random.default_rng(s), params).run(local_search=False)
            times.append(time.perf_counter() - t0)
            gaps.append(100 * (r.length / ref - 1))
        rows.append(dict(variant=name, n=n, instances=instances, mean_gap_pct=float(np.mean(gaps)),
                         worst_gap_pct=float(np.max(gaps)), mean_time_s=float(np.mean(times))))
    say("bench planners: ablation done")
    return rows


def _ablation_text(rows) -> str:
    r0 = rows[0]
    lines = [f"Ablation, improved ACO without local search: origin + {r0['n']} targets, {r0['instances']} instances",
             f"{'variant':<44}{'mean gap %':>12}{'worst gap %':>13}{'mean time s':>13}"]
    for r in rows:
        lines.append(f"{r['variant']:<44}{_z(r['mean_gap_pct']):>12.3f}{_z(r['worst_gap_pct']):>13.3f}{r['mean_time_s']:>13.3f}")
    return "\n".join(lines)


def _write_csv(path, rows):
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def _mean_by(rows, algo, ls, key, sizes):
    return [np.mean([r[key] for r in rows if r["algo"] == algo and r["local_search"] == ls and r["n"] == n])
            for n in sizes]


def _plots(out_dir, rows, conv, conv_n):
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    sizes = sorted({r["n"] for r in rows})
    colours = dict(zip(ALGOS, ("tab:red", "tab:blue", "tab:green", "tab:olive", "tab:orange", "tab:purple")))
    for key, fname, ylabel, logy in (("length_m", "fig13_length.png", "mean tour length (m)", True),
                                     ("time_s", "fig14_time.png", "mean planning time (s)", True)):
        fig = Figure(figsize=(11, 4.5))
        for col, ls in enumerate((False, True)):
            ax = fig.add_subplot(1, 2, col + 1)
            for algo in ALGOS:
                ax.plot(sizes, _mean_by(rows, algo, ls, key, sizes), "-o", ms=3, color=colours[algo], label=algo)
            if key == "length_m":
                ax.plot(sizes, _mean_by(rows, "lkh", False, key, sizes), "k--", label="LKH optimum")
            else:
                ax.plot(sizes, _mean_by(rows, "lkh", False, key, sizes), "k--", label="LKH (10 runs)")
            if logy:
                ax.set_yscale("log")
            ax.set_xlabel("targets")
            ax.set_ylabel(ylabel)
            ax.set_title("with 2-opt + Or-opt" if ls else "without local search (as published)", fontsize=10)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, fname), dpi=110)

    fig = Figure(figsize=(11, 4.5))
    for col, ls in enumerate((False, True)):
        ax = fig.add_subplot(1, 2, col + 1)
        ref = None
        for algo in ALGOS:
            pts = [(c["tours_built"], c["best_length_m"]) for c in conv if c["algo"] == algo and c["local_search"] == ls]
            if pts:
                a = np.array(pts)
                ax.plot(a[:, 0], a[:, 1], color=colours[algo], label=algo)
                ref = conv[0]["lkh_m"]
        if ref is not None:
            ax.axhline(ref, color="k", ls="--", label="LKH optimum")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("tours built (improved ACO: after its 1020 PSO-training tours)")
        ax.set_ylabel("best tour length so far (m)")
        ax.set_title(f"{conv_n} targets, {'with' if ls else 'without'} local search", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "fig15_convergence.png"), dpi=110)


def _z(x: float, nd: int = 3) -> float:
    """x rounded for printing, without a '-0.000'."""
    return round(float(x), nd) + 0.0


def _summary(rows, head_rows, refs, head_n, sizes, runs, total_s) -> str:
    lines = [f"sur bench planners: {platform.python_implementation()} {platform.python_version()}, "
             f"{platform.machine()}, one process, {total_s:.0f} s in all", ""]
    n_max = sizes[-1]
    lines.append(f"Table 1-2 redone: {n_max} targets, {runs} runs (instances seeded 1000 n + run)")
    lines.append(f"{'algorithm':<18}{'mean length m':>14}{'gap %':>9}{'time s':>9}   paper Tables 1-2 at 100 targets: cm, s")
    for algo in ALGOS:
        for ls in (False, True):
            sel = [r for r in rows if r["n"] == n_max and r["algo"] == algo and r["local_search"] == ls]
            paper = PAPER_TABLE[algo]
            note = f"   {paper[0]:8.2f} {paper[1]:6.2f}" if not ls else ""
            lines.append(f"{_label(algo, ls):<18}{np.mean([r['length_m'] for r in sel]):>14.4f}"
                         f"{_z(np.mean([r['gap_pct'] for r in sel])):>9.3f}{np.mean([r['time_s'] for r in sel]):>9.3f}{note}")
    sel = [r for r in rows if r["n"] == n_max and r["algo"] == "lkh"]
    lines.append(f"{'LKH':<18}{np.mean([r['length_m'] for r in sel]):>14.4f}{0:>9.3f}{np.mean([r['time_s'] for r in sel]):>9.3f}")
    lines.append("")
    lines.append(f"Mean gap to LKH (%) by number of targets ({runs} runs each)")
    hdr = f"{'n':>4}" + "".join(f"{_label(a, ls):>17}" for a in ALGOS for ls in (False, True))
    lines.append(hdr)
    for n in sizes:
        cells = []
        for a in ALGOS:
            for ls in (False, True):
                cells.append(np.mean([r["gap_pct"] for r in rows if r["n"] == n and r["algo"] == a and r["local_search"] == ls]))
        lines.append(f"{n:>4}" + "".join(f"{_z(c):>17.3f}" for c in cells))
    lines.append("")
    lines.append(f"Headline: origin + {head_n} uniform targets, {len(refs)} instances (mean LKH length {np.mean(refs):.3f} m)")
    lines.append(f"{'algorithm':<18}{'n':>6}{'mean gap %':>12}{'worst gap %':>13}{'mean time s':>13}{'max time s':>12}")
    for h in head_rows:
        lab = _label(h["algo"], h["local_search"])
        lines.append(f"{lab:<18}{h['n']:>6}{_z(h['mean_gap_pct']):>12.3f}{_z(h['worst_gap_pct']):>13.3f}"
                     f"{h['mean_time_s']:>13.3f}{h['max_time_s']:>12.3f}")
    return "\n".join(lines)
