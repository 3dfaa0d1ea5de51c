"""Tour planning: the closed 3D tour start -> every target -> start that the robot swims.

One interface for every algorithm::

    from sur.plan import Problem, plan
    result = plan(Problem.from_targets(targets), algo="improved-aco", seed=1)
    result.order     # 0-based target indices in visiting order
    result.length_m  # metres, closed at the start

The algorithms share the distance matrix and take a numpy Generator made from the seed,
so a seed fixes the tour. ``improved-aco`` is the paper's algorithm (improved_aco.py),
``aco`` the Ant System it compares against, ``pso`` (set-based PSO), ``ga``, ``gwo`` the
other baselines of its section 3.4 (``pso-rk``, random-key PSO, for the benchmark), ``exact`` Held-Karp (up to 12 targets). ``local_search`` adds 2-opt +
Or-opt (inside the colony for the ant algorithms, as a final polish for the others).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import UsageError
from .problem import Problem, canonical, read_targets, parse_targets, random_targets, POOL_6, POOL_12

ALGORITHMS = ("improved-aco", "aco", "pso", "ga", "gwo", "exact")
#: Also accepted by :func:`plan` (library and benchmark): the random-key PSO.
EXTRA_ALGORITHMS = ("pso-rk",)


@dataclass
class PlanResult:
    algo: str
    seed: int
    local_search: bool
    tour: np.ndarray        # node indices, starting at node 0 (the start)
    length_m: float
    elapsed_s: float
    history: np.ndarray     # best-so-far length by iteration (empty for exact)

    @property
    def order(self) -> list[int]:
        """0-based target indices (rows of the targets file) in visiting order."""
        return [int(i) - 1 for i in self.tour[1:]]


def solver(algo: str):
    """The function (problem, rng, local_search=..., progress=...) -> Result of an algorithm."""
    if algo == "improved-aco":
        from .improved_aco import improved_aco as f
    elif algo == "aco":
        from .aco import ant_system as f
    elif algo == "pso":
        from .spso import spso as f
    elif algo == "pso-rk":
        from .pso import pso as f
    elif algo == "ga":
        from .ga import ga as f
    elif algo == "gwo":
        from .gwo import gwo as f
    elif algo == "exact":
        from .exact import held_karp

        def f(problem, rng, local_search=False, progress=None):
            from .common import Result
            tour, length = held_karp(problem)
            return Result(tour=tour, length=length)
    else:
        raise UsageError(f"unknown algorithm {algo!r}; choose one of {', '.join(ALGORITHMS + EXTRA_ALGORITHMS)}")
    return f


def plan(problem: Problem, algo: str = "improved-aco", seed: int = 0, local_search: bool = True,
         progress=None, **kwargs) -> PlanResult:
    """Plan the closed tour with one algorithm; deterministic for a given seed."""
    f = solver(algo)
    t0 = time.perf_counter()
    if problem.n_targets <= 2:  # every order is optimal
        tour = np.arange(problem.n_nodes, dtype=np.int64)
        length, history = problem.length(tour), np.zeros(0)
    else:
        r = f(problem, np.random.default_rng(seed), local_search=local_search, progress=progress, **kwargs)
        tour, length, history = canonical(r.tour), float(r.length), r.history
    elapsed = time.perf_counter() - t0
    return PlanResult(algo=algo, seed=seed, local_search=local_search, tour=tour,
                      length_m=float(problem.length(tour)), elapsed_s=elapsed, history=np.asarray(history))


__all__ = ["ALGORITHMS", "EXTRA_ALGORITHMS", "PlanResult", "Problem", "plan", "solver", "read_targets", "parse_targets",
           "random_targets", "POOL_6", "POOL_12"]
