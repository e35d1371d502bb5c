"""Flat NR (§III, eq. closed-loop-controller) as a controller with the baselines' interface.

Each control step evaluates the law u̇_d = (δ̇, ȧ) of ``model.controllers`` ("flat" by
default) at z = (x, a), with a this controller's own integral of ȧ (the extended input of
the dynamic extension, §III), and the reference ahead r(t + T) (``reference.position``, the
simulator's per-step call; the derivatives r … r^(k+2) at t for "flat-ff"), and commands
(a, ω_δ = δ̇); a is then advanced by forward Euler over the control period. With limits, a
and ω_δ are clipped and so is the integral of ȧ (it stays inside the a limits).

The step is plain Python on floats: the law is lambdified once per model and controller for
scalars (math module, common subexpressions eliminated, the model's parameters
substituted), and a step is one call of it, the clipping and the Euler update; the only
array built is the returned command.
"""

import math

import numpy as np
import sympy as sp

from ...errors import ParameterError, require_number
from .base import Baseline

ALPHA = 30.0
"""α [1/s], chosen by :func:`flatnr.comparison.tuning.tune` on the tuning tasks (the paper's
is 30)."""
HORIZON = 0.4
"""T [s], chosen by :func:`flatnr.comparison.tuning.tune` (the paper's is 0.8)."""

_LAWS = {}


def scalar_law(model, controller):
    """u̇_d of ``model.controllers[controller]`` as a scalar function
    ``law(*z, *r_ahead, alpha, T) -> (δ̇, ȧ)`` (math module, parameters substituted;
    ``r_ahead`` as the law reads the reference,
    :meth:`flatnr.system.numeric.NumericModel.arguments`),
    lambdified once per model (``model.numeric_key``) and controller."""
    key = (model.numeric_key, controller)
    if key not in _LAWS:
        values = model.parameter_values
        expressions = tuple(sp.sympify(e).xreplace(values)
                            for e in model.controllers[controller])
        _LAWS[key] = sp.lambdify(model.numeric.arguments(controller), expressions, modules="math",
                                 cse=True)
    return _LAWS[key]


def _bounds(limits, name):
    if limits is None or name not in limits:
        return -math.inf, math.inf
    return limits[name]


class NewtonRaphson(Baseline):
    """Flat NR tracking commanding (a, ω_δ) every control period.

    Parameters
    ----------
    model, reference, dt, limits
        As :class:`~flatnr.comparison.baselines.base.Baseline` (dt < T); a and ω_δ are
        clipped to the limits.
    alpha : float
        The speedup α > 0 [1/s].
    T : float
        The prediction horizon [s], > dt.
    controller : str
        The NR law of ``model.controllers`` ("flat": eq. closed-loop-controller).
    """

    name = "nr"

    DEFAULTS = {"alpha": ALPHA, "T": HORIZON, "controller": "flat"}

    def setup(self):
        """Check α, T and the law; lambdify the law (once per model and law)."""
        self.alpha = require_number("alpha", self.gains["alpha"], "the speedup must be positive")
        self.T = require_number("T", self.gains["T"], "the prediction horizon must be positive")
        if not self.dt < self.T:
            raise ParameterError("dt", f"the control period dt = {self.dt:g} s must be "
                                       f"shorter than the prediction horizon T = {self.T:g} s; "
                                       f"reduce dt")
        self.controller = self.model.controllers.check(self.gains["controller"])
        self._law = scalar_law(self.model, self.controller)
        self._reference = self.model.numeric.reference_reader(self.controller, self.reference)
        self._a_low, self._a_high = _bounds(self.limits, "a")
        self._rate_low, self._rate_high = _bounds(self.limits, "omega_delta")
        self.acceleration = 0.0

    def reset(self, state, t=0.0):
        """Start the integral of ȧ at a = 0 (the paper's a0)."""
        self.acceleration = 0.0

    def step(self, state, t):
        """(a [m/s²], ω_δ [rad/s]) at the plant ``state`` (p_x, p_y, θ, v, δ) and time ``t``.

        Returns
        -------
        numpy.ndarray, shape (2,)
        """
        p_x, p_y, theta, v, delta = (float(c) for c in state)
        a = self.acceleration
        delta_rate, acceleration_rate = self._law(p_x, p_y, theta, v, delta, a,
                                                  *self._reference(t, self.T), self.alpha,
                                                  self.T)
        delta_rate = min(max(delta_rate, self._rate_low), self._rate_high)
        self.acceleration = min(max(a + acceleration_rate * self.dt, self._a_low),
                                self._a_high)
        return np.array((min(max(a, self._a_low), self._a_high), delta_rate))
