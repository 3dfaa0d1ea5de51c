"""Particle swarm optimisation on random keys (Bean 1994; Tasgetiren et al. 2004 for PSO).

Each particle is a vector of n real keys, one per target; its tour visits the targets in
increasing key order after the start. The update is eq. 17 in its standard form,
v = w v + c1 r1 (p - x) + c2 r2 (g - x), x = x + v, with r1, r2 uniform in [0, 1) drawn per
component, pbest/gbest chosen by fitness = 1/distance (eq. 16). The paper's "r1 and r2
are 0.1" cannot be the random factors of the standard update; we read them as the
weights of its two attraction terms only where the paper's own value is asked for
(``PSOParams.paper()``); the baseline uses Clerc & Kennedy's constriction values
(w = 0.7298, c1 = c2 = 1.49618), which work better on this problem.

The same routine trains the improved ACO's initial pheromone (eq. 17 there). As a tour
builder it is ``pso-rk`` (library and benchmark); ``sur plan --algo pso`` is the
set-based PSO of spso.py, which builds far better tours.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .common import Result, finish, fitness, keys_to_tours, polish
from .problem import Problem


@dataclass
class PSOParams:
    particles: int = 40
    iterations: int = 500
    w: float = 0.7298
    c1: float = 1.49618
    c2: float = 1.49618
    v_max: float = 0.5


def swarm(problem: Problem, rng: np.random.Generator, p: PSOParams, progress=None):
    """Run the swarm; returns (gbest tour, gbest length, history of gbest length)."""
    n = problem.n_targets
    P = p.particles
    x = rng.random((P, n))
    v = (rng.random((P, n)) - 0.5) * 0.2
    fit = fitness(problem.lengths(keys_to_tours(x)))
    pbest, pfit = x.copy(), fit.copy()
    g = int(np.argmax(pfit))
    history = []
    for it in range(p.iterations):
        r1 = rng.random((P, n))
        r2 = rng.random((P, n))
        v = p.w * v + p.c1 * r1 * (pbest - x) + p.c2 * r2 * (pbest[g] - x)
        np.clip(v, -p.v_max, p.v_max, out=v)
        x = x + v
        fit = fitness(problem.lengths(keys_to_tours(x)))
        better = fit > pfit
        pbest[better] = x[better]
        pfit[better] = fit[better]
        g = int(np.argmax(pfit))
        history.append(1.0 / pfit[g])
        if progress:
            progress(it + 1, p.iterations)
    tour = keys_to_tours(pbest[g:g + 1])[0]
    return tour, 1.0 / pfit[g], history


def pso(problem: Problem, rng: np.random.Generator, local_search: bool = False,
        params: PSOParams | None = None, progress=None) -> Result:
    p = params or PSOParams()
    tour, _, history = swarm(problem, rng, p, progress)
    r = finish(problem, tour, history)
    r.tours_evaluated = p.particles * (p.iterations + 1)
    return polish(problem, r, local_search)
