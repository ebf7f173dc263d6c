"""drivers.landing.polish on a stand-in problem whose Newton solves are scripted: full
steps first; where they diverge a backtracking line search, its equilibrium kept unless
the free boundary crosses itself or its energy is above the start's; the start put back
when neither serves."""
import numpy as np

from organoid.drivers.landing import polish
from organoid.numerics.newton import ConvergenceError


class _Vec:
    def __init__(self, a):
        self.a = np.array(a, dtype=float)

    def copy(self):
        return _Vec(self.a)

    def destroy(self):
        pass


class _Evaluator:
    def __init__(self, problem):
        self.problem = problem

    def curves(self):
        return None

    def contact(self, _):
        # (contact_gap, self_contact): the free boundary crosses itself where the state
        # says so
        return float("nan"), int(self.problem.x.a[0] > 5.0)

    def total_energy(self):
        # the start x = 0 has energy 1, the equilibrium x = 1 the lowest, 0
        return (self.problem.x.a[0] - 1.0) ** 2


class _Problem:
    """x = 0 at the start; full steps fail or not (`full`); the line search lands on
    `searched`."""

    def __init__(self, full: bool, searched: float):
        self.x, self.full, self.searched, self.g = _Vec([0.0]), full, searched, 1.5
        self.asked = []

    def vector(self):
        return self.x

    def set_vector(self, v):
        self.x = v.copy()

    def observables(self):
        return _Evaluator(self)

    def newton(self, options=None):
        problem = self
        kind = "basic" if options is None else options.linesearch
        problem.asked.append(kind)

        class _Solver:
            def solve(self):
                if kind == "basic" and not problem.full:
                    raise ConvergenceError("DIVERGED_DTOL", 4, 1e3)
                problem.x = _Vec([1.0 if kind == "basic" else problem.searched])
                return 3

            def destroy(self):
                pass
        return _Solver()


def test_full_newton_steps_first():
    p = _Problem(full=True, searched=1.0)
    assert polish(p) and p.asked == ["basic"] and p.x.a[0] == 1.0


def test_a_line_search_where_full_steps_diverge():
    p = _Problem(full=False, searched=1.2)
    assert polish(p) and p.asked == ["basic", "bt"] and p.x.a[0] == 1.2


def test_a_line_searched_state_that_crosses_itself_is_not_kept():
    p, said = _Problem(full=False, searched=5.5), []
    assert not polish(p, said.append)
    assert p.asked == ["basic", "bt"] and p.x.a[0] == 0.0
    assert "DIVERGED_DTOL" in said[0] and "crosses the free boundary" in said[0]


def test_a_line_searched_state_above_the_start_in_energy_is_not_kept():
    """A search that climbs to an equilibrium above the start (energy 2.25 against 1): not
    the start polished; the start is put back and the descent goes from it."""
    p, said = _Problem(full=False, searched=2.5), []
    assert not polish(p, said.append)
    assert p.asked == ["basic", "bt"] and p.x.a[0] == 0.0
    assert "lies above the start by 1.250e+00 in energy" in said[0], said
