"""2-opt and Or-opt on neighbour lists (the project's improvement beyond the paper).

The moves run in C (``_tsp.c``): first improvement, a queue of nodes whose surroundings
changed (so a call on an almost optimal tour costs little), and a final pass over every
node, repeated until a pass finds nothing. The neighbourhoods, with neighbour lists of
the ``k`` nearest nodes:

- 2-opt: remove two edges, reconnect the other way. A move is looked for from each of
  its four end nodes with the gain criterion (the new edge at that node is shorter than
  the removed one), so with ``k = N - 1`` the result is a true 2-opt local optimum.
- Or-opt: move a segment of 1..3 nodes between two adjacent nodes elsewhere, either way
  round, when the new edge at one end of the segment (to a listed neighbour) is shorter
  than what removing the segment saves. (Insertions into a long edge that passes close
  to a segment far from both its ends are outside this neighbourhood.)
"""

from __future__ import annotations

import numpy as np

from ._native import load
from .problem import Problem, canonical

#: Neighbour-list size of the local search.
LS_NEIGHBOURS = 12


def improve(problem: Problem, tour, k: int = LS_NEIGHBOURS, two_opt: bool = True,
            or_opt: bool = True) -> tuple[np.ndarray, float]:
    """The tour improved to a 2-opt + Or-opt local optimum, rotated to start at node 0,
    and its length."""
    ffi, lib = load()
    t = np.ascontiguousarray(tour, dtype=np.int32).copy()
    n = len(t)
    cand = problem.neighbours(k)
    length = lib.tsp_local_search(n, ffi.cast("double *", problem.d.ctypes.data),
                                  ffi.cast("int *", cand.ctypes.data), cand.shape[1],
                                  int(two_opt), int(or_opt), ffi.cast("int *", t.ctypes.data))
    if length < 0:
        raise MemoryError("local search: out of memory")
    return canonical(t), float(length)


def improve_many(problem: Problem, tours: np.ndarray, k: int = LS_NEIGHBOURS) -> tuple[np.ndarray, np.ndarray]:
    """Each row improved (in place on a copy); rows keep their rotation. Returns tours, lengths."""
    ffi, lib = load()
    out = np.ascontiguousarray(tours, dtype=np.int32).copy()
    m, n = out.shape
    cand = problem.neighbours(k)
    dp = ffi.cast("double *", problem.d.ctypes.data)
    cp = ffi.cast("int *", cand.ctypes.data)
    lengths = np.empty(m)
    base = out.ctypes.data
    for a in range(m):
        lengths[a] = lib.tsp_local_search(n, dp, cp, cand.shape[1], 1, 1,
                                          ffi.cast("int *", base + a * n * 4))
    if (lengths < 0).any():
        raise MemoryError("local search: out of memory")
    return out, lengths
