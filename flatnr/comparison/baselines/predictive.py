"""What the predictive baselines share (:class:`Predictive`): the horizon, the weights, the
limits as bounds on every predicted input and state, and the reference state and input
along the horizon from flatness (:class:`ReferenceTrajectory`).
"""

import numpy as np
import sympy as sp

from ...errors import ParameterError, require_count, require_number
from ...symbols import flat_output_derivatives
from .base import STATES, Baseline

ANGLE = "theta"
"""The state whose error is wrapped to [-π, π)."""
OUTCOMES = ("solved", "inaccurate", "iteration_limit", "infeasible", "failed")
"""What a solve can end in: solved to the tolerance; solved to a looser one only
(OSQP's "solved inaccurate", IPOPT's "acceptable level"); stopped at the iteration limit;
infeasible; any other failure. Every outcome but the first is a failed solve."""


def check_bounds(model, limits):
    """Lower and upper bounds of the inputs and the states from ``limits``.

    Parameters
    ----------
    model : flatnr.FlatModel
    limits : dict or None
        ``{name: (low, high)}`` for names of inputs (``"a"`` [m/s²], ``"omega_delta"``
        [rad/s]) or states (``"delta"`` [rad] …); missing names are unbounded.

    Returns
    -------
    input_low, input_high : numpy.ndarray, shape (m,)
    state_low, state_high : numpy.ndarray, shape (n,)
        ±inf where unbounded.

    Raises
    ------
    ParameterError
        For an unknown name, a pair that is not two numbers, or low > high.
    """
    inputs = [u.name for u in model.inputs]
    states = [x.name for x in model.states]
    bounds = {name: (-np.inf, np.inf) for name in inputs + states}
    if limits is not None:
        if not isinstance(limits, dict):
            raise ParameterError("limits", f"give a dict {{name: (low, high)}} or None, got "
                                           f"{limits!r}")
        for name, pair in limits.items():
            if name not in bounds:
                raise ParameterError("limits", f"unknown name {name!r}; use inputs {inputs} "
                                               f"or states {states}")
            if isinstance(pair, str) or not hasattr(pair, "__len__") or len(pair) != 2:
                raise ParameterError(f"limits[{name!r}]", f"give (low, high), got {pair!r}")
            low, high = (_bound(f"limits[{name!r}]", value) for value in pair)
            if low > high:
                raise ParameterError(f"limits[{name!r}]", f"low {low} > high {high}; give "
                                                          f"(low, high) with low <= high")
            bounds[name] = (low, high)
    input_bounds = np.array([bounds[name] for name in inputs]).T
    state_bounds = np.array([bounds[name] for name in states]).T
    return input_bounds[0], input_bounds[1], state_bounds[0], state_bounds[1]


def _bound(name, value):
    if isinstance(value, int | float | np.number) and not isinstance(value, bool | np.bool_) \
            and np.isinf(value):
        return float(value)
    return require_number(name, value, "give a number, or ±inf for no bound", positive=False)


def check_weights(name, value, size, unit):
    """A diagonal weight: ``value`` (size numbers >= 0, or a (size, size) symmetric matrix
    >= 0) as a (size, size) array, else ParameterError naming ``name``."""
    try:
        weights = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, f"give {size} weights [{unit}], got {value!r}") from None
    if weights.shape == (size,):
        weights = np.diag(weights)
    if weights.shape != (size, size) or not np.all(np.isfinite(weights)):
        raise ParameterError(name, f"give {size} finite weights [{unit}] or a ({size}, {size}) "
                                   f"matrix, got shape {weights.shape}")
    if not np.allclose(weights, weights.T) or np.linalg.eigvalsh(weights).min() < 0:
        raise ParameterError(name, "must be symmetric positive semidefinite")
    return weights


def check_state(state, size):
    """``state`` as a float array of shape (size,), else ParameterError naming ``state``."""
    try:
        values = np.array(state, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError("state", f"give {size} numbers {STATES}, got {state!r}") \
            from None
    if values.shape != (size,) or not np.all(np.isfinite(values)):
        raise ParameterError("state", f"give {size} finite numbers {STATES}, got "
                                      f"{state!r}")
    return values


class ReferenceTrajectory:
    """The reference state x_r and input u_r of ``model`` along ``reference``, from flatness.

    x_r and u_r are Φ (``model.parametrisation``, the map ``model.numeric.phi`` evaluates
    for z) at the reference's flat flag [r, ṙ, …, r^(k+2)], §II-B; one lambdified function
    of the flag gives both.

    Parameters
    ----------
    model : flatnr.FlatModel
    reference : flatnr.Reference
        The flat output's reference, m components, differentiable k + 2 times.

    Raises
    ------
    ParameterError
        For a reference that is not a flatnr.Reference with m components.
    """

    def __init__(self, model, reference):
        chain = model.chain
        if getattr(reference, "m", None) != chain.m or not callable(
                getattr(reference, "derivatives", None)):
            raise ParameterError("reference", f"give a flatnr.Reference with {chain.m} "
                                              f"components, got {reference!r}")
        self.model = model
        self.reference = reference
        self.order = chain.k + 2
        flag = sum(flat_output_derivatives(chain.m, self.order), [])
        self._phi = model.numeric.expression(
            sp.Matrix([model.parametrisation[s] for s in model.states + model.inputs]), flag)
        names = [x.name for x in model.states]
        self.angle = names.index(ANGLE) if ANGLE in names else None

    def __call__(self, times):
        """x_r and u_r at ``times``, the heading unwrapped along them.

        Parameters
        ----------
        times : numpy.ndarray, shape (count,)
            [s].

        Returns
        -------
        states : numpy.ndarray, shape (n, count)
        inputs : numpy.ndarray, shape (m, count)

        Raises
        ------
        ParameterError
            Where Φ is not finite along the reference (the bicycle at speed 0).
        """
        flag = self.reference.derivatives(times, self.order).reshape(-1, len(times))
        with np.errstate(all="ignore"):
            values = self._phi(*flag)
        if not np.all(np.isfinite(values)):
            raise ParameterError("reference", f"Φ is not finite along the reference at "
                                              f"t = {times[0]} … {times[-1]} s (the bicycle "
                                              f"needs a speed > 0)")
        n = len(self.model.states)
        states, inputs = values[:n], values[n:]
        if self.angle is not None:
            states[self.angle] = np.unwrap(states[self.angle])
        return states, inputs


def wrapped_error(state, reference_state, angle):
    """x - x_r with the ``angle`` component (an index or None) wrapped to [-π, π)."""
    error = state - reference_state
    if angle is not None:
        error[angle] = (error[angle] + np.pi) % (2 * np.pi) - np.pi
    return error



class Predictive(Baseline):
    """A controller that optimises the inputs over a horizon of N control periods.

    Parameters
    ----------
    model, reference, dt, limits
        As :class:`~flatnr.comparison.baselines.base.Baseline`; dt is also the prediction
        step, and the limits (inputs, or any state by its name) are hard bounds on every
        predicted input and state.
    N : int
        Horizon in steps of dt.
    Q : array_like, shape (5,) or (5, 5)
        State-error weights for (p_x, p_y, θ, v, δ), units 1/m², 1/m², 1/rad², s²/m², 1/rad².
    R : array_like, shape (2,) or (2, 2)
        Input-deviation weights for (a, ω_δ), units s⁴/m², s²/rad².
    Q_terminal : array_like or None
        Weight of the last state's error, units of Q (None: 10·Q).
    tolerance : float
        The solver's tolerance.
    max_iterations : int
        The solver's iteration limit per step.

    Attributes
    ----------
    input_low, input_high : numpy.ndarray, shape (2,)
    state_low, state_high : numpy.ndarray, shape (5,)
        The bounds (±inf where unbounded).
    trajectory : ReferenceTrajectory
    outcomes : dict
        How many solves since :meth:`reset` ended in each of :data:`OUTCOMES`.
    """

    solver_name = None
    """The solver's name in error messages."""

    def setup(self):
        """Check the horizon, the weights and the solver's settings; the reference."""
        gains, model = self.gains, self.model
        self.N = require_count("N", gains["N"], "give the horizon in steps of dt")
        n, m = len(model.states), len(model.inputs)
        self.n, self.m = n, m
        self.Q = check_weights("Q", gains["Q"], n, "1/unit² of each state")
        self.R = check_weights("R", gains["R"], m, "1/unit² of each input")
        self.Q_terminal = 10 * self.Q if gains["Q_terminal"] is None else \
            check_weights("Q_terminal", gains["Q_terminal"], n, "1/unit² of each state")
        self.tolerance = require_number("tolerance", gains["tolerance"],
                                        f"give {self.solver_name}'s tolerance, e.g. 1e-6")
        self.max_iterations = require_count("max_iterations", gains["max_iterations"],
                                            f"give {self.solver_name}'s iteration limit")
        self.trajectory = ReferenceTrajectory(model, self.reference)
        self.angle = self.trajectory.angle
        self.outcomes = dict.fromkeys(OUTCOMES, 0)

    def check_limits(self, limits):
        """``limits`` checked against the model's inputs and states
        (:func:`check_bounds`), which set the bound arrays."""
        self.input_low, self.input_high, self.state_low, self.state_high = \
            check_bounds(self.model, limits)
        return None if limits is None else dict(limits)

    def reset(self, state, t=0.0):
        """Check ``state`` and ``t`` and empty ``outcomes`` before a run (the subclasses
        forget their previous solution)."""
        check_state(state, self.n)
        require_number("t", t, "give the time in seconds", positive=False)
        self.outcomes = dict.fromkeys(OUTCOMES, 0)
