"""A lean implementation of the linear MPC's QP, written apart from flatnr, and the two timed
side by side in one process on the limited lane change.

The lean controller has the same QP as ``flatnr.baselines.mpc.MPC`` (the same variables,
rows, cost, OSQP settings and warm start) but nothing of flatnr's: the bicycle's reference
state and input in closed form from the reference's derivatives, hand-written Jacobians,
``scipy.linalg.expm`` for the zero-order hold, the whole linearisation computed once
before the run, and each step one slice, one update of every matrix value and bound, and a
solve. It is the oracle of ``tests/test_mpc.py`` (same inputs) and the yardstick of the
MPC's step time.

Run ``python bench/lean_mpc.py`` (with flatnr importable): it prints, as JSON, the mean
step time of both [µs], alternating them ``--repeats`` times over ``--steps`` control
periods, the largest difference of their inputs, the machine's load average and NR's
step for scale.
"""

import argparse
import json
import math
import os

import numpy as np
import osqp
import scipy.linalg
import scipy.sparse as sparse


def bicycle_reference(derivatives, wheelbase):
    """x_r = (p_x, p_y, θ, v, δ) and u_r = (a, ω_δ) in closed form from the rear axle's
    (r, ṙ, r̈, r⃛) (shape (4, 2, count)): θ = atan2(ẏ, ẋ), v = |ṙ|, δ = atan(l κ),
    κ = (ẋ ÿ - ẏ ẍ)/v³, a = v̇, ω_δ = δ̇."""
    (x, y), (dx, dy), (ddx, ddy), (dddx, dddy) = derivatives
    speed = np.hypot(dx, dy)
    cross = dx * ddy - dy * ddx
    curvature = cross / speed**3
    acceleration = (dx * ddx + dy * ddy) / speed
    curvature_rate = ((dx * dddy - dy * dddx) / speed**3
                      - 3 * cross * acceleration / speed**4)
    steering_rate = wheelbase * curvature_rate / (1 + (wheelbase * curvature) ** 2)
    states = np.array([x, y, np.unwrap(np.arctan2(dy, dx)), speed,
                       np.arctan(wheelbase * curvature)])
    return states, np.array([acceleration, steering_rate])


def field(states, inputs, wheelbase):
    """The bicycle's ẋ = f(x, u) for columns of states (5, count) and inputs (2, count)."""
    _, _, theta, v, delta = states
    return np.array([v * np.cos(theta), v * np.sin(theta), v * np.tan(delta) / wheelbase,
                     inputs[0], inputs[1]])


def jacobians(states, wheelbase):
    """∂f/∂x (count, 5, 5) and ∂f/∂u (count, 5, 2) at the columns of ``states``."""
    _, _, theta, v, delta = states
    count = states.shape[1]
    A = np.zeros((count, 5, 5))
    A[:, 0, 2], A[:, 0, 3] = -v * np.sin(theta), np.cos(theta)
    A[:, 1, 2], A[:, 1, 3] = v * np.cos(theta), np.sin(theta)
    A[:, 2, 3] = np.tan(delta) / wheelbase
    A[:, 2, 4] = v / (wheelbase * np.cos(delta) ** 2)
    B = np.zeros((count, 5, 2))
    B[:, 3, 0] = B[:, 4, 1] = 1.0
    return A, B


class LeanMPC:
    """The MPC's QP along a reference known ahead, linearised once for ``steps`` control
    periods of ``dt`` (plus the horizon)."""

    def __init__(self, reference, wheelbase, limits, steps, *, dt=0.02, N=60,
                 Q=(1000.0, 1000.0, 1.0, 1.0, 0.1), R=(1.0, 1.0), tolerance=1e-5,
                 max_iterations=4000):
        self.dt, self.N = dt, N
        times = np.arange(steps + N + 1) * dt
        states, inputs = bicycle_reference(reference.derivatives(times, 3), wheelbase)
        A, B = jacobians(states, wheelbase)
        generator = np.zeros((len(times), 7, 7))
        generator[:, :5, :5], generator[:, :5, 5:] = A, B
        transition = np.array([scipy.linalg.expm(dt * g) for g in generator])
        A_d, B_d = transition[:, :5, :5], transition[:, :5, 5:]
        k1 = field(states, inputs, wheelbase)
        k2 = field(states + dt / 2 * k1, inputs, wheelbase)
        k3 = field(states + dt / 2 * k2, inputs, wheelbase)
        k4 = field(states + dt * k3, inputs, wheelbase)
        rk4 = states + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.states, self.inputs = states, inputs
        self.gaps = (rk4[:, :-1] - states[:, 1:]).T
        # The QP: variables e_0 … e_N, Δu_0 … Δu_{N-1}; rows e_0, the dynamics, the limited
        # inputs, then δ of e_1 … e_N (flatnr's layout).
        self.input_low = np.array(limits["a"][:1] + limits["omega_delta"][:1])
        self.input_high = np.array(limits["a"][1:] + limits["omega_delta"][1:])
        self.delta_limits = limits["delta"]
        offset = 5 * (N + 1)
        self.offset = offset
        # The structural nonzeros of exp(dt [A B; 0 0]) (a path in the Jacobians' graph).
        reach = np.eye(7, dtype=bool)
        reach[:5, :5] |= np.abs(A).max(axis=0) > 0
        reach[:5, 5:] |= np.abs(B).max(axis=0) > 0
        for _ in range(4):
            reach = (reach.astype(int) @ reach.astype(int)) > 0
        self.pattern_x, self.pattern_u = np.nonzero(reach[:5, :5]), np.nonzero(reach[:5, 5:])
        rows, columns, self.slots = list(range(5)), list(range(5)), []
        for j in range(N):
            row = 5 * (j + 1)
            rows += list(range(row, row + 5))
            columns += list(range(row, row + 5))
            for i, c in zip(*self.pattern_x, strict=True):
                self.slots.append(len(rows))
                rows.append(row + i)
                columns.append(5 * j + c)
            for i, c in zip(*self.pattern_u, strict=True):
                self.slots.append(len(rows))
                rows.append(row + i)
                columns.append(offset + 2 * j + c)
        row = offset
        for j in range(N):
            for c in range(2):
                rows.append(row)
                columns.append(offset + 2 * j + c)
                row += 1
        for j in range(1, N + 1):
            rows.append(row)
            columns.append(5 * j + 4)
            row += 1
        self.constraints = row
        order = sparse.csc_matrix((np.arange(1, len(rows) + 1, dtype=float), (rows, columns)),
                                  shape=(row, offset + 2 * N))
        order.sort_indices()
        self.where = np.empty(len(rows), dtype=int)
        self.where[order.data.astype(int) - 1] = np.arange(len(rows))
        self.data = np.ones(len(rows))
        # Every step's matrix values, computed now: -A_j, -B_j at the slots.
        entries = np.hstack([A_d[:, self.pattern_x[0], self.pattern_x[1]],
                             B_d[:, self.pattern_u[0], self.pattern_u[1]]])
        self.entries = -entries
        self.indices, self.indptr = order.indices, order.indptr
        weights = [np.zeros((5, 5))] + [np.diag(Q)] * (N - 1) + [10 * np.diag(Q)] \
            + [np.diag(R)] * N
        P = sparse.triu(sparse.block_diag(weights, format="csc"), format="csc")
        self.solver = osqp.OSQP()
        self.solver.setup(P, np.zeros(offset + 2 * N),
                          sparse.csc_matrix((self.data, self.indices, self.indptr),
                                            shape=order.shape),
                          -np.ones(row), np.ones(row), warm_starting=True, verbose=False,
                          eps_abs=tolerance, eps_rel=tolerance, max_iter=max_iterations,
                          polishing=True, check_termination=25)
        self.slot_positions = self.where[np.array(self.slots)].reshape(N, -1)
        self.solution = np.zeros(offset + 2 * N)

    def reset(self, state, t=0.0):
        """Cold start."""
        self.solution = np.zeros(self.offset + 2 * self.N)
        self.solver.warm_start(x=self.solution, y=np.zeros(self.constraints))

    def step(self, state, t):
        """(a, ω_δ) at the control instant ``t`` = i · dt."""
        i, N = round(t / self.dt), self.N
        self.data[self.slot_positions] = self.entries[i: i + N]
        error = state - self.states[:, i]
        error[2] = (error[2] + math.pi) % (2 * math.pi) - math.pi
        inputs = self.inputs[:, i: i + N]
        delta = self.states[4, i + 1: i + N + 1]
        equality = np.concatenate([error, self.gaps[i: i + N].ravel()])
        low = np.concatenate([equality, (self.input_low[:, None] - inputs).T.ravel(),
                              self.delta_limits[0] - delta])
        high = np.concatenate([equality, (self.input_high[:, None] - inputs).T.ravel(),
                               self.delta_limits[1] - delta])
        self.solver.update(Ax=self.data, l=low, u=high)
        x = self.solution
        errors, moves = x[: self.offset].reshape(-1, 5), x[self.offset:].reshape(-1, 2)
        self.solver.warm_start(x=np.concatenate([errors[1:], errors[-1:], moves[1:],
                                                 moves[-1:]], axis=None))
        result = self.solver.solve(raise_error=False)
        self.solution = np.array(result.x)
        u = self.inputs[:, i] + self.solution[self.offset: self.offset + 2]
        return np.clip(u, self.input_low, self.input_high)


def side_by_side(steps=300, repeats=3):
    """Both controllers on the limited lane change in flatnr's plant loop, alternating;
    the mean step times [µs], the largest input difference, NR's step for scale."""
    from flatnr import comparison
    from flatnr.comparison import tasks

    task = tasks.get_task("lane-change")
    wheelbase = 3.0
    pooled, commands = {"mpc": [], "lean": [], "nr": []}, {}
    for _ in range(repeats):
        for name in pooled:
            controller = (LeanMPC(task.reference, wheelbase, task.limits, steps) if name == "lean"
                          else name)
            result = comparison.run(controller, task, limits=True,
                                    duration=steps * comparison.CONTROL_PERIOD)
            pooled[name].append(result.step_ns)
            commands[name] = result.commands[:-1]
    times = {name: float(np.mean(np.concatenate(parts)) / 1e3) for name, parts in pooled.items()}
    return {"step_us": times, "mpc_over_lean": times["mpc"] / times["lean"],
            "largest_input_difference": float(np.abs(commands["mpc"] - commands["lean"]).max()),
            "load_average": os.getloadavg(), "steps": steps, "repeats": repeats}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=3)
    arguments = parser.parse_args()
    print(json.dumps(side_by_side(arguments.steps, arguments.repeats), indent=1))
