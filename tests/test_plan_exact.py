"""Held-Karp: the optimum of the paper's pool sets (section 4.3, in W) and of small random sets."""

import itertools

import numpy as np
import pytest

from sur.errors import UsageError
from sur.plan.exact import held_karp
from sur.plan.problem import POOL_6, POOL_12, Problem, paper_cm_to_w, random_targets


def test_paper_point_converts_to_world_frame_metres_with_depth_positive():
    assert paper_cm_to_w((250, 150, -30)) == (2.5, 1.5, 0.3)


def test_six_target_pool_set_optimum_is_8_9179_m():
    tour, length = held_karp(Problem.from_targets(POOL_6))
    assert length == pytest.approx(8.9179, abs=5e-5)
    # the paper's swum order Start-E-F-C-D-B-A-End is this optimum (or its reverse)
    assert list(tour) in ([0, 5, 6, 3, 4, 2, 1], [0, 1, 2, 4, 3, 6, 5])


def test_ten_listed_points_of_the_twelve_target_experiment_optimum_is_9_5297_m():
    problem = Problem.from_targets(POOL_12)
    tour, length = held_karp(problem)
    assert length == pytest.approx(9.5297, abs=5e-5)
    assert sorted(tour) == list(range(11)) and tour[0] == 0
    assert problem.length(tour) == pytest.approx(length, abs=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_held_karp_equals_brute_force_on_seven_random_targets(seed):
    problem = Problem.from_targets(random_targets(7, np.random.default_rng(seed)))
    brute = min(problem.length((0,) + p) for p in itertools.permutations(range(1, 8)))
    tour, length = held_karp(problem)
    assert length == pytest.approx(brute, rel=1e-12)
    assert problem.length(tour) == pytest.approx(brute, rel=1e-12)


def test_held_karp_honours_a_start_other_than_the_origin():
    targets = [(1.0, 0.0, 0.0), (2.0, 0.0, 0.0), (3.0, 0.0, 0.0)]
    _, length = held_karp(Problem.from_targets(targets, start=(1.0, 1.0, 0.0)))
    # down to (1,0,0), along to (3,0,0), back diagonally: 1 + 2 + sqrt(5)
    assert length == pytest.approx(3 + np.sqrt(5), rel=1e-12)


def test_held_karp_refuses_more_than_twelve_targets():
    with pytest.raises(UsageError, match="at most 12"):
        held_karp(Problem.from_targets(random_targets(13, np.random.default_rng(0))))
