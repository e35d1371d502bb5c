"""Nonlinear MPC of the dynamic bicycle (§IV-B) by multiple shooting, solved by IPOPT.

The baseline "nmpc" of the comparison and its accuracy anchor: at every control instant t,

    min Σ_{j=1}^{N-1} (x_j - x_r(t_j))ᵀ Q (…) + (x_N - x_r(t_N))ᵀ Q_N (…)
        + Σ_{j=0}^{N-1} (u_j - u_r(t_j))ᵀ R (…)
    s.t. x_0 = x(t),  x_{j+1} = RK4_dt(x_j, u_j)  (one classical Runge-Kutta step of the
         model ẋ = f(x, u) with u_j held over the control period dt),
         input limits on every u_j and state limits on every x_j, j >= 1,

with t_j = t + j·dt and the reference state and input x_r, u_r from Φ
(:class:`flatnr.comparison.baselines.predictive.ReferenceTrajectory`): the same cost,
horizon and limits as :class:`flatnr.comparison.baselines.mpc.MPC`, whose QP is this problem's
linearisation about the reference. The model's sympy dynamics are turned into a CasADi
expression once; the NLP (states and inputs of the whole horizon as variables, the
shooting gaps as equality constraints) is built once with ``casadi.nlpsol`` and IPOPT
(exact Hessian, no output) and solved each step from the previous solution shifted by one
step (primal and dual warm start).
"""

import time as clock

import casadi
import numpy as np
import sympy as sp

from ...errors import ParameterError, TrajectoryError, require_number
from .mpc import HORIZON, INPUT_WEIGHTS, STATE_WEIGHTS
from .predictive import Predictive, check_state, wrapped_error

CASADI_FUNCTIONS = {"sin": casadi.sin, "cos": casadi.cos, "tan": casadi.tan,
                    "asin": casadi.asin, "acos": casadi.acos, "atan": casadi.atan,
                    "atan2": casadi.atan2, "sinh": casadi.sinh, "cosh": casadi.cosh,
                    "tanh": casadi.tanh, "exp": casadi.exp, "log": casadi.log,
                    "sqrt": casadi.sqrt, "Abs": casadi.fabs, "pi": np.pi}
"""The functions a model's dynamics may use, by their sympy names, as CasADi functions."""
STATUSES = {"Solve_Succeeded": "solved", "Solved_To_Acceptable_Level": "inaccurate",
            "Maximum_Iterations_Exceeded": "iteration_limit",
            "Infeasible_Problem_Detected": "infeasible"}
"""IPOPT's return status → the outcome counted
(:data:`flatnr.comparison.baselines.predictive.OUTCOMES`; any other status is "failed"). The
iterate of a solved, inaccurate or iteration-limited solve is applied; any other raises
TrajectoryError."""
ACCEPTED = ("solved", "inaccurate", "iteration_limit")
"""The outcomes whose iterate is applied."""


def casadi_field(model):
    """The model's ẋ = f(x, u), parameters substituted, as a ``casadi.Function`` (x, u) -> ẋ.

    Raises
    ------
    ParameterError
        When the dynamics use a function CasADi has not got (see :data:`CASADI_FUNCTIONS`).
    """
    n, m = len(model.states), len(model.inputs)
    dynamics = model.dynamics.xreplace(model.parameter_values)
    function = sp.lambdify([*model.states, *model.inputs], list(dynamics),
                           modules=[CASADI_FUNCTIONS])
    x, u = casadi.SX.sym("x", n), casadi.SX.sym("u", m)
    try:
        field = casadi.vertcat(*function(*casadi.vertsplit(x), *casadi.vertsplit(u)))
    except (NameError, TypeError) as error:
        raise ParameterError("model", f"its dynamics cannot be written in CasADi ({error}); "
                                      f"use the functions of CASADI_FUNCTIONS") from None
    return casadi.Function("field", [x, u], [field])


class NMPC(Predictive):
    """Nonlinear MPC with RK4 multiple shooting and IPOPT (module docstring).

    Parameters
    ----------
    model, reference, dt, limits, N, Q, R, Q_terminal
        As :class:`~flatnr.comparison.baselines.predictive.Predictive` (defaults those of
        :mod:`flatnr.comparison.baselines.mpc`); dt is the shooting interval.
    tolerance : float
        IPOPT's ``tol`` (default 1e-8).
    max_iterations : int
        IPOPT's ``max_iter`` per step (default 100).

    Attributes
    ----------
    status : str
        IPOPT's return status of the last step.
    iterations : int
        IPOPT's iterations in the last step.
    solve_time : float
        Wall-clock time [s] of the last solver call alone.
    states, inputs : numpy.ndarray, shape (n, N+1) and (m, N)
        The last predicted trajectory (heading in the reference's unwrapped frame).
    """

    name = "nmpc"
    solver_name = "IPOPT"

    DEFAULTS = {"N": HORIZON, "Q": STATE_WEIGHTS, "R": INPUT_WEIGHTS, "Q_terminal": None,
                "tolerance": 1e-8, "max_iterations": 100}

    def setup(self):
        """The checks of :class:`~flatnr.comparison.baselines.predictive.Predictive`; the NLP
        built."""
        super().setup()
        self._build(casadi_field(self.model), self.tolerance, self.max_iterations)
        self.status, self.iterations, self.solve_time = None, 0, np.nan
        self._previous = None

    def _build(self, field, tolerance, max_iterations):
        n, m, N, dt = self.n, self.m, self.N, self.dt
        X, U = casadi.SX.sym("X", n, N + 1), casadi.SX.sym("U", m, N)
        x0 = casadi.SX.sym("x0", n)
        X_r, U_r = casadi.SX.sym("X_r", n, N + 1), casadi.SX.sym("U_r", m, N)
        Q, R, Q_N = (casadi.DM(w) for w in (self.Q, self.R, self.Q_terminal))
        cost, gaps = 0, [X[:, 0] - x0]
        for j in range(N):
            x, u = X[:, j], U[:, j]
            k1 = field(x, u)
            k2 = field(x + dt / 2 * k1, u)
            k3 = field(x + dt / 2 * k2, u)
            k4 = field(x + dt * k3, u)
            gaps.append(X[:, j + 1] - (x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)))
            du = U[:, j] - U_r[:, j]
            cost += casadi.bilin(R, du, du)
            e = X[:, j + 1] - X_r[:, j + 1]
            cost += casadi.bilin(Q_N if j == N - 1 else Q, e, e)
        variables = casadi.vertcat(casadi.vec(X), casadi.vec(U))
        parameters = casadi.vertcat(x0, casadi.vec(X_r), casadi.vec(U_r))
        options = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                   "ipopt.tol": tolerance, "ipopt.max_iter": max_iterations,
                   "ipopt.warm_start_init_point": "yes"}
        self.solver = casadi.nlpsol("nmpc", "ipopt", {"x": variables, "p": parameters,
                                                      "f": cost, "g": casadi.vertcat(*gaps)},
                                    options)
        state_low = np.tile(self.state_low, N + 1)
        state_high = np.tile(self.state_high, N + 1)
        state_low[:n], state_high[:n] = -np.inf, np.inf
        self._lbx = np.concatenate([state_low, np.tile(self.input_low, N)])
        self._ubx = np.concatenate([state_high, np.tile(self.input_high, N)])
        self._gaps = n * (N + 1)

    def reset(self, state, t=0.0):
        """Forget the previous solution (the next step starts from the reference) before a
        run from ``state`` at ``t``."""
        super().reset(state, t)
        self._previous = None
        self.status = None

    def step(self, state, t):
        """The inputs (a [m/s²], ω_δ [rad/s]) at ``t`` from the plant's ``state``
        (p_x, p_y [m], θ [rad], v [m/s], δ [rad]).

        Returns
        -------
        numpy.ndarray, shape (2,)
            The first input of the optimal sequence, clipped to the limits (removes IPOPT's
            tolerance only).

        Raises
        ------
        TrajectoryError
            When IPOPT fails (infeasible limits, a restoration failure, …).
        """
        state = check_state(state, self.n)
        t = require_number("t", t, "give the time in seconds", positive=False)
        n, m, N = self.n, self.m, self.N
        states, inputs = self.trajectory(t + self.dt * np.arange(N + 1))
        inputs = inputs[:, :N]
        # The measured heading in the reference's unwrapped frame.
        x0 = states[:, 0] + wrapped_error(state, states[:, 0], self.angle)
        guess, multipliers = self._guess(x0, states, inputs)
        start = clock.perf_counter()
        result = self.solver(x0=guess, p=np.concatenate([x0, states.T.ravel(),
                                                         inputs.T.ravel()]),
                             lbx=self._lbx, ubx=self._ubx, lbg=0, ubg=0, **multipliers)
        self.solve_time = clock.perf_counter() - start
        statistics = self.solver.stats()
        self.status, self.iterations = statistics["return_status"], statistics["iter_count"]
        outcome = STATUSES.get(self.status, "failed")
        self.outcomes[outcome] += 1
        solution = np.array(result["x"]).ravel()
        if outcome not in ACCEPTED or not np.all(np.isfinite(solution)):
            raise TrajectoryError(f"IPOPT: {self.status} at t = {t} s", t, state)
        self.states = solution[: self._gaps].reshape(N + 1, n).T
        self.inputs = solution[self._gaps:].reshape(N, m).T
        self._previous = (solution, np.array(result["lam_x"]).ravel(),
                          np.array(result["lam_g"]).ravel())
        return np.clip(self.inputs[:, 0], self.input_low, self.input_high)

    def _guess(self, x0, states, inputs):
        """The initial point: the previous solution shifted by one step (its heading moved
        by the multiple of 2π that brings it next to ``x0``'s), else the reference."""
        n, m, N = self.n, self.m, self.N
        if self._previous is None:
            guess_states = states.copy()
            guess_states[:, 0] = x0
            return np.concatenate([guess_states.T.ravel(), inputs.T.ravel()]), {}
        solution, lam_x, lam_g = self._previous

        def shift(vector, size, count, offset=0):
            blocks = vector[offset: offset + size * count].reshape(count, size)
            return np.concatenate([blocks[1:], blocks[-1:]]).ravel()

        guess_states = shift(solution, n, N + 1).reshape(N + 1, n)
        if self.angle is not None:
            turns = np.round((x0[self.angle] - guess_states[0, self.angle]) / (2 * np.pi))
            guess_states[:, self.angle] += 2 * np.pi * turns
        guess = np.concatenate([guess_states.ravel(), shift(solution, m, N, self._gaps)])
        lam_x = np.concatenate([shift(lam_x, n, N + 1), shift(lam_x, m, N, self._gaps)])
        return guess, {"lam_x0": lam_x, "lam_g0": shift(lam_g, n, N + 1)}
