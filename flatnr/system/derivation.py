"""Φ derived from the dynamics and the flat output: a triangular solver (§II-B).

Written by hand: no maintained library derives flat parametrisations, and a plain
``sympy.solve`` of all the equations at once returns half-angle branches that are
singular on the axes. The flat output is differentiated along the dynamics,
``y^(j) = L_j(x, u, u̇, …)`` (a derivative of an input, ``u^(k)``, is a new unknown),
and the equations ``L_j(x, u, …) - y^(j) = 0`` are solved level by level, one step at
a time, with what is already determined kept as a symbol (so its sympy assumptions
still count). The steps, tried in this order, are those of
:mod:`flatnr.system.derivation_steps` (linear, polar, tan, elimination).

What is solved is substituted into the equations left (or kept as a symbol once it is
determined), and the equations are simplified. Where a step has two branches, both are
followed; branches whose Φ contradicts the sympy assumptions of a state or input
(``v = Symbol("v", positive=True)``) at random flat states are dropped.

Limits: y is differentiated at most :data:`MAX_ORDER` times; equations outside the
patterns above (an input through ``u³ + u``, ``sin q`` alone, …) are not solved.
"""

import numpy as np
import sympy as sp

from ..errors import ParameterError
from ..symbols import derivative_order
from .derivation_state import Problem, State, evaluate, show
from .derivation_steps import STEPS

MAX_ORDER = 6
"""Highest derivative of the flat output the solver differentiates to."""


def _stuck(state):
    left = sorted(s.name for s in state.unknowns
                  if s in state.problem.states + state.problem.inputs)
    equations = "; ".join(f"{show(e)} = 0" for e in state.equations) or "none"
    raise ParameterError(
        "parametrisation",
        f"cannot derive Φ: after differentiating the flat output {state.level} times "
        f"(the limit, flatnr.derivation.MAX_ORDER), {left} are not determined (equations "
        f"left: {equations}); pass parametrisation= (Φ by hand)")


def _solve(state):
    """Every complete branch from ``state``: a list of finished states."""
    while not state.done():
        state.check_consistent()
        for step in STEPS:
            branches = step(state)
            if branches is not None:
                break
        else:
            if state.level >= MAX_ORDER:
                _stuck(state)
            state.next_level()
            continue
        if len(branches) > 1:
            return [done for branch in branches for done in _solve(branch)]
        state = branches[0]
    return [state]


def _admissible(parametrisation):
    """Whether Φ keeps the sympy sign assumptions of the states and inputs at random flat
    states (where it is finite)."""
    tests = (("is_positive", lambda v: v > 0), ("is_negative", lambda v: v < 0),
             ("is_nonnegative", lambda v: v >= 0), ("is_nonpositive", lambda v: v <= 0),
             ("is_nonzero", lambda v: v != 0))
    for symbol, expression in parametrisation.items():
        holds = [test for name, test in tests if getattr(symbol, name)]
        if not holds:
            continue
        value = evaluate(expression, seed=1)
        value = value[np.isfinite(value)]
        if not all(np.all(test(value)) for test in holds):
            return False
    return True


def parametrisation_branches(states, inputs, dynamics, flat_output, parameters=()):
    """Every flat parametrisation Φ the solver finds, one per sign choice (§II-B).

    Parameters
    ----------
    states, inputs : sequence of sympy.Symbol
        The state x (n symbols) and the input u (m symbols).
    dynamics : sequence of sympy expressions
        ``f(x, u)``, one per state.
    flat_output : sequence of sympy expressions
        ``y = h(x)``, m expressions in the states and parameters.
    parameters : sequence of sympy.Symbol or dict, optional
        The other symbols (a FlatModel's ``{symbol: (value, unit)}`` works too).

    Returns
    -------
    list of (str, dict)
        ``(name, Φ)`` per branch that keeps the sympy assumptions of the states and
        inputs: the name states the sign choices (``"v > 0 (theta = atan2(ẏ₂, ẏ₁))"``,
        empty for a single branch without a choice); Φ maps every state and input to an
        expression of :func:`flatnr.symbols.flat_output_derivative` symbols and the
        parameters.

    Raises
    ------
    ParameterError
        For a bad declaration, or when the solver cannot derive Φ (the message names
        the unknowns left).
    """
    problem = Problem(states, inputs, dynamics, flat_output, parameters)
    branches = []
    for state in _solve(State(problem)):
        values = state.resolved()
        phi = {s: sp.simplify(values[s]) for s in problem.states + problem.inputs}
        if _admissible(phi):
            branches.append((", ".join(text for _, _, text in state.choices), phi))
    if not branches:
        raise ParameterError("parametrisation", "every branch of Φ contradicts the sympy "
                             "assumptions of the states or inputs; check them")
    return branches


def derive_parametrisation(states, inputs, dynamics, flat_output, parameters=()):
    """The flat parametrisation Φ, derived from the dynamics and the flat output (§II-B).

    Parameters are those of :func:`parametrisation_branches`.

    Returns
    -------
    dict
        ``{symbol: expression}`` for every state and input, in the symbols
        ``y_i^(j)`` (:func:`flatnr.symbols.flat_output_derivative`) and the parameters.

    Raises
    ------
    ParameterError
        For a bad declaration; when the solver cannot derive Φ; when the sympy
        assumptions leave more than one branch (the message names them: declare the
        sign of a symbol, or pick one from :func:`parametrisation_branches` and pass it
        as ``parametrisation=``).
    """
    branches = parametrisation_branches(states, inputs, dynamics, flat_output, parameters)
    if len(branches) == 1:
        return branches[0][1]
    names = [name for name, _ in branches]
    listed = ", ".join(names[:-1]) + " and " + names[-1]
    raise ParameterError(
        "parametrisation",
        f"{len(branches)} branches: {listed}; declare the sign of a symbol that decides it "
        f"(positive=True or negative=True), or pass parametrisation= "
        f"(flatnr.derivation.parametrisation_branches lists them)")


def orders(parametrisation):
    """``{symbol: highest j of the y^(j) its Φ uses}``: what the dynamic extension needs."""
    return {symbol: derivative_order(sp.sympify(e)) for symbol, e in parametrisation.items()}
