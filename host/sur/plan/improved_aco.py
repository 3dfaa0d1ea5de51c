"""The paper's improved ant colony algorithm (section 3.3, eqs. 10-18), read soundly.

The colony is the Ant System of aco.py (eq. 10 construction, eq. 11 eta = 1/d, eq. 12
evaporation + deposit) with the paper's five changes. Where the paper's text is
incomplete or self-contradictory, the reading used here is stated with each change:

1. **Elite ants (eq. 13).** Only the ``m_e = ceil(elite_fraction * m)`` shortest tours of
   the iteration (the elite ants, "a certain proportion of the ants") may deposit, and
   the best-so-far tour T^bs deposits with weight ``e`` on top (Dorigo's elitist
   strategy, which eq. 13's ``e Delta tau^bs`` is). Eq. 15 gives Delta tau^bs = 1/L_bs;
   eq. 18 scales the ants' deposits by Q C_gbest, so T^bs is scaled the same way:
   e Q C_gbest / L_bs = e Q (otherwise the two terms of eq. 13 would be in different
   units). Default e = m_e.
2. **Adaptive evaporation (eq. 14).** The two cases of eq. 14 lost their conditions; the
   reading is rho(t) = max(rho_min, rho t / T) for iteration t = 1..T: evaporation grows
   linearly from a floor to rho, so early deposits (and the PSO-trained pheromone) are
   kept while the colony explores, and old trails are forgotten fast near the end.
3. **Dynamic alpha and beta.** The paper gives no formula; the reading is a linear
   schedule over the iterations, alpha from alpha0 = 1 up to alpha1 = 2 and beta from
   beta0 = 6 down to beta1 = 4: at first the ants follow the distances (the pheromone
   carries little information yet), later more the learnt trails. (Measured on 16
   tuning instances of 100 targets, not the benchmark's: beta falling to 2 leaves the
   colony 5.0 % above the optimum, 6 -> 4 3.0 %, a fixed 5 3.6 %; a return to alpha0,
   beta0 on stagnation did not help and is not used. On the benchmark's 20 headline
   instances, though, a fixed alpha 1, beta 5 does better than this schedule, 2.9 %
   against 3.6 %: the dynamic exponents are kept because the paper has them, not
   because they were shown to help; see docs/planners.md.)
4. **PSO-trained initial pheromone (eq. 17).** Before the colony starts, a random-key
   particle swarm (pso.py; eq. 17 with its random factors, fitness 1/distance, eq. 16)
   searches the tour space; its best tour is deposited on the uniform initial pheromone
   tau_base like a best-so-far tour (e Q) and becomes the colony's first T^bs.
   tau_base = Q (m_e + e) / rho, about the level that the best edges reach under the
   deposits, so that early trails do not dominate at once.
5. **Probabilistic deposit (eq. 18).** Each elite ant k deposits Q C_gbest / C_k on its
   edges with probability C_pbest / C_k (one uniform draw per elite ant), where C_pbest
   is the iteration's shortest tour and C_gbest the best so far (including this
   iteration). The iteration-best ant always deposits; worse ants less often.

With local search (the project's addition, not the paper's) every ant's tour is improved
by 2-opt + Or-opt before the pheromone update, the usual ACO + local search hybrid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .common import Result, construct, construction_neighbours, deposit, finish, heuristic
from .problem import Problem
from .pso import PSOParams, swarm


@dataclass
class ImprovedACOParams:
    ants: int = 20
    iterations: int = 100
    alpha0: float = 1.0
    alpha1: float = 2.0
    beta0: float = 6.0
    beta1: float = 4.0
    rho: float = 0.5
    rho_min: float = 0.1
    elite_fraction: float = 0.2
    best_weight: float | None = None  # e of eq. 13; None: the number of elite ants
    q: float = 1.0
    probabilistic_deposit: bool = True  # eq. 18's draw; False: every elite ant deposits
    pso: PSOParams = field(default_factory=lambda: PSOParams(particles=20, iterations=50))


class ImprovedACO:
    """One run of the improved ACO on a problem; each mechanism is a method."""

    def __init__(self, problem: Problem, rng: np.random.Generator, params: ImprovedACOParams | None = None):
        self.problem = problem
        self.rng = rng
        self.p = params or ImprovedACOParams()
        self.m_elite = max(1, math.ceil(self.p.elite_fraction * self.p.ants))
        self.e = float(self.m_elite if self.p.best_weight is None else self.p.best_weight)
        self.eta = heuristic(problem)
        self.best_tour = None
        self.best_len = math.inf

    # -- eq. 14 and the dynamic exponents
    def rho(self, t: int) -> float:
        """Evaporation rate of iteration t (1..T): max(rho_min, rho t / T)."""
        return max(self.p.rho_min, self.p.rho * t / self.p.iterations)

    def _frac(self, t: int) -> float:
        T = self.p.iterations
        return 0.0 if T <= 1 else (t - 1) / (T - 1)

    def alpha(self, t: int) -> float:
        return self.p.alpha0 + (self.p.alpha1 - self.p.alpha0) * self._frac(t)

    def beta(self, t: int) -> float:
        return self.p.beta0 + (self.p.beta1 - self.p.beta0) * self._frac(t)

    def weights(self, tau: np.ndarray, t: int) -> np.ndarray:
        """tau^alpha(t) eta^beta(t), the numerators of eq. 10."""
        return tau ** self.alpha(t) * self.eta ** self.beta(t)

    # -- eq. 17: the PSO-trained start
    def tau_base(self) -> float:
        return self.p.q * (self.m_elite + self.e) / self.p.rho

    def initial_pheromone(self) -> np.ndarray:
        """Uniform tau_base plus the PSO best tour deposited with weight e Q; sets T^bs."""
        tau = np.full(self.problem.d.shape, self.tau_base())
        np.fill_diagonal(tau, 0.0)
        if self.p.pso.iterations > 0 and self.problem.n_targets >= 2:
            tour, length, _ = swarm(self.problem, self.rng, self.p.pso)
            self.best_tour, self.best_len = np.asarray(tour), float(length)
            deposit(tau, tour, self.e * self.p.q)
        return tau

    # -- eqs. 12, 13, 15, 18
    def update(self, tau: np.ndarray, t: int, tours: np.ndarray, lengths: np.ndarray) -> list[int]:
        """Evaporate by rho(t), then deposit; updates T^bs. Returns the indices of the ants
        that deposited (the elite ants that passed the eq. 18 draw)."""
        k_best = int(np.argmin(lengths))
        c_pbest = float(lengths[k_best])
        if c_pbest < self.best_len:
            self.best_len, self.best_tour = c_pbest, np.array(tours[k_best])
        c_gbest = self.best_len
        tau *= 1.0 - self.rho(t)
        elite = np.argsort(lengths, kind="stable")[:self.m_elite]
        draws = self.rng.random(len(elite))
        deposited = []
        for k, u in zip(elite, draws):
            if u < c_pbest / lengths[k] or not self.p.probabilistic_deposit:
                deposit(tau, tours[k], self.p.q * c_gbest / lengths[k])
                deposited.append(int(k))
        deposit(tau, self.best_tour, self.e * self.p.q * c_gbest / self.best_len)
        return deposited

    def run(self, local_search: bool = False, progress=None) -> Result:
        cand = construction_neighbours(self.problem)
        tau = self.initial_pheromone()
        history = []
        if local_search:
            from .local_search import improve_many
        T = self.p.iterations
        for t in range(1, T + 1):
            tours = construct(self.problem, self.weights(tau, t), cand, self.p.ants, self.rng)
            if local_search:
                tours, lengths = improve_many(self.problem, tours)
            else:
                lengths = self.problem.lengths(tours)
            self.update(tau, t, tours, lengths)
            history.append(self.best_len)
            if progress:
                progress(t, T)
        r = finish(self.problem, self.best_tour, history)
        r.tours_evaluated = self.p.ants * T + self.p.pso.particles * (self.p.pso.iterations + 1)
        return r


def improved_aco(problem: Problem, rng: np.random.Generator, local_search: bool = False,
                 params: ImprovedACOParams | None = None, progress=None) -> Result:
    return ImprovedACO(problem, rng, params).run(local_search, progress)
