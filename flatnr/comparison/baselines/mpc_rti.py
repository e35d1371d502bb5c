"""Linear time-varying MPC linearised about its own previous prediction (real-time-iteration
style), solved by OSQP: the baseline "mpc-rti".

:class:`flatnr.comparison.baselines.mpc.MPC` linearises the bicycle about the reference, which is
accurate only near it: from the paper's starts, tens of metres away, its prediction is
wrong and it ends far off. An expert's LTV-MPC linearises about the trajectory it expects
to follow instead: the previous step's predicted states and inputs shifted by one step
(the last state carried one RK4 step further with the last input held), and at the first
step of a run the RK4 roll-out of the measured state under the reference's inputs. About
that guess (x̄_j, ū_j),

    e_{j+1} = A_j e_j + B_j Δu_j + c_j,
    c_j = RK4_dt(x̄_j, ū_j) - x_r(t_{j+1}) - A_j (x̄_j - x_r(t_j)) - B_j (ū_j - u_r(t_j)),

with [A_j B_j; 0 I] = exp(dt [∂f/∂x ∂f/∂u; 0 0]) at (x̄_j, ū_j): the one QP per step of a
real-time iteration of the RK4 multiple-shooting problem of
:class:`flatnr.comparison.baselines.nmpc.NMPC` (Diehl et al. 2005), with MPC's cost, variables,
limits, solver settings and warm start. The linearisation moves with the guess, so it is
computed every step (the constraint matrix changes every step).
"""

import numpy as np

from .mpc import MPC


class RealTimeIterationMPC(MPC):
    """LTV-MPC about the shifted previous prediction (module docstring).

    Parameters
    ----------
    model, reference, dt, limits, N, Q, R, Q_terminal, tolerance, max_iterations
        As :class:`flatnr.comparison.baselines.mpc.MPC` (the same defaults).

    Attributes
    ----------
    guess : tuple of numpy.ndarray or None
        The states (n, N+1) and inputs (m, N) the next step linearises about (None before
        the first step).
    """

    name = "mpc-rti"

    def reset(self, state, t=0.0):
        """Cold start; the next step linearises about the roll-out from ``state``."""
        super().reset(state, t)
        self.guess = None

    def _window(self, state, t):
        data = super()._window(state, t)
        states, inputs = data["states"], data["inputs"][:, : self.N]
        if self.guess is None:
            measured = states[:, 0] + data["e0"]
            guess_states = [measured]
            for j in range(self.N):
                guess_states.append(self._rk4(guess_states[-1][:, None],
                                              inputs[:, j: j + 1])[:, 0])
            self.guess = np.array(guess_states).T, inputs.copy()
        guess_states, guess_inputs = self.guess
        if self.angle is not None:
            turns = np.round((states[self.angle, 0] - guess_states[self.angle, 0]) / (2 * np.pi))
            guess_states = guess_states.copy()
            guess_states[self.angle] += 2 * np.pi * turns
        entries, moved = self.discretised(guess_states[:, :-1], guess_inputs)
        A, B = self.matrices(entries)
        offset_states = guess_states[:, :-1] - states[:, :-1]
        offset_inputs = guess_inputs - inputs
        c = (moved - states[:, 1:] - np.einsum("jab,bj->aj", A, offset_states)
             - np.einsum("jab,bj->aj", B, offset_inputs))
        data["entries"], data["c"] = entries, c
        self._reference = states, data["inputs"]
        return data

    def step(self, state, t):
        """The inputs (a [m/s²], ω_δ [rad/s]) at ``t`` from the plant's ``state``, as
        :meth:`flatnr.comparison.baselines.mpc.MPC.step`; the prediction is kept as the next guess.

        Returns
        -------
        numpy.ndarray, shape (2,)
        """
        command = super().step(state, t)
        n, m, N, offset = self.n, self.m, self.N, self._input_offset
        states, inputs = self._reference
        predicted = states + self.solution[:offset].reshape(N + 1, n).T
        moves = inputs[:, :N] + self.solution[offset:].reshape(N, m).T
        last = self._rk4(predicted[:, -1:], moves[:, -1:])
        self.guess = (np.hstack([predicted[:, 1:], last]),
                      np.hstack([moves[:, 1:], moves[:, -1:]]))
        return command

