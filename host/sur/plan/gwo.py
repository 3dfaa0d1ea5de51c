"""Grey wolf optimiser (Mirjalili et al. 2014) on random keys, the usual permutation form.

Wolves are vectors of n real keys decoded as in pso.py. Each iteration the three fittest
wolves so far (alpha, beta, delta; fitness 1/distance) lead: for each leader L,
A = 2 a r1 - a, C = 2 r2, X_L' = X_L - A |C X_L - X|, and each wolf moves to the mean of
the three X_L'; a falls linearly from 2 to 0. The leaders are kept across iterations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .common import Result, finish, fitness, keys_to_tours, polish
from .problem import Problem


@dataclass
class GWOParams:
    wolves: int = 100
    iterations: int = 200


def gwo(problem: Problem, rng: np.random.Generator, local_search: bool = False,
        params: GWOParams | None = None, progress=None) -> Result:
    p = params or GWOParams()
    n = problem.n_targets
    W = p.wolves
    x = rng.random((W, n))
    fit = fitness(problem.lengths(keys_to_tours(x)))
    order = np.argsort(-fit, kind="stable")[:3]
    leaders, lfit = x[order].copy(), fit[order].copy()
    history = []
    for it in range(p.iterations):
        a = 2.0 - 2.0 * it / p.iterations
        new = np.zeros_like(x)
        for L in leaders:
            A = 2.0 * a * rng.random((W, n)) - a
            C = 2.0 * rng.random((W, n))
            new += L - A * np.abs(C * L - x)
        x = new / 3.0
        fit = fitness(problem.lengths(keys_to_tours(x)))
        pool = np.vstack([leaders, x])
        pfit = np.concatenate([lfit, fit])
        order = np.argsort(-pfit, kind="stable")[:3]
        leaders, lfit = pool[order].copy(), pfit[order].copy()
        history.append(1.0 / lfit[0])
        if progress:
            progress(it + 1, p.iterations)
    r = finish(problem, keys_to_tours(leaders[:1])[0], history)
    r.tours_evaluated = W * (p.iterations + 1)
    return polish(problem, r, local_search)
