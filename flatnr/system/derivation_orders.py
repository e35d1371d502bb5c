"""The orders of Φ found before any equation is solved: the derivation's branch-independent
checks (§II-B, §III-C).

``x`` and ``u`` are functions of ``y, ẏ, …, y^(j)`` exactly when, at a generic point, the
differentials ``dx_i, du_i`` lie in the span of ``d y, d ẏ, …, d y^(j)`` (as functions of
``x, u, u̇, …, u^(j-1)``). That is a rank question, answered here at random points with
the Jacobian of the flat output's derivatives along the dynamics, never simplified. It
gives, without choosing a branch:

- whether the derivatives of y are independent (else y is not a flat output);
- the order of Φ of every state and input: the first j at which it is determined;
- a state that no derivative up to :data:`flatnr.system.derivation.MAX_ORDER` determines:
  y does not give it without integrating the dynamics, so y is not a flat output;
- the order count of §III-C, ``Σ_j o_j = n`` over the inputs, which the chain's
  construction needs (:func:`flatnr.system.declaration.check_order_count`).
"""

import time

import numpy as np
import sympy as sp

from ..errors import ParameterError
from .declaration import check_order_count
from .derivation_state import random_values, show

_TRIALS = 3
"""Random points per level; a rank is the largest found, a span holds at every point."""
_EXTRA_SECONDS = 3.0
"""Time [s] the check may spend past order n - m to tell an integration from more derivatives."""
_TOLERANCE = 1e-9
"""Singular values below this fraction of the largest count as zero."""


def _rank_and_basis(matrix):
    """The numerical rank of ``matrix`` (rows normalised) and an orthonormal basis of its
    row space."""
    norms = np.linalg.norm(matrix, axis=1)
    rows = matrix[norms > 0] / norms[norms > 0, None]
    if not rows.size:
        return 0, np.zeros((0, matrix.shape[1]))
    _, values, right = np.linalg.svd(rows)
    rank = int(np.sum(values > _TOLERANCE * values[0]))
    return rank, right[:rank]


class _Jacobians:
    """The rows ``∂y_i^(j)/∂(x, u, …, u^(j-1))`` at random points, level by level."""

    def __init__(self, problem, rng):
        self.problem = problem
        self.columns = []
        self.symbols = sorted(set(problem.states) | set(problem.inputs)
                              | set(problem.parameters), key=lambda s: s.name)
        self.points = [dict(zip(self.symbols, (v[0] for v in random_values(self.symbols, rng)),
                                strict=True)) for _ in range(_TRIALS)]
        self.rng = rng
        self.rows = [np.zeros((0, 0)) for _ in range(_TRIALS)]
        self.level = -1

    def next_level(self):
        """Differentiate once more; the new rows at every point."""
        self.level += 1
        added = self.problem.columns(self.level)[len(self.columns):]
        self.columns += added
        for point in self.points:
            for symbol in added:
                point.setdefault(symbol, float(self.rng.uniform(-2.0, 2.0)))
        self.rows = [np.hstack([rows, np.zeros((rows.shape[0], len(added)))])
                     for rows in self.rows]
        gradient = sp.Matrix([[row.get(c, 0) for c in self.columns]
                              for row in self.problem.gradients(self.level)])
        arguments = sorted(gradient.free_symbols, key=lambda s: s.name)
        function = sp.lambdify(arguments, gradient, "numpy")
        for index, point in enumerate(self.points):
            with np.errstate(all="ignore"):
                values = np.asarray(function(*(point[a] for a in arguments)), dtype=complex)
            values = np.where(np.abs(values.imag) > 1e-12, np.nan, values.real)
            self.rows[index] = np.vstack([self.rows[index], values])

    def usable(self):
        """The points at which every row is finite."""
        return [rows for rows in self.rows if np.all(np.isfinite(rows))]

    def determined(self, symbol):
        """Whether ``symbol`` (a column) is a function of the rows so far, at every point."""
        column = self.columns.index(symbol)
        for rows in self.usable():
            _, basis = _rank_and_basis(rows)
            direction = np.zeros(len(self.columns))
            direction[column] = 1.0
            if np.linalg.norm(direction - basis.T @ (basis @ direction)) > 1e-6:
                return False
        return True

    def inputs_independent(self):
        """Whether ∂f/∂u has rank m at every usable point: then u is a function of x and
        ẋ, so an input not determined with the states at y^(j) is at y^(j+1)."""
        jacobian = sp.Matrix(self.problem.dynamics).jacobian(self.problem.inputs)
        arguments = sorted(jacobian.free_symbols, key=lambda s: s.name)
        function = sp.lambdify(arguments, jacobian, "numpy")
        for point in self.points:
            with np.errstate(all="ignore"):
                values = np.asarray(function(*(point[a] for a in arguments)), dtype=float)
            if not np.all(np.isfinite(values)) \
                    or _rank_and_basis(values.T)[0] < len(self.problem.inputs):
                return False
        return True

    def rank(self):
        return max((_rank_and_basis(rows)[0] for rows in self.usable()), default=None)


def orders_before_solving(problem, max_order, budget, name=None, count=True):
    """``{symbol: order}`` of Φ for every state and input, found from ranks, or a refusal.

    Once every state is determined at y^(j), an input that is not is at y^(j+1) (when
    ∂f/∂u has rank m): the last level is not computed. When the orders of Φ of the
    inputs sum to n, each at least 1 (an input is not a
    function of the state), no input's order exceeds n - m + 1 and no state's n - m
    (ẋ = f(x, u): a state's order is below the top input order). So a state not yet
    determined at y^(n-m) is refused then: it needs an integration, or Φ needs more
    derivatives than §III-C's construction allows. A few more levels, while they are
    cheap, tell which of the two.

    Parameters
    ----------
    problem : flatnr.system.derivation_state.Problem
        The checked declaration.
    max_order : int
        Highest derivative of y looked at.
    budget : flatnr.system.derivation_progress.Budget
        Checked at every level.
    name : str, optional
        The model's name, for the order count's message.
    count : bool, optional
        Whether to refuse inputs whose orders do not sum to n.

    Returns
    -------
    dict or None
        ``{symbol: j}``: the highest ``y^(j)`` Φ of each state and input uses (None when
        the derivatives cannot be evaluated at random points).

    Raises
    ------
    ParameterError
        Naming ``flat_output`` when the derivatives of y are not independent, or when a
        state is not determined by the derivatives §III-C's construction allows (it needs
        an integration); naming ``inputs`` when the orders of the inputs do not sum to n.
    """
    n, m = len(problem.states), len(problem.inputs)
    jacobians = _Jacobians(problem, np.random.default_rng(7))
    found, start, spent = {}, time.monotonic(), 0.0
    while True:
        began = time.monotonic()
        jacobians.next_level()
        spent = time.monotonic() - began
        level = jacobians.level
        budget.report(level, [s for s in problem.states + problem.inputs if s not in found])
        if not jacobians.usable():
            return None
        rank = jacobians.rank()
        if rank < m * (level + 1):
            raise ParameterError(
                "flat_output", f"the derivatives of the flat output {_output(problem)} up to "
                f"order {level} are not independent (rank {rank} of {m * (level + 1)} at random "
                f"points): they obey a relation along the dynamics, so it is not a flat output "
                f"(§II-B)")
        for symbol in problem.states + problem.inputs:
            if symbol not in found and symbol in jacobians.columns \
                    and jacobians.determined(symbol):
                found[symbol] = level
        states = [x for x in problem.states if x not in found]
        later = [u for u in problem.inputs if u not in found]
        if not states and later and jacobians.inputs_independent():
            found.update({u: level + 1 for u in later})
            later = []
        if not states and (not later or level > max(found[x] for x in problem.states)):
            if count:
                check_order_count(name, n, {u: found.get(u, level + 1)
                                            for u in problem.inputs}, at_least=later)
            return found
        cheap = time.monotonic() - start + 4 * spent < _EXTRA_SECONDS
        if states and level >= max(n - m, 0) and (level >= max_order or not cheap):
            _refuse_integration(problem, states, level, n, m)


def _output(problem):
    return f"({', '.join(show(e) for e in problem.flat_output)})"


def _refuse_integration(problem, states, level, n, m):
    names = ", ".join(s.name for s in states)
    raise ParameterError(
        "flat_output",
        f"the flat output {_output(problem)} and its derivatives up to order {level} do not "
        f"determine {names} (at random points, d{states[0].name} is not in their span): "
        f"{'it needs' if len(states) == 1 else 'they need'} an integration of the dynamics, "
        f"so this is not a flat output for §III-C's construction (§II-B: Φ gives x from "
        f"finitely many derivatives of y; with orders of Φ of the inputs summing to n = {n} "
        f"and m = {m}, every state is a function of y up to order {max(n - m, 0)}). Choose "
        f"another flat output, or give Φ by hand (parametrisation=)")
