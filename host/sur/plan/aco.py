"""The traditional Ant System (eqs. 10-12) that the paper compares against.

Dorigo's Ant System: each of ``m`` ants builds a tour by eq. 10 with fixed alpha and beta
and eta = 1/d (eq. 11); then every pheromone evaporates by a fixed rho and every ant
deposits Q / L_k on the edges of its tour (eq. 12). Initial pheromone m / C_nn (C_nn the
nearest-neighbour tour), the setting of Dorigo & Stuetzle, "Ant Colony Optimization"
(2004), section 3.3.1. Parameters: alpha 1, beta 5, rho 0.5 from that book's ranges
(beta 2..5, rho 0.5); the tour budget is the improved ACO's (20 ants x 100 iterations).
With local search every ant's tour is improved by 2-opt + Or-opt before the update.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .common import Result, construct, construction_neighbours, deposit, finish, heuristic, nearest_neighbour_length
from .problem import Problem


@dataclass
class ASParams:
    ants: int = 20
    iterations: int = 100
    alpha: float = 1.0
    beta: float = 5.0
    rho: float = 0.5
    q: float = 1.0


def ant_system(problem: Problem, rng: np.random.Generator, local_search: bool = False,
               params: ASParams | None = None, progress=None) -> Result:
    p = params or ASParams()
    eta_b = heuristic(problem) ** p.beta
    cand = construction_neighbours(problem)
    tau = np.full(problem.d.shape, p.ants / nearest_neighbour_length(problem))
    best_tour, best_len = None, np.inf
    history = []
    if local_search:
        from .local_search import improve_many
    for it in range(p.iterations):
        tours = construct(problem, tau ** p.alpha * eta_b, cand, p.ants, rng)
        if local_search:
            tours, lengths = improve_many(problem, tours)
        else:
            lengths = problem.lengths(tours)
        k = int(np.argmin(lengths))
        if lengths[k] < best_len:
            best_len, best_tour = float(lengths[k]), tours[k].copy()
        tau *= 1.0 - p.rho
        for t, L in zip(tours, lengths):
            deposit(tau, t, p.q / L)
        history.append(best_len)
        if progress:
            progress(it + 1, p.iterations)
    r = finish(problem, best_tour, history)
    r.tours_evaluated = p.ants * p.iterations
    return r
