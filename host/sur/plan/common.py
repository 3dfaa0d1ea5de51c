"""What every planner shares: the result type, fitness, the ants' construction step."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._native import load
from .problem import Problem, canonical


@dataclass
class Result:
    """A planner's answer: the closed tour (starting at node 0), its length in metres, and
    the best-so-far length after each iteration (the convergence curve)."""

    tour: np.ndarray
    length: float
    history: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tours_evaluated: int = 0


def fitness(lengths):
    """Eq. 16: fitness = 1 / distance (shorter tours are fitter)."""
    return 1.0 / np.asarray(lengths, dtype=float)


def keys_to_tours(keys: np.ndarray) -> np.ndarray:
    """Random-key decoding: the targets (nodes 1..n) in increasing order of their key,
    after node 0. keys is (P, n); returns (P, n + 1) tours."""
    order = np.argsort(keys, axis=1, kind="stable") + 1
    return np.hstack([np.zeros((keys.shape[0], 1), dtype=order.dtype), order])


def perms_to_tours(perms: np.ndarray) -> np.ndarray:
    """(P, n) permutations of 1..n to (P, n + 1) tours starting at node 0."""
    return np.hstack([np.zeros((perms.shape[0], 1), dtype=perms.dtype), perms])


def construction_neighbours(problem: Problem) -> np.ndarray:
    """Candidate lists for the ants: every node (exact eq. 10) up to 200 nodes, the 25
    nearest beyond (the usual ACO candidate list; choices fall back to every unvisited
    node when all candidates are visited)."""
    n = problem.n_nodes
    return problem.neighbours(n - 1 if n <= 200 else 25)


def construct(problem: Problem, weights: np.ndarray, cand: np.ndarray, m: int,
              rng: np.random.Generator) -> np.ndarray:
    """m ant tours by eq. 10 on ``weights`` (tau^alpha eta^beta), each ant starting at a
    random node (the paper places the ants at random). Returns (m, N) int32 tours, each
    rotated to start at node 0."""
    ffi, lib = load()
    n = problem.n_nodes
    w = np.ascontiguousarray(weights, dtype=float)
    starts = np.ascontiguousarray(rng.integers(0, n, size=m), dtype=np.int32)
    u = np.ascontiguousarray(rng.random((m, n)))
    tours = np.empty((m, n), dtype=np.int32)
    rc = lib.tsp_construct(n, ffi.cast("double *", w.ctypes.data), ffi.cast("int *", cand.ctypes.data),
                           cand.shape[1], m, ffi.cast("int *", starts.ctypes.data),
                           ffi.cast("double *", u.ctypes.data), ffi.cast("int *", tours.ctypes.data))
    if rc != 0:
        raise MemoryError(f"tsp_construct failed ({rc})")
    # rotate each tour to begin at node 0
    zero_at = np.argmax(tours == 0, axis=1)
    idx = (zero_at[:, None] + np.arange(n)[None, :]) % n
    return np.take_along_axis(tours, idx, axis=1)


def nearest_neighbour_length(problem: Problem) -> float:
    """Length of the greedy nearest-neighbour tour from node 0 (scales initial pheromone)."""
    d = problem.d
    n = problem.n_nodes
    visited = np.zeros(n, dtype=bool)
    cur, total = 0, 0.0
    visited[0] = True
    for _ in range(n - 1):
        row = np.where(visited, np.inf, d[cur])
        nxt = int(np.argmin(row))
        total += d[cur, nxt]
        visited[nxt] = True
        cur = nxt
    return total + d[cur, 0]


def heuristic(problem: Problem) -> np.ndarray:
    """Eq. 11: eta = 1 / d (coincident points get the largest finite value)."""
    d = problem.d
    pos = d[d > 0]
    floor = pos.min() * 1e-3 if pos.size else 1.0
    eta = 1.0 / np.maximum(d, floor)
    np.fill_diagonal(eta, 0.0)
    return eta


def deposit(tau: np.ndarray, tour, amount: float) -> None:
    """Add ``amount`` of pheromone on every edge of the closed tour (both directions)."""
    t = np.asarray(tour, dtype=np.int64)
    nxt = np.roll(t, -1)
    n = tau.shape[0]
    flat = tau.reshape(-1)
    np.add.at(flat, t * n + nxt, amount)
    np.add.at(flat, nxt * n + t, amount)


def polish(problem: Problem, result: Result, local_search: bool) -> Result:
    """The result after 2-opt + Or-opt when asked (how the population baselines use it)."""
    if not local_search:
        return result
    from .local_search import improve
    tour, length = improve(problem, result.tour)
    if length < result.length:
        result.tour, result.length = tour, length
        if result.history.size:
            result.history = result.history.copy()
            result.history[-1] = min(result.history[-1], length)
    return result


def finish(problem: Problem, tour, history) -> Result:
    t = canonical(tour)
    return Result(tour=t, length=problem.length(t), history=np.asarray(history, dtype=float))
