"""One test per mechanism of the paper's improved ACO (section 3.3), read as improved_aco.py says."""

import numpy as np
import pytest

from sur.plan.common import deposit, fitness, heuristic
from sur.plan.improved_aco import ImprovedACO, ImprovedACOParams
from sur.plan.problem import Problem, random_targets
from sur.plan.pso import PSOParams, swarm


class Draws:
    """A stand-in for the Generator: random(n) returns the given numbers."""

    def __init__(self, values):
        self.values = list(values)

    def random(self, n):
        out, self.values = self.values[:n], self.values[n:]
        return np.array(out)


def _problem(n=6, seed=0):
    return Problem.from_targets(random_targets(n, np.random.default_rng(seed)))


def _edges(tour):
    t = list(tour)
    return {frozenset((a, b)) for a, b in zip(t, t[1:] + t[:1])}


def test_evaporation_rate_rises_linearly_from_its_floor_to_rho():
    colony = ImprovedACO(_problem(), np.random.default_rng(0),
                         ImprovedACOParams(iterations=10, rho=0.5, rho_min=0.1))
    # rho(t) = max(0.1, 0.5 t / 10)
    assert [colony.rho(t) for t in (1, 2, 3, 5, 8, 10)] == pytest.approx([0.1, 0.1, 0.15, 0.25, 0.4, 0.5])


def test_update_evaporates_every_untouched_edge_by_rho_of_t():
    problem = _problem(6)
    colony = ImprovedACO(problem, np.random.default_rng(0), ImprovedACOParams(ants=2, iterations=10, elite_fraction=0.5))
    tau = np.full(problem.d.shape, 3.0)
    tours = np.array([[0, 1, 2, 3, 4, 5, 6], [0, 1, 2, 3, 4, 5, 6]])
    colony.update(tau, 5, tours, problem.lengths(tours))
    untouched = frozenset((0, 3))  # not an edge of the deposited tour
    assert untouched not in _edges(tours[0])
    assert tau[0, 3] == pytest.approx(3.0 * (1 - 0.25))  # rho(5) = 0.5 * 5 / 10


def test_elite_ants_and_best_so_far_deposit_with_the_weights_of_eq_13_and_18():
    problem = _problem(6, seed=1)
    p = ImprovedACOParams(ants=5, iterations=10, elite_fraction=0.4, q=2.0, rho=0.5, rho_min=0.5)
    colony = ImprovedACO(problem, Draws([0.0, 0.0]), p)  # both elite ants pass the eq. 18 draw
    assert colony.m_elite == 2 and colony.e == 2.0
    rng = np.random.default_rng(7)
    tours = np.array([np.concatenate([[0], rng.permutation(np.arange(1, 7))]) for _ in range(5)])
    lengths = problem.lengths(tours)
    order = np.argsort(lengths)
    tau = np.ones(problem.d.shape)
    deposited = colony.update(tau, 10, tours, lengths)
    assert deposited == [int(order[0]), int(order[1])]
    best, second = lengths[order[0]], lengths[order[1]]
    expected = np.full(problem.d.shape, 0.5)  # (1 - rho) * 1
    for k, L in ((order[0], best), (order[1], second)):
        deposit(expected, tours[k], 2.0 * best / L)  # Q C_gbest / C_k
    deposit(expected, tours[order[0]], 2.0 * 2.0)  # e Q on T^bs
    np.fill_diagonal(expected, 0.5)
    assert tau == pytest.approx(expected)
    assert colony.best_len == pytest.approx(best)


def test_an_elite_ant_deposits_only_when_the_draw_is_below_c_pbest_over_c_k():
    problem = _problem(6, seed=2)
    rng = np.random.default_rng(3)
    tours = np.array([np.concatenate([[0], rng.permutation(np.arange(1, 7))]) for _ in range(2)])
    lengths = problem.lengths(tours)
    worse = int(np.argmax(lengths))
    ratio = lengths.min() / lengths.max()
    assert ratio < 0.99
    for u, deposits in ((ratio - 1e-6, True), (ratio + 1e-6, False)):
        colony = ImprovedACO(problem, Draws([0.999, u]), ImprovedACOParams(ants=2, elite_fraction=1.0))
        got = colony.update(np.ones(problem.d.shape), 1, tours, lengths)
        assert (worse in got) is deposits
        assert int(np.argmin(lengths)) in got  # C_pbest / C_pbest = 1: the best always deposits


def test_deposit_frequency_matches_c_pbest_over_c_k():
    problem = _problem(6, seed=2)
    tours = np.array([[0, 1, 2, 3, 4, 5, 6], [0, 2, 4, 6, 1, 3, 5]])
    lengths = problem.lengths(tours)
    worse = int(np.argmax(lengths))
    colony = ImprovedACO(problem, np.random.default_rng(11), ImprovedACOParams(ants=2, elite_fraction=1.0))
    hits = sum(worse in colony.update(np.ones(problem.d.shape), 1, tours, lengths) for _ in range(4000))
    p = lengths.min() / lengths.max()
    assert abs(hits / 4000 - p) < 4 * np.sqrt(p * (1 - p) / 4000)


def test_alpha_rises_and_beta_falls_over_the_run_and_shape_the_weights():
    problem = Problem(np.array([[0.0, 0, 0], [0.5, 0, 0], [0.5, 0.5, 0]]))
    colony = ImprovedACO(problem, np.random.default_rng(0), ImprovedACOParams(iterations=11))
    assert [colony.alpha(t) for t in (1, 6, 11)] == pytest.approx([1.0, 1.5, 2.0])
    assert [colony.beta(t) for t in (1, 6, 11)] == pytest.approx([6.0, 5.0, 4.0])
    tau = np.full((3, 3), 2.0)
    # d(0,1) = 0.5, eta = 2: t = 1 gives 2^1 2^6 = 128, t = 11 gives 2^2 2^4 = 64
    assert colony.weights(tau, 1)[0, 1] == pytest.approx(128.0)
    assert colony.weights(tau, 11)[0, 1] == pytest.approx(64.0)


def test_initial_pheromone_is_uniform_plus_the_pso_best_tour_which_becomes_the_first_best():
    problem = _problem(8, seed=4)
    p = ImprovedACOParams(pso=PSOParams(particles=10, iterations=20))
    colony = ImprovedACO(problem, np.random.default_rng(5), p)
    tau = colony.initial_pheromone()
    pso_tour, pso_len, _ = swarm(problem, np.random.default_rng(5), p.pso)
    assert list(colony.best_tour) == list(pso_tour) and colony.best_len == pytest.approx(pso_len)
    base = colony.tau_base()
    assert base == pytest.approx(1.0 * (4 + 4) / 0.5)  # Q (m_e + e) / rho with 20 ants, 20 % elite
    on = _edges(pso_tour)
    for i in range(9):
        for j in range(9):
            if i != j:
                want = base + (colony.e * p.q if frozenset((i, j)) in on else 0.0)
                assert tau[i, j] == pytest.approx(want)


def test_fitness_is_one_over_distance_and_the_swarm_keeps_the_fittest():
    assert fitness([2.0, 4.0, 0.5]) == pytest.approx([0.5, 0.25, 2.0])
    problem = _problem(12, seed=6)
    tour, length, history = swarm(problem, np.random.default_rng(1), PSOParams(particles=15, iterations=30))
    assert length == pytest.approx(problem.length(tour))
    assert all(b <= a + 1e-12 for a, b in zip(history, history[1:]))  # gbest never gets worse
    assert history[-1] == pytest.approx(length)


def test_heuristic_is_one_over_distance():
    problem = Problem(np.array([[0.0, 0, 0], [0.25, 0, 0], [0, 2.0, 0]]))
    eta = heuristic(problem)
    assert eta[0, 1] == pytest.approx(4.0) and eta[0, 2] == pytest.approx(0.5) and eta[1, 1] == 0.0


def test_colony_improves_on_its_pso_start_and_records_a_monotone_history():
    problem = _problem(40, seed=8)
    colony = ImprovedACO(problem, np.random.default_rng(2), ImprovedACOParams(iterations=30))
    result = colony.run()
    _, pso_len, _ = swarm(problem, np.random.default_rng(2), ImprovedACOParams().pso)
    assert result.length < 0.6 * pso_len
    h = result.history
    assert len(h) == 30 and all(b <= a for a, b in zip(h, h[1:]))
    assert h[-1] == pytest.approx(result.length)
