"""Held-Karp dynamic programme: the exact shortest closed tour for up to 12 targets.

``best[S, j]`` is the shortest path from the start (node 0) through every target of the
set ``S`` ending at target ``j`` in ``S``; the tour closes with ``d[j, 0]``. O(2^n n^2)
time, O(2^n n) memory: 12 targets take about 0.1 s.
"""

from __future__ import annotations

import numpy as np

from ..errors import UsageError
from .problem import Problem

MAX_TARGETS = 12


def held_karp(problem: Problem) -> tuple[np.ndarray, float]:
    """(tour starting at node 0, length) of the optimal closed tour."""
    n = problem.n_targets
    if n > MAX_TARGETS:
        raise UsageError(f"the exact solver takes at most {MAX_TARGETS} targets, got {n}")
    if n == 0:
        return np.zeros(1, dtype=np.int64), 0.0
    d = problem.d
    dt = d[1:, 1:]  # target-to-target
    full = 1 << n
    best = np.full((full, n), np.inf)
    parent = np.full((full, n), -1, dtype=np.int64)
    for j in range(n):
        best[1 << j, j] = d[0, j + 1]
    bits = np.array([[(s >> j) & 1 for j in range(n)] for s in range(full)], dtype=bool)
    for s in range(1, full):
        row = best[s]
        if not np.isfinite(row).any():
            continue
        # extend the paths ending at each j in s by one target k not in s
        via = row[:, None] + dt  # via[j, k]
        k_best = np.argmin(via, axis=0)
        cost = via[k_best, np.arange(n)]
        for k in np.flatnonzero(~bits[s]):
            t = s | (1 << k)
            if cost[k] < best[t, k]:
                best[t, k] = cost[k]
                parent[t, k] = k_best[k]
    last = best[full - 1] + d[1:, 0]
    j = int(np.argmin(last))
    length = float(last[j])
    order = []
    s = full - 1
    while j >= 0:
        order.append(j + 1)
        pj = int(parent[s, j])
        s &= ~(1 << j)
        j = pj
    tour = np.array([0] + order[::-1], dtype=np.int64)
    return tour, float(problem.length(tour)) if np.isfinite(length) else length
