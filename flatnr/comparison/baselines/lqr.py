"""Time-varying LQR on the bicycle linearised along the reference: the gains of a backward
Riccati recursion, computed once per grid time.

Along the control instants t_k = k·dt the model ẋ = f(x, u) (``flatnr.bicycle.model``'s
dynamics, its sympy Jacobians lambdified once) is linearised at the reference state and
input (x_r(t_k), u_r(t_k)) from flatness (:class:`flatnr.comparison.baselines.loops.FlatReference`)
and discretised exactly for the zero-order hold of the control period
(``scipy.linalg.expm`` of the augmented matrix), giving e_{k+1} ≈ A_k e_k + B_k Δu_k.
The gains of the time-varying problem min Σ e_kᵀ Q e_k + Δu_kᵀ R Δu_k come from the
backward Riccati recursion

    K_k = (R + B_kᵀ P_{k+1} B_k)⁻¹ B_kᵀ P_{k+1} A_k,
    P_k = Q + A_kᵀ P_{k+1} (A_k - B_k K_k),

started :data:`LOOKAHEAD` beyond the last time needed from the stationary solution there
(``scipy.linalg.solve_discrete_are``). The recursion forgets where it started
exponentially (on the figure eight a start 3 s ahead moves the gain by 3e-5 of itself, 5 s
ahead by 3e-8), so the gains are those of the infinite-horizon time-varying LQR. They are
computed in chunks of :data:`flatnr.comparison.baselines.loops.PATH_CHUNK` as a run
reaches them; a step is then u = u_r(t) - K(t) (x - x_r(t)), with the heading error
wrapped to [-π, π) and the command clipped to the limits (a time off the grid gets its own
recursion).
"""

import numpy as np
import scipy.linalg
import sympy as sp

from ...errors import require_number
from .base import Baseline, gain
from .loops import FlatReference, Samples, clip_inputs, wrap

LOOKAHEAD = 5.0
"""How far beyond the last gain needed the Riccati recursion starts [s]."""

POSITION_WEIGHT = 10000.0
"""Q entries of p_x and p_y [1/m²], chosen by :func:`flatnr.comparison.tuning.tune` (the sweep's
largest, with :data:`STEERING_RATE_WEIGHT`: along q_p / r_ω = 10 the score levels off, it
differs by 0.3 % from q_p = 1000, r_ω = 100)."""
HEADING_WEIGHT = 1.0
"""Q entry of θ [1/rad²]."""
SPEED_WEIGHT = 1.0
"""Q entry of v [s²/m²]."""
STEERING_WEIGHT = 0.1
"""Q entry of δ [1/rad²]."""
ACCELERATION_WEIGHT = 1.0
"""R entry of a [s⁴/m²]."""
STEERING_RATE_WEIGHT = 1000.0
"""R entry of ω_δ [s²/rad²], chosen by :func:`flatnr.comparison.tuning.tune`."""


class LQR(Baseline):
    """Time-varying discrete LQR commanding (a, ω_δ) around the flat reference (module
    docstring).

    Parameters
    ----------
    model, reference, dt, limits
        As :class:`~flatnr.comparison.baselines.base.Baseline` (dt is also the
        discretisation step); the command is clipped to the limits (a steering rate that
        would push δ past its limit is set to 0).
    position_weight, heading_weight, speed_weight, steering_weight : float
        Q = diag(q_p, q_p, q_θ, q_v, q_δ), units 1/m², 1/rad², s²/m², 1/rad².
    acceleration_weight, steering_rate_weight : float
        R = diag(r_a, r_ω), units s⁴/m², s²/rad² (> 0).
    """

    name = "lqr"

    DEFAULTS = {"position_weight": POSITION_WEIGHT, "heading_weight": HEADING_WEIGHT,
                "speed_weight": SPEED_WEIGHT, "steering_weight": STEERING_WEIGHT,
                "acceleration_weight": ACCELERATION_WEIGHT,
                "steering_rate_weight": STEERING_RATE_WEIGHT}

    def setup(self):
        """Check the weights; lambdify the Jacobians."""
        model, gains = self.model, self.gains
        self.flat = FlatReference(model, self.reference)
        q_p = gain("position_weight", gains["position_weight"], "1/m²")
        self.Q = np.diag([q_p, q_p, gain("heading_weight", gains["heading_weight"], "1/rad²"),
                          gain("speed_weight", gains["speed_weight"], "s²/m²"),
                          gain("steering_weight", gains["steering_weight"], "1/rad²")])
        self.R = np.diag([require_number("acceleration_weight", gains["acceleration_weight"],
                                         "give an R weight > 0 [s⁴/m²]"),
                          require_number("steering_rate_weight", gains["steering_rate_weight"],
                                         "give an R weight > 0 [s²/rad²]")])
        arguments = [*model.states, *model.inputs]
        n, m = len(model.states), len(model.inputs)
        dynamics = sp.Matrix(model.dynamics)
        jacobian_x = dynamics.jacobian(model.states)
        jacobian_u = dynamics.jacobian(model.inputs)
        self._jacobian_x = model.numeric.expression(sp.Matrix(list(jacobian_x)), arguments)
        self._jacobian_u = model.numeric.expression(sp.Matrix(list(jacobian_u)), arguments)
        self._n, self._m = n, m
        self._schedule = Samples(self.schedule, self.dt)

    def linearisation(self, times):
        """(x_r, u_r, A_d, B_d) at ``times``: the reference and the zero-order-hold
        discretisation of ∂f/∂x, ∂f/∂u there.

        Parameters
        ----------
        times : float or numpy.ndarray, shape (count,)
            [s].

        Returns
        -------
        x_r, u_r : numpy.ndarray, shapes (5,) and (2,), or (5, count) and (2, count)
        A_d, B_d : numpy.ndarray, shapes (5, 5) and (5, 2), or (count, 5, 5) and (count, 5, 2)
        """
        x_r, u_r = self.flat.at(times)
        values = [*x_r, *u_r]
        n, m = self._n, self._m
        count = np.size(times)
        augmented = np.zeros((count, n + m, n + m))
        augmented[:, :n, :n] = np.moveaxis(np.reshape(self._jacobian_x(*values), (n, n, -1)),
                                           -1, 0)
        augmented[:, :n, n:] = np.moveaxis(np.reshape(self._jacobian_u(*values), (n, m, -1)),
                                           -1, 0)
        discrete = scipy.linalg.expm(augmented * self.dt)
        A, B = discrete[:, :n, :n], discrete[:, :n, n:]
        return (x_r, u_r, A[0], B[0]) if np.ndim(times) == 0 else (x_r, u_r, A, B)

    def schedule(self, times):
        """The gains K at ``times`` (consecutive, dt apart) and the reference there: rows
        x_r (5), u_r (2), K (2 × 5, row-major), from the backward recursion (module
        docstring) started :data:`LOOKAHEAD` after the last of them."""
        n, m, dt = self._n, self._m, self.dt
        tail = round(LOOKAHEAD / dt)
        every = times[0] + dt * np.arange(len(times) + tail)
        x_r, u_r, A, B = self.linearisation(every)
        Q, R = self.Q, self.R
        P = scipy.linalg.solve_discrete_are(A[-1], B[-1], Q, R)
        gains = np.empty((len(every), m, n))
        for k in range(len(every) - 1, -1, -1):
            PB = P @ B[k]
            K = np.linalg.solve(R + B[k].T @ PB, PB.T @ A[k])
            P = Q + A[k].T @ P @ (A[k] - B[k] @ K)
            P = (P + P.T) / 2
            gains[k] = K
        count = len(times)
        return np.vstack([x_r[:, :count], u_r[:, :count], gains[:count].reshape(count, -1).T])

    def gain(self, t):
        """The gain K(t), shape (2, 5), and the reference (x_r, u_r) at ``t`` [s]."""
        index = self._schedule.index(t)
        rows = (self.schedule(np.array([t])) if index is None
                else self._schedule.span(index, index))[:, 0]
        n, m = self._n, self._m
        return rows[n + m:].reshape(m, n), rows[:n], rows[n: n + m]

    def step(self, state, t):
        """(a [m/s²], ω_δ [rad/s]) at the plant ``state`` (p_x, p_y, θ, v, δ) and time ``t``."""
        K, x_r, u_r = self.gain(t)
        error = np.asarray(state, dtype=float) - x_r
        error[2] = wrap(error[2])
        command = clip_inputs(u_r - K @ error, self.limits)
        if self.limits is not None and "delta" in self.limits:
            low, high = self.limits["delta"]
            if (state[4] >= high and command[1] > 0) or (state[4] <= low and command[1] < 0):
                command[1] = 0.0
        return command

