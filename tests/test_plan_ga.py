"""The GA's operators: order crossover and inversion keep permutations and do what they say."""

import numpy as np

from sur.plan.ga import invert, order_crossover


def test_order_crossover_keeps_the_slice_of_the_first_parent_and_the_order_of_the_second():
    p1 = np.array([[1, 2, 3, 4, 5, 6, 7, 8, 9]])
    p2 = np.array([[4, 5, 2, 1, 8, 7, 6, 9, 3]])
    child = order_crossover(p1, p2, np.array([3]), np.array([7]))
    # the textbook OX example: slice 4 5 6 7 kept; then 9 3 2 1 8 from p2, filled from after the slice
    assert child.tolist() == [[2, 1, 8, 4, 5, 6, 7, 9, 3]]


def test_order_crossover_children_are_permutations_for_random_cuts():
    rng = np.random.default_rng(3)
    P, n = 200, 17
    p1 = np.argsort(rng.random((P, n)), axis=1) + 1
    p2 = np.argsort(rng.random((P, n)), axis=1) + 1
    a = rng.integers(0, n, P)
    b = rng.integers(0, n, P)
    lo, hi = np.minimum(a, b), np.maximum(a, b) + 1
    kids = order_crossover(p1, p2, lo, hi)
    assert (np.sort(kids, axis=1) == np.arange(1, n + 1)).all()
    for k in range(P):
        assert (kids[k, lo[k]:hi[k]] == p1[k, lo[k]:hi[k]]).all()


def test_inversion_reverses_exactly_the_slice():
    perms = np.array([[1, 2, 3, 4, 5, 6]])
    assert invert(perms, np.array([1]), np.array([5])).tolist() == [[1, 5, 4, 3, 2, 6]]
