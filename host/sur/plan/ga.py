"""Genetic algorithm on permutations: tournament selection, order crossover (OX, Davis
1985), inversion mutation, elitism; fitness 1/distance. The textbook GA for the TSP
(e.g. Larranaga et al. 1999), vectorised over the population.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .common import Result, finish, fitness, perms_to_tours, polish
from .problem import Problem


@dataclass
class GAParams:
    population: int = 30
    generations: int = 2000
    tournament: int = 3
    crossover: float = 0.7
    mutation: float = 0.5
    elite: int = 2


def order_crossover(p1: np.ndarray, p2: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """OX of each row pair: the child keeps p1[a:b] in place and takes the other genes in
    p2's order, starting after b and wrapping round. p1, p2 are (P, n) permutations of
    the same n values; a < b per row."""
    P, n = p1.shape
    cols = np.arange(n)[None, :]
    inside = (cols >= a[:, None]) & (cols < b[:, None])
    # which values p1 keeps (by value, via the inverse permutation of p1)
    vmin = min(int(p1.min()), int(p2.min()))
    kept = np.zeros((P, n + vmin + 1), dtype=bool)
    rows = np.repeat(np.arange(P), n)
    kept[rows, (p1 - vmin).reshape(-1)] = inside.reshape(-1)
    # p2 rotated to start at b, without the kept values
    rot = (b[:, None] + cols) % n
    p2r = np.take_along_axis(p2, rot, axis=1)
    keep_mask = ~kept[np.arange(P)[:, None], p2r - vmin]
    rank = np.argsort(~keep_mask, axis=1, kind="stable")  # the kept-out genes first, in order
    fill_vals = np.take_along_axis(p2r, rank, axis=1)
    # positions outside [a, b), starting at b and wrapping round
    pos_rot = rot  # positions b, b+1, ... (mod n)
    pos_out = np.take_along_axis(pos_rot, np.argsort(np.take_along_axis(inside, pos_rot, axis=1), axis=1, kind="stable"), axis=1)
    child = p1.copy()
    m = n - (b - a)  # genes to fill per row
    fill_sel = cols < m[:, None]
    r_idx = np.broadcast_to(np.arange(P)[:, None], (P, n))
    child[r_idx[fill_sel], pos_out[fill_sel]] = fill_vals[fill_sel]
    return child


def invert(perms: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Each row with its slice [i, j) reversed."""
    n = perms.shape[1]
    cols = np.arange(n)[None, :]
    inside = (cols >= i[:, None]) & (cols < j[:, None])
    src = np.where(inside, i[:, None] + j[:, None] - 1 - cols, cols)
    return np.take_along_axis(perms, src, axis=1)


def _cuts(rng, P, n):
    a = rng.integers(0, n, size=P)
    b = rng.integers(0, n, size=P)
    lo, hi = np.minimum(a, b), np.maximum(a, b) + 1
    return lo, hi


def ga(problem: Problem, rng: np.random.Generator, local_search: bool = False,
       params: GAParams | None = None, progress=None) -> Result:
    p = params or GAParams()
    n = problem.n_targets
    P = p.population
    pop = np.argsort(rng.random((P, n)), axis=1) + 1
    fit = fitness(problem.lengths(perms_to_tours(pop)))
    history = []
    for it in range(p.generations):
        elite_idx = np.argsort(-fit, kind="stable")[:p.elite]
        # tournament selection of 2 (P - elite) parents
        nsel = 2 * (P - p.elite)
        contenders = rng.integers(0, P, size=(nsel, p.tournament))
        winners = contenders[np.arange(nsel), np.argmax(fit[contenders], axis=1)]
        p1, p2 = pop[winners[0::2]], pop[winners[1::2]]
        a, b = _cuts(rng, P - p.elite, n)
        cross = rng.random(P - p.elite) < p.crossover
        kids = np.where(cross[:, None], order_crossover(p1, p2, a, b), p1)
        i, j = _cuts(rng, P - p.elite, n)
        mut = rng.random(P - p.elite) < p.mutation
        kids = np.where(mut[:, None], invert(kids, i, j), kids)
        pop = np.vstack([pop[elite_idx], kids])
        fit = fitness(problem.lengths(perms_to_tours(pop)))
        history.append(1.0 / fit.max())
        if progress:
            progress(it + 1, p.generations)
    best = int(np.argmax(fit))
    r = finish(problem, perms_to_tours(pop[best:best + 1])[0], history)
    r.tours_evaluated = P * (p.generations + 1)
    return polish(problem, r, local_search)
