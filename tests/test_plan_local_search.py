"""2-opt + Or-opt in C: a valid tour, never longer, and a true local optimum of both moves."""

import numpy as np
import pytest

from sur.plan.local_search import improve
from sur.plan.problem import Problem, random_targets


def _best_2opt_delta(problem, tour):
    d, n, t = problem.d, len(tour), list(tour)
    best = 0.0
    for i in range(n - 1):
        for j in range(i + 2, n if i > 0 else n - 1):
            a, b, c, e = t[i], t[i + 1], t[j], t[(j + 1) % n]
            best = min(best, d[a, c] + d[b, e] - d[a, b] - d[c, e])
    return best


def _best_oropt_delta(problem, tour):
    d, n, t = problem.d, len(tour), list(tour)
    best = 0.0
    for L in (1, 2, 3):
        for i in range(n):
            seg = [t[(i + k) % n] for k in range(L)]
            p, nx = t[(i - 1) % n], t[(i + L) % n]
            rest = [t[(i + L + k) % n] for k in range(n - L)]  # nx ... p
            removed = d[p, seg[0]] + d[seg[-1], nx] - d[p, nx]
            for k in range(len(rest) - 1):
                l, r = rest[k], rest[k + 1]
                for s in (seg, seg[::-1]):
                    # the neighbourhood searched: a new edge at one end of the segment is
                    # shorter than what removing the segment saves (the gain criterion)
                    if min(d[l, s[0]], d[s[-1], r]) < removed:
                        best = min(best, d[l, s[0]] + d[s[-1], r] - d[l, r] - removed)
    return best


@pytest.mark.parametrize("seed", range(3))
def test_full_neighbour_lists_leave_no_improving_2opt_or_oropt_move(seed):
    rng = np.random.default_rng(seed)
    problem = Problem.from_targets(random_targets(30, rng))
    start = np.concatenate([[0], rng.permutation(np.arange(1, 31))])
    tour, length = improve(problem, start, k=30)
    assert sorted(tour) == list(range(31)) and tour[0] == 0
    assert length == pytest.approx(problem.length(tour), rel=1e-12)
    assert length < 0.5 * problem.length(start)  # a random tour is several times too long
    assert _best_2opt_delta(problem, tour) > -1e-9
    assert _best_oropt_delta(problem, tour) > -1e-9


def test_neighbour_list_search_is_within_a_few_percent_on_200_targets():
    rng = np.random.default_rng(5)
    problem = Problem.from_targets(random_targets(200, rng))
    start = np.concatenate([[0], rng.permutation(np.arange(1, 201))])
    tour, length = improve(problem, start)
    full, full_len = improve(problem, start, k=200)
    assert sorted(tour) == list(range(201))
    assert length <= 1.05 * full_len


def test_or_opt_alone_moves_a_stray_node_back_into_line():
    # nodes along a line, one visited out of place: 0 1 3 2 4 ... -> one Or-opt move fixes it
    pts = np.array([[float(i), 0.0, 0.0] for i in range(8)] + [[float(i), 1.0, 0.0] for i in range(7, -1, -1)])
    problem = Problem(pts)
    ideal = np.arange(16)
    tour = ideal.copy()
    tour[[2, 3]] = tour[[3, 2]]
    out, length = improve(problem, tour, two_opt=False, or_opt=True)
    assert length == pytest.approx(problem.length(ideal))
