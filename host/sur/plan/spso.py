"""Set-based particle swarm optimisation for tours (S-PSO; Chen, Zhang et al., "A novel
set-based particle swarm optimization method for discrete optimization problems",
IEEE Trans. Evol. Comput. 14(2), 2010), the PSO that the literature builds for the TSP
when it wants the swarm itself to find good tours.

A position is the arc set of a tour; a velocity is a set of arcs with possibilities in
[0, 1], one row per node (dimension). The update is eq. 17 with set operators:
V = w V + c1 r1 (P - X) + c2 r2 (G - X), where (P - X) are the arcs of the particle's best
tour missing from its tour, each row j scaled by c r_j (capped at 1), "+" keeps the larger
possibility and w V scales possibilities. The new position is built node by node from the
velocity arcs above a random cut, then the old tour's arcs, then the nearest node
(``tsp_spso_construct``). c1 = c2 = 2 as in Chen et al.; the inertia falls from 0.99 to
0.8 (their 0.9 -> 0.4 gave 8.3 % above the optimum on six 100-target tuning instances,
this 5.3 %), 20 particles x 200 iterations.

This is the ``pso`` of ``sur plan``. The random-key PSO of pso.py (``pso-rk``, library and
benchmark only) is the continuous eq. 17 that the improved ACO uses for its pheromone
training; as a tour builder it stays 2-3x the optimum.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._native import load
from .common import Result, finish, polish
from .problem import Problem, canonical


@dataclass
class SPSOParams:
    particles: int = 20
    iterations: int = 200
    w_start: float = 0.99
    w_end: float = 0.8
    c1: float = 2.0
    c2: float = 2.0


def _adjacency(tours: np.ndarray, n: int) -> np.ndarray:
    """(P, n, n) bool: the arcs of each closed tour, both directions."""
    tours = np.atleast_2d(tours)
    P = tours.shape[0]
    a = np.zeros((P, n, n), dtype=bool)
    nxt = np.roll(tours, -1, axis=1)
    rows = np.repeat(np.arange(P), n)
    a[rows, tours.reshape(-1), nxt.reshape(-1)] = True
    a[rows, nxt.reshape(-1), tours.reshape(-1)] = True
    return a


def spso(problem: Problem, rng: np.random.Generator, local_search: bool = False,
         params: SPSOParams | None = None, progress=None) -> Result:
    p = params or SPSOParams()
    ffi, lib = load()
    n = problem.n_nodes
    P = p.particles
    cand = problem.neighbours(10)
    dp = ffi.cast("double *", problem.d.ctypes.data)
    cp = ffi.cast("int *", cand.ctypes.data)
    k = cand.shape[1]
    t_out = np.empty(n, dtype=np.int32)
    xnext = np.empty(n, dtype=np.int32)
    xprev = np.empty(n, dtype=np.int32)

    def build(v, x_tour, start, cut):
        xt = x_tour.astype(np.int32)
        xnext[xt] = np.roll(xt, -1)
        xprev[xt] = np.roll(xt, 1)
        rc = lib.tsp_spso_construct(n, dp, cp, k, ffi.cast("double *", v.ctypes.data),
                                    ffi.cast("int *", xnext.ctypes.data), ffi.cast("int *", xprev.ctypes.data),
                                    int(start), ffi.cast("double *", cut.ctypes.data),
                                    ffi.cast("int *", t_out.ctypes.data))
        if rc != 0:
            raise MemoryError(f"tsp_spso_construct failed ({rc})")
        return canonical(t_out)

    x = np.array([np.concatenate([[0], rng.permutation(np.arange(1, n))]) for _ in range(P)])
    xl = problem.lengths(x)
    v = rng.random((P, n, n)) * _adjacency(x, n)  # random possibilities on the initial arcs
    pb, pbl = x.copy(), xl.copy()
    g = int(np.argmin(pbl))
    history = []
    for it in range(p.iterations):
        w = p.w_start + (p.w_end - p.w_start) * it / max(1, p.iterations - 1)
        xa = _adjacency(x, n)
        r1 = np.minimum(1.0, p.c1 * rng.random((P, n, 1)))
        r2 = np.minimum(1.0, p.c2 * rng.random((P, n, 1)))
        v *= w
        np.maximum(v, r1 * (_adjacency(pb, n) & ~xa), out=v)
        np.maximum(v, r2 * (_adjacency(pb[g], n) & ~xa), out=v)
        starts = rng.integers(0, n, size=P)
        cuts = rng.random((P, n))
        for i in range(P):
            x[i] = build(v[i], x[i], starts[i], cuts[i])
        xl = problem.lengths(x)
        better = xl < pbl
        pb[better], pbl[better] = x[better], xl[better]
        g = int(np.argmin(pbl))
        history.append(float(pbl[g]))
        if progress:
            progress(it + 1, p.iterations)
    r = finish(problem, pb[g], history)
    r.tours_evaluated = P * (p.iterations + 1)
    return polish(problem, r, local_search)
