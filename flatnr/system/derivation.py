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
from .derivation_orders import orders_before_solving
from .derivation_progress import Budget
from .derivation_state import Problem, State, evaluate, show, simplified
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
        f"(the highest order Φ needs, or flatnr.derivation.MAX_ORDER), {left} are not "
        f"determined: the equations left ({equations}) are outside the solver's patterns; "
        f"pass parametrisation= (Φ by hand)")


def _solve(state, limit):
    """Every complete branch from ``state``: a list of finished states."""
    problem = state.problem
    while not state.done():
        problem.budget.report(state.level, [s for s in problem.states + problem.inputs
                                            if s in state.unknowns])
        if not state.from_dynamics and state.states_done():
            state.use_dynamics()
        state.check_consistent()
        for step in STEPS:
            branches = step(state)
            if branches is not None:
                break
        else:
            if state.level >= limit:
                _stuck(state)
            state.next_level()
            continue
        if len(branches) > 1:
            return [done for branch in branches for done in _solve(branch, limit)]
        state = branches[0]
    return [state]


def _shortest(expression):
    """The shortest (sympy's count_ops) of ``expression``, its expansion and its common
    factors taken out: cheap forms, which the chain's derivatives of Φ grow from."""
    return min((expression, sp.expand(expression), sp.factor_terms(expression)),
               key=sp.count_ops)


def _contradiction(parametrisation):
    """The sympy sign assumption of a state or input that Φ breaks at random flat states
    (where it is finite), as ``"v is declared positive"``; None when Φ keeps them all."""
    tests = (("positive", lambda v: v > 0), ("negative", lambda v: v < 0),
             ("nonnegative", lambda v: v >= 0), ("nonpositive", lambda v: v <= 0),
             ("nonzero", lambda v: v != 0))
    for symbol, expression in parametrisation.items():
        value = evaluate(expression, seed=1)
        value = value[np.isfinite(value)]
        for name, test in tests:
            if getattr(symbol, f"is_{name}") and not np.all(test(value)):
                return f"{symbol.name} is declared {name}"
    return None


def parametrisation_branches(states, inputs, dynamics, flat_output, parameters=(), *,
                             name=None, derivation_seconds=None, order_count=True):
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
    name : str, optional
        The model's name, for the messages and the progress line.
    derivation_seconds : float, optional
        The time budget [s]; by default the environment variable
        ``FLATNR_DERIVATION_SECONDS``, else 60 s
        (:mod:`flatnr.system.derivation_progress`). On a terminal, a line on standard
        error shows the level reached and the unknowns left.
    order_count : bool, optional
        Whether to refuse, before solving, inputs whose orders of Φ do not sum to n (what
        :class:`flatnr.system.model.FlatModel` needs, §III-C); False derives Φ anyway.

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
        For a bad declaration; before any equation is solved, when y is not a flat output
        (its derivatives are dependent, or a state needs an integration: names
        ``flat_output``) or the orders of Φ of the inputs do not sum to n (§III-C: names
        ``inputs``); when the solver cannot derive Φ (the message names the unknowns
        left); when the budget is spent (where it stopped, and how to go on).
    """
    problem = Problem(states, inputs, dynamics, flat_output, parameters,
                      Budget(derivation_seconds, name))
    try:
        expected = orders_before_solving(problem, MAX_ORDER, problem.budget, name, order_count)
        limit = max(expected.values()) if expected else MAX_ORDER
        branches, refused = [], []
        for state in _solve(State(problem), limit):
            values = state.resolved()
            phi = {s: _shortest(simplified(values[s])) for s in problem.states + problem.inputs}
            choice = ", ".join(text for _, _, text in state.choices)
            reason = _contradiction(phi)
            if reason is None:
                branches.append((choice, phi))
            else:
                refused.append(f"{choice or 'the only branch'}: {reason}")
    finally:
        problem.budget.close()
    if not branches:
        raise ParameterError("parametrisation", f"every branch of Φ contradicts the sympy "
                             f"assumptions of the states or inputs ({'; '.join(refused)}); "
                             f"check them")
    return branches


def derive_parametrisation(states, inputs, dynamics, flat_output, parameters=(), *, name=None,
                           derivation_seconds=None, order_count=True):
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
    branches = parametrisation_branches(states, inputs, dynamics, flat_output, parameters,
                                        name=name, derivation_seconds=derivation_seconds,
                                        order_count=order_count)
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
