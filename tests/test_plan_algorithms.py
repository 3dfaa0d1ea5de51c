"""Every planner: a closed permutation, the same tour for the same seed, and improved ACO
with local search within 0.5 % of the optimum."""

import numpy as np
import pytest

from sur.errors import UsageError
from sur.plan import ALGORITHMS, plan
from sur.plan.exact import held_karp
from sur.plan.problem import POOL_6, POOL_12, Problem, random_targets


def _random(n, seed):
    return Problem.from_targets(random_targets(n, np.random.default_rng(seed)))


@pytest.mark.parametrize("algo", ALGORITHMS + ("pso-rk",))
@pytest.mark.parametrize("local_search", [False, True])
def test_every_algorithm_returns_a_permutation_closed_at_the_start(algo, local_search):
    problem = _random(12, 3)
    r = plan(problem, algo=algo, seed=1, local_search=local_search)
    assert r.tour[0] == 0 and sorted(r.tour) == list(range(13))
    assert sorted(r.order) == list(range(12))
    # the length counts the closing leg back to the start
    closed = sum(problem.d[a, b] for a, b in zip(r.tour, list(r.tour[1:]) + [0]))
    assert r.length_m == pytest.approx(closed, rel=1e-12)
    assert r.length_m >= held_karp(problem)[1] - 1e-9


@pytest.mark.parametrize("algo", [a for a in ALGORITHMS if a != "exact"] + ["pso-rk"])
def test_the_same_seed_gives_the_same_tour_and_another_seed_may_not(algo):
    problem = _random(40, 4)
    a = plan(problem, algo=algo, seed=7, local_search=False)
    b = plan(problem, algo=algo, seed=7, local_search=False)
    c = plan(problem, algo=algo, seed=8, local_search=False)
    assert list(a.tour) == list(b.tour) and a.length_m == b.length_m
    assert list(a.history) == list(b.history)
    assert list(a.tour) != list(c.tour)  # 40 targets: different seeds explore differently


@pytest.mark.parametrize("targets,optimum", [(POOL_6, 8.9179), (POOL_12, 9.5297)])
def test_improved_aco_with_local_search_finds_the_pool_optimum(targets, optimum):
    for seed in range(5):
        r = plan(Problem.from_targets(targets), algo="improved-aco", seed=seed)
        assert r.length_m <= optimum * 1.005
        assert r.length_m == pytest.approx(optimum, abs=5e-5)  # in fact it is the optimum


def test_improved_aco_with_local_search_is_within_half_a_percent_on_random_ten_target_sets():
    gaps = []
    for seed in range(20):
        problem = _random(10, 100 + seed)
        optimum = held_karp(problem)[1]
        gaps.append(plan(problem, algo="improved-aco", seed=seed).length_m / optimum - 1)
    assert max(gaps) <= 0.005


def test_paper_faithful_improved_aco_without_local_search_beats_the_ant_system_on_100_targets():
    lens = {a: [] for a in ("improved-aco", "aco")}
    for seed in range(4):
        problem = _random(100, 200 + seed)
        for a in lens:
            lens[a].append(plan(problem, algo=a, seed=seed, local_search=False).length_m)
    assert np.mean(lens["improved-aco"]) < np.mean(lens["aco"])


def test_local_search_polishes_the_baselines_final_tour_on_50_targets():
    problem = _random(50, 9)
    for algo in ("pso", "pso-rk", "ga", "gwo"):
        without = plan(problem, algo=algo, seed=3, local_search=False).length_m
        with_ls = plan(problem, algo=algo, seed=3, local_search=True).length_m
        assert with_ls <= without
        if algo in ("pso-rk", "gwo"):  # random-key swarms end far from a 2-opt optimum
            assert with_ls < 0.8 * without


def test_one_and_two_targets_and_a_start_away_from_the_origin():
    one = plan(Problem.from_targets([(1.0, 2.0, 0.2)], start=(1.0, 0.0, 0.2)), algo="improved-aco")
    assert one.order == [0] and one.length_m == pytest.approx(4.0)
    two = plan(Problem.from_targets([(1.0, 0, 0), (1.0, 1.0, 0)]), algo="ga")
    assert two.length_m == pytest.approx(2 + np.sqrt(2))


def test_unknown_algorithm_is_a_usage_error():
    with pytest.raises(UsageError, match="unknown algorithm 'sa'"):
        plan(_random(5, 0), algo="sa")


def test_set_based_pso_builds_far_better_tours_than_random_keys_on_50_targets():
    problem = _random(50, 12)
    optimum = plan(problem, algo="improved-aco", seed=0).length_m  # within 0.5 %, see above
    s = plan(problem, algo="pso", seed=1, local_search=False).length_m
    rk = plan(problem, algo="pso-rk", seed=1, local_search=False).length_m
    assert s < 1.15 * optimum < rk


def test_set_based_pso_position_follows_velocity_then_old_tour_then_nearest():
    from sur.plan._native import load
    ffi, lib = load()
    problem = _random(8, 13)
    n = 9
    cand = problem.neighbours(8)

    def build(v, x, cut):
        x = np.asarray(x, dtype=np.int32)
        xnext, xprev = np.empty(n, np.int32), np.empty(n, np.int32)
        xnext[x], xprev[x] = np.roll(x, -1), np.roll(x, 1)
        v = np.ascontiguousarray(v, dtype=float)
        cut = np.ascontiguousarray(cut, dtype=float)
        out = np.empty(n, np.int32)
        assert lib.tsp_spso_construct(n, ffi.cast("double *", problem.d.ctypes.data),
                                      ffi.cast("int *", cand.ctypes.data), 8, ffi.cast("double *", v.ctypes.data),
                                      ffi.cast("int *", xnext.ctypes.data), ffi.cast("int *", xprev.ctypes.data),
                                      0, ffi.cast("double *", cut.ctypes.data), ffi.cast("int *", out.ctypes.data)) == 0
        return list(out)

    target = [0, 3, 1, 7, 5, 2, 8, 4, 6]
    v = np.zeros((n, n))
    for a, b in zip(target, target[1:] + target[:1]):
        v[a, b] = v[b, a] = 0.9
    old = [0, 8, 7, 6, 5, 4, 3, 2, 1]
    # velocity arcs above the cut win over the old tour's arcs
    assert build(v, old, np.full(n, 0.5)) in (target, [0] + target[:0:-1])
    # with every velocity arc below the cut the particle keeps its old tour
    assert build(v, old, np.full(n, 0.95)) in (old, [0] + old[:0:-1])
    # one sure velocity arc (possibility 1) is taken whatever the cut; the rest is a permutation
    one = np.zeros((n, n))
    one[0, 5] = 1.0
    got = build(one, old, np.full(n, 0.99))
    assert got[1] == 5 and sorted(got) == list(range(n))
