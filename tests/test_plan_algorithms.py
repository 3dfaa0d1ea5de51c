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


@pytest.mark.parametrize("algo", ALGORITHMS)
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


@pytest.mark.parametrize("algo", [a for a in ALGORITHMS if a != "exact"])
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
    for algo in ("pso", "ga", "gwo"):
        without = plan(problem, algo=algo, seed=3, local_search=False).length_m
        with_ls = plan(problem, algo=algo, seed=3, local_search=True).length_m
        assert with_ls <= without
        if algo != "ga":  # random-key swarms end far from a 2-opt optimum; the GA may end on one
            assert with_ls < 0.8 * without


def test_one_and_two_targets_and_a_start_away_from_the_origin():
    one = plan(Problem.from_targets([(1.0, 2.0, 0.2)], start=(1.0, 0.0, 0.2)), algo="improved-aco")
    assert one.order == [0] and one.length_m == pytest.approx(4.0)
    two = plan(Problem.from_targets([(1.0, 0, 0), (1.0, 1.0, 0)]), algo="ga")
    assert two.length_m == pytest.approx(2 + np.sqrt(2))


def test_unknown_algorithm_is_a_usage_error():
    with pytest.raises(UsageError, match="unknown algorithm 'sa'"):
        plan(_random(5, 0), algo="sa")
