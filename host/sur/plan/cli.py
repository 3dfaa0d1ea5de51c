"""``sur plan`` and ``sur bench planners``: argparse factories and their handlers.

``register(subparsers)`` adds both commands to the ``sur`` parser; each handler takes the
parsed arguments, returns the exit code and raises :class:`sur.errors.SurError` for every
expected failure (``sur.cli.main`` prints it as ``sur: message``). Nothing is written
when any step fails: the plan, the mission and the plot are all made before the first
file is written, and the files are staged beside their targets and renamed together.
"""

from __future__ import annotations

import io
import json
import os
import sys

import numpy as np
from ..errors import SurError, UsageError
from . import ALGORITHMS, plan
from .problem import Problem, parse_point, read_targets

from ..fileio import write_all_or_nothing
from ..limits import MISSION_CAPACITY, WORK_VOLUME_M, outside_work_volume


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plan", help="plan the closed tour start -> targets -> start",
        description="Plan the closed tour from the start through every target of TARGETS.csv "
                    "(header x_m,y_m,z_m; world frame W, z down, metres) and back.")
    p.add_argument("targets", metavar="TARGETS.csv")
    p.add_argument("--algo", default="improved-aco", metavar="ALGO",
                   help=f"one of {', '.join(ALGORITHMS)} (default improved-aco)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0); a seed fixes the tour")
    p.add_argument("--start", default="0,0,0", metavar="X,Y,Z", help="start and end point in W, metres (default 0,0,0)")
    p.add_argument("--no-local-search", dest="local_search", action="store_false",
                   help="no 2-opt/Or-opt (the paper's algorithm as published)")
    p.add_argument("-o", "--output", metavar="MISSION",
                   help="write the tour as a QGC WPL 110 mission (every target and the start must lie in "
                        "the robot's default work volume, x 0..3, y 0..2, z 0..0.6 m)")
    p.add_argument("--force", action="store_true",
                   help="with -o: write the mission even with points outside the default work volume "
                        "(a warning for each; for a robot whose WV_* parameters allow them)")
    p.add_argument("--plot", metavar="TOUR.png", help="draw the tour in 3D")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=cmd_plan)

    b = subparsers.add_parser("bench", help="benchmarks")
    bsub = b.add_subparsers(dest="bench_cmd", required=True)
    bp = bsub.add_parser("planners", help="every planner against the LKH optimum (paper Tables 1-2, Figs 13-15)",
                         description="Tour length and planning time of every planner, with and without local "
                                     "search, beside the LKH optimum; CSV and PNG into DIR.")
    bp.add_argument("--out", required=True, metavar="DIR")
    bp.add_argument("--quick", action="store_true", help="a small smoke run (seconds)")
    bp.set_defaults(func=cmd_bench_planners)


def _plot_png(problem: Problem, result, title: str) -> bytes:
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    pts = problem.points[list(result.tour) + [0]]
    fig = Figure(figsize=(7, 5))
    ax = fig.add_subplot(projection="3d")
    ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-o", ms=3, lw=1, color="tab:blue", label="tour")
    s = problem.points[0]
    ax.scatter([s[0]], [s[1]], [s[2]], marker="*", s=150, color="tab:red", label="start / end", zorder=5)
    for k, node in enumerate(result.tour[1:], start=1):
        x, y, z = problem.points[node]
        if problem.n_targets <= 30:
            ax.text(x, y, z, str(k), fontsize=7)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("depth z (m)")
    span = np.ptp(problem.points, axis=0)
    top = max(float(span.max()), 1e-9)
    # true proportions, except that a thin depth range is drawn at least 0.3 of the widest
    ax.set_box_aspect([max(float(v), 0.3 * top) for v in span])
    from matplotlib.ticker import MaxNLocator
    ax.zaxis.set_major_locator(MaxNLocator(4))
    ax.invert_zaxis()
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    return buf.getvalue()


def _check_writable(path: str, what: str) -> None:
    d = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(d):
        raise UsageError(f"{what} {path}: folder {d} does not exist")


def _check_volume(targets, start, name: str, force: bool) -> None:
    """Refuse (UsageError) points of the mission outside the firmware's default work volume;
    with ``force``, warn on stderr for each instead."""
    bad = [(f"{name} row {i} (0-based)", why) for i, t in enumerate(targets) for why in outside_work_volume(t)]
    bad += [("--start", why) for why in outside_work_volume(start)]
    if not bad:
        return
    vol = ", ".join(f"{a} {lo:g}..{hi:g}" for a, (lo, hi) in WORK_VOLUME_M.items())
    if force:
        for where, why in bad:
            print(f"sur: warning: {where}: {why}; written anyway (--force)", file=sys.stderr)
        return
    lines = "; ".join(f"{where}: {why}" for where, why in bad[:5])
    more = f" (and {len(bad) - 5} more)" if len(bad) > 5 else ""
    raise UsageError(f"{len(bad)} point(s) outside the robot's default work volume ({vol} m; z down, "
                     f"0 at the surface), which it would reject: {lines}{more}; "
                     f"--force writes the mission anyway")


def cmd_plan(args) -> int:
    from .. import wpl

    if args.algo not in ALGORITHMS:
        raise UsageError(f"unknown algorithm {args.algo!r}; choose one of {', '.join(ALGORITHMS)}")
    if args.seed < 0:
        raise UsageError(f"--seed must be a non-negative integer, got {args.seed}")
    start = parse_point(args.start)
    for path, what in ((args.output, "-o"), (args.plot, "--plot")):
        if path:
            _check_writable(path, what)
    targets = read_targets(args.targets)
    n = len(targets)
    if args.output and n + 1 > MISSION_CAPACITY:
        raise UsageError(f"{args.targets}: {n} targets do not fit a mission of {MISSION_CAPACITY} items "
                         f"(the targets and the return to the start: at most {MISSION_CAPACITY - 1} targets); "
                         f"plan without -o to see the tour")
    if args.output:
        _check_volume(targets, start, args.targets, args.force)
    if args.algo == "exact":
        from .exact import MAX_TARGETS
        if n > MAX_TARGETS:
            raise UsageError(f"--algo exact takes at most {MAX_TARGETS} targets, {args.targets} has {n}")
    problem = Problem.from_targets(targets, start)
    result = plan(problem, algo=args.algo, seed=args.seed, local_search=args.local_search)

    png = None
    if args.plot:
        png = _plot_png(problem, result, f"{args.algo}{'' if args.local_search else ' (no local search)'}, "
                                         f"seed {args.seed}: {result.length_m:.4f} m, {n} targets")
    files = []
    if args.output:
        pts = [tuple(problem.points[i]) for i in result.tour[1:]] + [tuple(problem.points[0])]
        files.append((args.output, wpl.dumps(wpl.waypoints(pts)).encode("utf-8")))
    if png is not None:
        files.append((args.plot, png))
    try:
        write_all_or_nothing(files)
    except OSError as e:
        raise SurError(f"cannot write {e.filename or ''}: {e.strerror or e}") from None

    if args.json:
        out = {"algo": result.algo, "seed": result.seed, "local_search": result.local_search,
               "length_m": round(result.length_m, 6), "order": result.order,
               "elapsed_s": round(result.elapsed_s, 6), "n_targets": n, "start": list(start)}
        if args.output:
            out["mission"] = args.output
        print(json.dumps(out))
    else:
        names = " -> ".join(str(i) for i in result.order)
        print(f"{args.algo}: {n} targets, {result.length_m:.4f} m in {result.elapsed_s:.3f} s")
        print(f"order (0-based rows of {args.targets}): start -> {names} -> start")
        if args.output:
            print(f"mission: {args.output} ({n + 1} items)")
    return 0


def cmd_bench_planners(args) -> int:
    from . import bench

    def progress(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    try:
        os.makedirs(args.out, exist_ok=True)
    except OSError as e:
        raise SurError(f"cannot create {args.out}: {e.strerror or e}") from None
    summary = bench.run(args.out, quick=args.quick, progress=progress)
    print(summary)
    return 0
