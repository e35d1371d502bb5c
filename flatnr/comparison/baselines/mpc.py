"""Linear time-varying MPC of the dynamic bicycle (§IV-B) along its reference, solved by OSQP.

The baseline "mpc" of the comparison: at every control instant t the model
ẋ = f(x, u) is linearised along the reference state and input x_r(t_j), u_r(t_j),
t_j = t + j·dt (j = 0 … N), which come from flatness: Φ of the model at the reference's
flat flag [r, ṙ, r̈, r⃛] (:class:`ReferenceTrajectory`), not from hand formulas. Each
interval's linearisation is discretised exactly for a zero-order hold of the input,
[A_j B_j; 0 I] = exp(dt [∂f/∂x ∂f/∂u; 0 0]) (:func:`exponential`), and the reference's
own defect under that hold is kept as an affine term,

    e_{j+1} = A_j e_j + B_j Δu_j + c_j,   c_j = RK4_dt(x_r(t_j), u_r(t_j)) - x_r(t_{j+1}),

for e = x - x_r (the heading error wrapped to [-π, π)) and Δu = u - u_r (c_j vanishes when
u_r is constant, as on a line or a circle). This is the first-order expansion, about the
reference, of the RK4 multiple-shooting model of :class:`flatnr.comparison.baselines.nmpc.NMPC`
(up to RK4's O(dt⁵)). The quadratic program

    min Σ_{j=1}^{N-1} e_jᵀ Q e_j + e_Nᵀ Q_N e_N + Σ_{j=0}^{N-1} Δu_jᵀ R Δu_j
    s.t. the dynamics above, e_0 = x(t) - x_r(t), input and state limits at every j,

is set up once (sparse, variables e_0 … e_N, Δu_0 … Δu_{N-1}) and updated each step
(constraint matrix values and bounds only; P and q never change), warm-started from the
previous solution shifted by one step. The steering angle obeys δ̇ = ω_δ, which the
discretisation predicts exactly under the hold, so a δ limit met in the prediction is met
by the plant.
"""

import time as clock

import numpy as np
import osqp
import scipy.sparse as sparse
import sympy as sp

from ...errors import TrajectoryError, require_number
from .loops import Samples
from .predictive import (
    ANGLE,
    Predictive,
    ReferenceTrajectory,
    check_bounds,
    check_state,
    check_weights,
    wrapped_error,
)

HORIZON = 60
"""Default horizon [steps]: 1.2 s at dt = 0.02 s, chosen with :data:`STATE_WEIGHTS` by
:func:`flatnr.comparison.tuning.tune` on the tuning tasks (``flatnr.comparison.GRIDS["mpc"]``):
the shortest horizon whose score is within 1 % of the sweep's best (N = 80 scores 0.2 %
better, N = 40 8 % worse)."""
STATE_WEIGHTS = (1000.0, 1000.0, 1.0, 1.0, 0.1)
"""Default Q for (p_x, p_y, θ, v, δ) [1/m², 1/m², 1/rad², s²/m², 1/rad²]; the position
entries chosen by :func:`flatnr.comparison.tuning.tune` (the sweep's middle value)."""
INPUT_WEIGHTS = (1.0, 1.0)
"""Default R for (a, ω_δ) [s⁴/m², s²/rad²]."""
POLISHING = True
"""OSQP polishes each solution: from the ADMM iterate it guesses the active constraints
and solves that equality-constrained QP, so the applied input is the QP's solution to
~1e-10 rather than to the tolerance (unpolished, the inputs on the limited lane change move
by up to 2e-3 at the tolerance 1e-5; polishing takes about 40 % of a step there)."""
CHECK_TERMINATION = 25
"""OSQP tests its residuals against the tolerance every this many iterations (its
default). Every 5 iterations, the warm-started solves of the limited lane change stop
after ~18 instead of 25 iterations with the same polished inputs, but from a far start
the outcome of some solves changes (one of 300 ends inaccurate on the line from 1 m off);
the default is kept, with which the comparison is recorded."""
STATUSES = {osqp.SolverStatus.OSQP_SOLVED: "solved",
            osqp.SolverStatus.OSQP_SOLVED_INACCURATE: "inaccurate",
            osqp.SolverStatus.OSQP_MAX_ITER_REACHED: "iteration_limit",
            osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE: "infeasible",
            osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE: "infeasible",
            osqp.SolverStatus.OSQP_DUAL_INFEASIBLE: "infeasible",
            osqp.SolverStatus.OSQP_DUAL_INFEASIBLE_INACCURATE: "infeasible"}
"""OSQP's status → the outcome counted (:data:`flatnr.comparison.baselines.predictive.OUTCOMES`;
any other status is "failed"). The iterate of an inaccurate or iteration-limited solve is
applied (and counted); an infeasible or failed one stops the run."""

__all__ = ["ANGLE", "EXPONENTIAL_ORDER", "EXPONENTIAL_SCALE", "HORIZON", "INPUT_WEIGHTS", "MPC",
           "ReferenceTrajectory", "STATE_WEIGHTS", "check_bounds", "check_state",
           "check_weights", "exponential", "wrapped_error"]


EXPONENTIAL_ORDER = 8
"""Terms of the Taylor series of :func:`exponential` after scaling."""
EXPONENTIAL_SCALE = 0.125
"""∞-norm to which :func:`exponential` scales its argument: the series' remainder is then
below 0.125⁹/9! · e^0.125 ≈ 4e-14 (relative)."""


def exponential(matrices):
    """The matrix exponentials of a batch of small matrices, by scaling and squaring.

    The argument is scaled by 2^-s to ∞-norm ≤ :data:`EXPONENTIAL_SCALE`, its Taylor series
    summed to order :data:`EXPONENTIAL_ORDER`, and squared s times (Moler and Van Loan's
    method 3). Written here because ``scipy.linalg.expm`` on a batch of twenty 7 × 7
    matrices costs milliseconds, this tens of microseconds.

    Parameters
    ----------
    matrices : numpy.ndarray, shape (count, size, size)

    Returns
    -------
    numpy.ndarray, shape (count, size, size)
    """
    norm = np.abs(matrices).sum(axis=-1).max()
    squarings = max(0, int(np.ceil(np.log2(norm / EXPONENTIAL_SCALE)))) if norm > 0 else 0
    scaled = matrices / 2.0**squarings
    identity = np.eye(matrices.shape[-1])
    result = identity + scaled / EXPONENTIAL_ORDER
    for order in range(EXPONENTIAL_ORDER - 1, 0, -1):
        result = identity + scaled @ result / order
    for _ in range(squarings):
        result = result @ result
    return result


class MPC(Predictive):
    """Linear time-varying MPC on the bicycle linearised along its reference (module docstring).

    Parameters
    ----------
    model, reference, dt, limits, N, Q, R, Q_terminal
        As :class:`~flatnr.comparison.baselines.predictive.Predictive` (defaults
        :data:`HORIZON`, :data:`STATE_WEIGHTS`, :data:`INPUT_WEIGHTS`, 10·Q).
    tolerance : float
        OSQP's absolute and relative tolerance (default 1e-5; the solution is then polished).
    max_iterations : int
        OSQP's iteration limit per step (default 4000).

    Attributes
    ----------
    status : str
        OSQP's status of the last step.
    solve_time : float
        Wall-clock time [s] of the last ``solve()`` alone.
    solution : numpy.ndarray
        The last QP solution: e_0 … e_N, then Δu_0 … Δu_{N-1}.
    """

    name = "mpc"
    solver_name = "OSQP"

    DEFAULTS = {"N": HORIZON, "Q": STATE_WEIGHTS, "R": INPUT_WEIGHTS, "Q_terminal": None,
                "tolerance": 1e-5, "max_iterations": 4000}

    def setup(self):
        """The checks of :class:`~flatnr.comparison.baselines.predictive.Predictive`; the
        Jacobians lambdified, the QP set up."""
        super().setup()
        model, n, m = self.model, self.n, self.m
        symbols = (*model.states, *model.inputs)
        dynamics = model.dynamics
        jacobian_x, jacobian_u = dynamics.jacobian(model.states), dynamics.jacobian(model.inputs)
        self._field = model.numeric.expression(dynamics, symbols)
        self._jacobian = model.numeric.expression(
            sp.Matrix([*jacobian_x, *jacobian_u]), symbols)
        # The entries of exp(dt [∂f/∂x ∂f/∂u; 0 0]) that can be nonzero: the paths in the
        # graph of the Jacobian's structural nonzeros.
        size = n + m
        reach = np.eye(size, dtype=int)
        reach[:n] |= np.array([[not entry.is_zero for entry in row] for row in
                               (jacobian_x.row_join(jacobian_u)).tolist()], dtype=int)
        for _ in range(int(np.ceil(np.log2(size))) + 1):
            reach = (reach @ reach > 0).astype(int)
        pattern_x, pattern_u = reach[:n, :n] > 0, reach[:n, n:] > 0
        self._setup(pattern_x, pattern_u, self.tolerance, self.max_iterations)
        self._grid = Samples(self.linearisation, self.dt, angle=self.angle)
        self.status = None
        self.solve_time = np.nan

    # --- the QP's structure, set up once -------------------------------------------

    def _setup(self, pattern_x, pattern_u, tolerance, max_iterations):
        n, m, N = self.n, self.m, self.N
        self._input_offset = offset = n * (N + 1)
        variables = offset + m * N
        self._limited_inputs = np.flatnonzero(np.isfinite(self.input_low)
                                              | np.isfinite(self.input_high))
        self._limited_states = np.flatnonzero(np.isfinite(self.state_low)
                                              | np.isfinite(self.state_high))
        # Rows: e_0 = e(t); e_{j+1} - A_j e_j - B_j Δu_j = c_j; the limited Δu_j; the
        # limited e_{j+1}. Entries of A_j and B_j are kept even where they vanish at a point,
        # so that the sparsity pattern never changes.
        entries = [(i, i) for i in range(n)]
        slots_x, slots_u = [], []
        for j in range(N):
            row = n * (j + 1)
            entries += [(row + i, row + i) for i in range(n)]
            for i, c in zip(*np.nonzero(pattern_x), strict=True):
                slots_x.append(len(entries))
                entries.append((row + i, n * j + c))
            for i, c in zip(*np.nonzero(pattern_u), strict=True):
                slots_u.append(len(entries))
                entries.append((row + i, offset + m * j + c))
        row = n * (N + 1)
        for j in range(N):
            for c in self._limited_inputs:
                entries.append((row, offset + m * j + c))
                row += 1
        for j in range(1, N + 1):
            for c in self._limited_states:
                entries.append((row, n * j + c))
                row += 1
        self._constraints = row
        rows, columns = np.array(entries).T
        # Each entry's place in the CSC data array, found by storing 1 … nnz and sorting.
        order = sparse.csc_matrix((np.arange(1, len(entries) + 1, dtype=float),
                                   (rows, columns)), shape=(row, variables))
        order.sort_indices()
        self._position = np.empty(len(entries), dtype=int)
        self._position[order.data.astype(int) - 1] = np.arange(len(entries))
        self._indices, self._indptr, self._shape = order.indices, order.indptr, order.shape
        self._entries_x = np.nonzero(pattern_x)
        self._entries_u = np.nonzero(pattern_u)
        # Where -A_j and -B_j go in the CSC data, in the order of linearisation()'s rows
        # (A's entries then B's) and j.
        slots = np.hstack([np.array(slots_x).reshape(N, -1), np.array(slots_u).reshape(N, -1)])
        self._where = self._position[slots.ravel()]
        weights = [np.zeros((n, n))] + [self.Q] * (N - 1) + [self.Q_terminal] + [self.R] * N
        P = sparse.triu(sparse.block_diag(weights, format="csc"), format="csc")
        self.solver = osqp.OSQP()
        self._data = np.ones(len(entries))
        self.solver.setup(P, np.zeros(variables),
                          sparse.csc_matrix((self._data, self._indices, self._indptr),
                                            shape=self._shape),
                          -np.ones(row), np.ones(row), warm_starting=True, verbose=False,
                          eps_abs=tolerance, eps_rel=tolerance, max_iter=max_iterations,
                          polishing=POLISHING, check_termination=CHECK_TERMINATION)
        self.solution = np.zeros(variables)

    # --- the shared interface --------------------------------------------------------

    def reset(self, state, t=0.0):
        """Forget the previous solution (cold start) before a run from ``state`` at ``t``."""
        super().reset(state, t)
        self.solution = np.zeros(self._input_offset + self.m * self.N)
        self.solver.warm_start(x=self.solution, y=np.zeros(self._constraints))
        self.status = None

    def linearisation(self, times):
        """The QP's data along the reference at ``times`` (each interval one control period):
        the reference, the entries of A_j and B_j the QP uses and the affine term c_j.

        Parameters
        ----------
        times : numpy.ndarray
            Consecutive control instants [s], shape (count,).

        Returns
        -------
        numpy.ndarray, shape (n + m + entries + n, count)
            Rows x_r (n), u_r (m), the structurally nonzero entries of A_j then of B_j
            (row-major), c_j (n).
        """
        N = len(times)
        states, inputs = self.trajectory(np.append(times, times[-1] + self.dt))
        states, following, inputs = states[:, :N], states[:, 1:], inputs[:, :N]
        entries, moved = self.discretised(states, inputs)
        return np.vstack([states, inputs, entries, moved - following])

    def discretised(self, states, inputs):
        """The zero-order-hold discretisation about the columns of ``states`` (n, count)
        and ``inputs`` (m, count): the structurally nonzero entries of A_j then of B_j,
        shape (entries, count), and RK4_dt(x_j, u_j), shape (n, count)."""
        n, m, count = self.n, self.m, states.shape[1]
        jacobian = self._jacobian(*states, *inputs).T
        generator = np.zeros((count, n + m, n + m))
        generator[:, :n, :n] = jacobian[:, : n * n].reshape(count, n, n)
        generator[:, :n, n:] = jacobian[:, n * n:].reshape(count, n, m)
        transition = exponential(self.dt * generator)
        entries_x = transition[:, self._entries_x[0], self._entries_x[1]]
        entries_u = transition[:, self._entries_u[0], n + self._entries_u[1]]
        return np.vstack([entries_x.T, entries_u.T]), self._rk4(states, inputs)

    def matrices(self, entries):
        """A_j (count, n, n) and B_j (count, n, m) from :meth:`discretised`'s entries."""
        n, m, count = self.n, self.m, entries.shape[1]
        A, B = np.zeros((count, n, n)), np.zeros((count, n, m))
        split = len(self._entries_x[0])
        A[:, self._entries_x[0], self._entries_x[1]] = entries[:split].T
        B[:, self._entries_u[0], self._entries_u[1]] = entries[split:].T
        return A, B

    def problem(self, state, t):
        """The QP's data at ``state`` and ``t``: the linearisation and the reference.

        On the grid of control instants (t a multiple of dt) the linearisation is
        :meth:`linearisation`'s, computed once per grid time in chunks and sliced; at another
        t it is computed for that step alone.

        Returns
        -------
        dict
            ``A`` (N, n, n), ``B`` (N, n, m), ``c`` (N, n), ``e0`` (n,), the reference
            ``states`` (n, N+1) and ``inputs`` (m, N+1) at t + j·dt.
        """
        data = self._window(check_state(state, self.n), t)
        A, B = self.matrices(data["entries"])
        return {"A": A, "B": B, "c": data["c"].T, "e0": data["e0"], "states": data["states"],
                "inputs": data["inputs"]}

    def _window(self, state, t):
        """The linearisation's rows for the horizon from ``t``, split."""
        t = require_number("t", t, "give the time in seconds", positive=False)
        n, m, N = self.n, self.m, self.N
        index = self._grid.index(t)
        block = (self.linearisation(t + self.dt * np.arange(N + 1)) if index is None
                 else self._grid.span(index, index + N))
        states = block[:n]
        return {"states": states, "inputs": block[n: n + m], "entries": block[n + m: -n, :N],
                "c": block[-n:, :N], "e0": wrapped_error(state, states[:, 0], self.angle)}

    def step(self, state, t):
        """The inputs (a [m/s²], ω_δ [rad/s]) at ``t`` from the plant's ``state``
        (p_x, p_y [m], θ [rad], v [m/s], δ [rad]).

        Only the constraint matrix's values that differ from the previous step's are sent
        to OSQP (none on a line or a circle, where A_j and B_j are constant).

        Returns
        -------
        numpy.ndarray, shape (2,)
            u_r(t) + Δu_0, clipped to the limits (removes OSQP's tolerance only).

        Raises
        ------
        TrajectoryError
            When OSQP finds the QP infeasible (δ outside its limit with ω_δ unable to bring
            it back in one step, or contradictory limits) or fails.
        """
        state = check_state(state, self.n)
        data = self._window(state, t)
        N = self.N
        values = -data["entries"].T.ravel()
        changed = np.flatnonzero(values != self._data[self._where])
        equality = np.concatenate([data["e0"], data["c"].T.ravel()])
        inputs, states = data["inputs"][:, :N], data["states"][:, 1:]
        low = np.concatenate([equality,
                              (self.input_low[:, None] - inputs)[self._limited_inputs].T.ravel(),
                              (self.state_low[:, None] - states)[self._limited_states].T.ravel()])
        high = np.concatenate([equality,
                               (self.input_high[:, None] - inputs)[self._limited_inputs].T.ravel(),
                               (self.state_high[:, None] - states)[self._limited_states].T.ravel()])
        if changed.size:
            where = self._where[changed]
            self._data[where] = values[changed]
            self.solver.update(Ax=self._data[where], Ax_idx=where, l=low, u=high)
        else:
            self.solver.update(l=low, u=high)
        self.solver.warm_start(x=self._shifted(), y=None)
        return self._solve(state, t, data["inputs"][:, 0])

    def _solve(self, state, t, reference_input):
        """Solve the QP as updated; count its outcome; the clipped first input."""
        start = clock.perf_counter()
        result = self.solver.solve(raise_error=False)
        self.solve_time = clock.perf_counter() - start
        self.status = result.info.status
        outcome = STATUSES.get(result.info.status_val, "failed")
        self.outcomes[outcome] += 1
        if outcome in ("infeasible", "failed") or result.x is None or not np.all(
                np.isfinite(result.x)):
            raise TrajectoryError(f"OSQP: {result.info.status} at t = {t} s", t,
                                  np.asarray(state, dtype=float))
        self.solution = np.array(result.x)
        offset = self._input_offset
        u = reference_input + self.solution[offset: offset + self.m]
        return np.clip(u, self.input_low, self.input_high)

    def _rk4(self, states, inputs):
        """One classical Runge-Kutta step of dt from ``states`` (n, count) with ``inputs``
        held."""
        dt, field = self.dt, self._field
        k1 = field(*states, *inputs)
        k2 = field(*(states + dt / 2 * k1), *inputs)
        k3 = field(*(states + dt / 2 * k2), *inputs)
        k4 = field(*(states + dt * k3), *inputs)
        return states + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    def _shifted(self):
        """The previous solution one step on: the warm start of the next QP."""
        n, m, offset = self.n, self.m, self._input_offset
        x = self.solution
        errors, inputs = x[:offset].reshape(-1, n), x[offset:].reshape(-1, m)
        return np.concatenate([errors[1:], errors[-1:], inputs[1:], inputs[-1:]], axis=None)
