"""The MPC baselines: linear time-varying MPC (OSQP) and nonlinear MPC (CasADi/IPOPT).

Each tracks a line and a circle on the bicycle integrated here by forward Euler at 1e-3 s
between control instants; the QP of one step is checked against the same problem built
independently (finite-difference Jacobians, scipy's expm, the reference in closed form)
and solved in closed form or by SLSQP; NMPC against MPC where the problem is nearly linear.
"""

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
import sympy as sp
from flatnr.baselines.mpc import MPC, exponential
from flatnr.baselines.nmpc import NMPC

import flatnr
from flatnr import comparison

MODEL = flatnr.bicycle.model
WHEELBASE = 2.0
SPEED, RADIUS = 5.0, 10.0
DT, SUBSTEP = 0.02, 1e-3
LIMITS = {"a": (-3.0, 3.0), "omega_delta": (-1.0, 1.0), "delta": (-0.5, 0.5)}
TRACKING_BOUND = 0.01
"""Largest position error [m] allowed over the last second of a 5 s run from 1 m off
(below 0.001 m measured for both; the same loop with the feedback's sign flipped
diverges)."""

LINE = flatnr.Reference.from_expressions([SPEED * flatnr.t, 0 * flatnr.t], name="line")
CIRCLE = flatnr.Reference.from_expressions(
    [RADIUS * sp.cos(SPEED * flatnr.t / RADIUS), RADIUS * sp.sin(SPEED * flatnr.t / RADIUS)],
    name="circle")
CASES = {"line": (LINE, [0.0, 1.0, 0.2, 4.0, 0.0]),
         "circle": (CIRCLE, [RADIUS + 1.0, -0.5, np.pi / 2, 4.0, 0.0])}


def circle_reference(times):
    """The circle's reference state and input in closed form (not through Φ)."""
    times = np.asarray(times, dtype=float)
    ones = np.ones_like(times)
    states = np.array([RADIUS * np.cos(SPEED * times / RADIUS),
                       RADIUS * np.sin(SPEED * times / RADIUS),
                       SPEED * times / RADIUS + np.pi / 2, SPEED * ones,
                       np.arctan(WHEELBASE / RADIUS) * ones])
    return states, np.zeros((2, times.size))


FIELD = MODEL.numeric.field()


def plant_step(state, inputs):
    """The plant over one control period: forward Euler at 1e-3 s of the extended field
    ż = F(z, u̇_d) with z = (state, a) and u̇_d = (ω_δ, ȧ = 0): inputs held (the field for
    scalars, which tests/test_comparison.py holds against ``FIELD``)."""
    field = comparison.plant_field(MODEL)
    z = [*state, inputs[0]]
    for _ in range(round(DT / SUBSTEP)):
        z = [value + SUBSTEP * rate for value, rate in zip(z, field(*z, inputs[1], 0.0),
                                                          strict=True)]
    return np.array(z[:5])


def run(controller, reference, state, duration=5.0):
    """Position errors |r - p| [m] after each control period, and the applied inputs and
    states."""
    state = np.array(state, dtype=float)
    controller.reset(state, 0.0)
    errors, inputs, states = [], [], []
    for i in range(round(duration / DT)):
        u = controller.step(state, i * DT)
        state = plant_step(state, u)
        inputs.append(u)
        states.append(state)
        errors.append(np.hypot(*(state[:2] - reference((i + 1) * DT))))
    return np.array(errors), np.array(inputs), np.array(states)


def check_tracking(controller, reference, state):
    errors, inputs, states = run(controller, reference, state)
    assert errors[-round(1.0 / DT):].max() < TRACKING_BOUND
    for column, name in enumerate(("a", "omega_delta")):
        low, high = LIMITS[name]
        assert np.all((low <= inputs[:, column]) & (inputs[:, column] <= high))
    assert np.abs(inputs[:, 1]).max() == pytest.approx(1.0)  # the steering-rate limit bound
    assert np.abs(states[:, 4]).max() <= LIMITS["delta"][1] + 1e-6


@pytest.mark.parametrize("case", CASES)
def test_mpc_tracks_within_limits(case):
    reference, state = CASES[case]
    check_tracking(MPC(MODEL, reference, dt=DT, limits=LIMITS), reference, state)


@pytest.mark.parametrize("case", CASES)
def test_nmpc_tracks_within_limits(case):
    reference, state = CASES[case]
    check_tracking(NMPC(MODEL, reference, dt=DT, limits=LIMITS), reference, state)


def linearised_problem(state, t, N):
    """The QP's prediction e = F e_0 + G Δu built independently of flatnr.baselines.mpc:
    the circle's reference in closed form, central finite differences of the plant's field,
    scipy's expm for the zero-order hold (the circle's reference inputs are constant, so
    the affine term is zero)."""
    states, inputs = circle_reference(t + DT * np.arange(N + 1))

    def f(x, u):
        return FIELD(*x, u[0], u[1], 0.0)[:5]

    A_list, B_list, h = [], [], 1e-6
    for j in range(N):
        x, u = states[:, j], inputs[:, j]
        jx = np.array([(f(x + h * e, u) - f(x - h * e, u)) / (2 * h) for e in np.eye(5)]).T
        ju = np.array([(f(x, u + h * e) - f(x, u - h * e)) / (2 * h) for e in np.eye(2)]).T
        generator = np.zeros((7, 7))
        generator[:5, :5], generator[:5, 5:] = jx, ju
        transition = scipy.linalg.expm(DT * generator)
        A_list.append(transition[:5, :5])
        B_list.append(transition[:5, 5:])
    e0 = state - states[:, 0]
    F = np.zeros((5 * N, 5))
    G = np.zeros((5 * N, 2 * N))
    propagate, inputs_map = np.eye(5), np.zeros((5, 2 * N))
    for j in range(N):
        propagate = A_list[j] @ propagate
        inputs_map = A_list[j] @ inputs_map
        inputs_map[:, 2 * j: 2 * j + 2] += B_list[j]
        F[5 * j: 5 * j + 5], G[5 * j: 5 * j + 5] = propagate, inputs_map
    return F, G, e0, states, inputs


def cost_matrices(controller):
    weights = [controller.Q] * (controller.N - 1) + [controller.Q_terminal]
    return scipy.linalg.block_diag(*weights), np.kron(np.eye(controller.N), controller.R)


def test_qp_equals_the_unconstrained_closed_form():
    controller = MPC(MODEL, CIRCLE, dt=DT, N=15, Q=(10.0, 10.0, 1.0, 1.0, 0.1))
    t = 1.3
    states, _ = circle_reference([t])
    state = states[:, 0] + [0.2, -0.1, 0.05, -0.3, 0.02]
    F, G, e0, _, reference_inputs = linearised_problem(state, t, controller.N)
    weight, input_weight = cost_matrices(controller)
    expected = -np.linalg.solve(G.T @ weight @ G + input_weight, G.T @ weight @ F @ e0)
    controller.reset(state, t)
    u = controller.step(state, t)
    assert u == pytest.approx(reference_inputs[:, 0] + expected[:2], rel=1e-5, abs=1e-7)
    sequence = controller.solution[5 * (controller.N + 1):]
    assert sequence == pytest.approx(expected, rel=1e-5, abs=1e-7)
    assert np.abs(expected[:2]).max() > 0.1  # the feedback is far from zero


def test_qp_equals_an_independent_constrained_solve():
    limits = {"a": (-0.5, 0.5), "omega_delta": (-0.3, 0.3), "delta": (0.1, 0.25)}
    controller = MPC(MODEL, CIRCLE, dt=DT, N=15, limits=limits, tolerance=1e-7,
                     Q=(10.0, 10.0, 1.0, 1.0, 0.1))
    t = 0.4
    states, _ = circle_reference([t])
    state = states[:, 0] + [0.5, 0.4, -0.1, 0.5, 0.03]
    F, G, e0, reference_states, reference_inputs = linearised_problem(state, t, controller.N)
    weight, input_weight = cost_matrices(controller)
    N = controller.N
    along = reference_inputs[:, :N].T.ravel()
    low = np.tile([limits["a"][0], limits["omega_delta"][0]], N) - along
    high = np.tile([limits["a"][1], limits["omega_delta"][1]], N) - along
    steering = G[4::5]  # δ_j - δ_r,j = (F e0 + G Δu)[δ rows], j = 1 … N
    free = F[4::5] @ e0

    def cost(du):
        e = F @ e0 + G @ du
        return e @ weight @ e + du @ input_weight @ du

    def gradient(du):
        return 2 * G.T @ weight @ (F @ e0 + G @ du) + 2 * input_weight @ du

    delta_r = reference_states[4, 1:]
    constraints = [{"type": "ineq", "fun": lambda du: limits["delta"][1] - delta_r - free
                    - steering @ du, "jac": lambda du: -steering},
                   {"type": "ineq", "fun": lambda du: free + steering @ du + delta_r
                    - limits["delta"][0], "jac": lambda du: steering}]
    result = scipy.optimize.minimize(cost, np.zeros(2 * N), jac=gradient, method="SLSQP",
                                     bounds=list(zip(low, high, strict=True)),
                                     constraints=constraints,
                                     options={"ftol": 1e-14, "maxiter": 1000})
    assert result.success
    controller.reset(state, t)
    u = controller.step(state, t)
    assert u == pytest.approx(reference_inputs[:, 0] + result.x[:2], abs=1e-5)
    inputs = along + result.x
    active_inputs = np.isclose(result.x, low, atol=1e-6) | np.isclose(result.x, high, atol=1e-6)
    delta = delta_r + free + steering @ result.x
    assert active_inputs.any() and np.isclose(delta, limits["delta"][1], atol=1e-6).any()
    assert np.all(inputs[1::2] <= 0.3 + 1e-9)


def test_nmpc_agrees_with_mpc_near_the_reference():
    # Near the reference the NLP is nearly its linearisation: the first inputs agree to a
    # small fraction of the feedback (the QP is exact, IPOPT's tolerance is 1e-8).
    t = 2.0
    states, inputs = circle_reference([t])
    offset = np.array([0.01, -0.005, 0.002, 0.01, 0.001])
    state = states[:, 0] + offset
    weights = dict(N=40, Q=(10.0, 10.0, 1.0, 1.0, 0.1))
    linear = MPC(MODEL, CIRCLE, dt=DT, tolerance=1e-8, **weights)
    nonlinear = NMPC(MODEL, CIRCLE, dt=DT, **weights)
    linear.reset(state, t)
    nonlinear.reset(state, t)
    feedback = linear.step(state, t) - inputs[:, 0]
    difference = nonlinear.step(state, t) - inputs[:, 0] - feedback
    assert np.abs(feedback).min() > 1e-3
    assert np.all(np.abs(difference) < 0.01 * np.abs(feedback))
    # Ten times the offset: the nonlinearity shows, about quadratically.
    state = states[:, 0] + 10 * offset
    linear.reset(state, t)
    nonlinear.reset(state, t)
    larger = np.abs(nonlinear.step(state, t) - linear.step(state, t))
    assert np.all(larger > 5 * np.abs(difference))


def test_the_heading_error_is_wrapped():
    # A heading 2π away from the reference's is the same heading: the same inputs.
    t = 0.7
    states, _ = circle_reference([t])
    state = states[:, 0] + [0.3, 0.1, 0.1, 0.0, 0.0]
    turned = state + [0, 0, 2 * np.pi, 0, 0]
    for controller_class in (MPC, NMPC):
        controller = controller_class(MODEL, CIRCLE, dt=DT, N=10)
        controller.reset(state, t)
        u = controller.step(state, t)
        controller.reset(turned, t)
        assert controller.step(turned, t) == pytest.approx(u, rel=1e-5, abs=1e-8)


def test_the_reference_comes_from_flatness():
    controller = MPC(MODEL, CIRCLE, dt=DT)
    times = np.linspace(0.0, 8.0, 9)  # the heading passes π at t = 3.14 s
    states, inputs = controller.trajectory(times)
    expected_states, expected_inputs = circle_reference(times)
    assert states == pytest.approx(expected_states, abs=1e-12)
    assert inputs == pytest.approx(expected_inputs, abs=1e-12)


def test_exponential_matches_scipy():
    rng = np.random.default_rng(3)
    matrices = rng.normal(size=(6, 7, 7)) * np.array([1e-3, 0.05, 0.3, 1.0, 3.0, 10.0])[:, None,
                                                                                      None]
    expected = np.array([scipy.linalg.expm(m) for m in matrices])
    assert exponential(matrices) == pytest.approx(expected, rel=1e-10, abs=1e-12)


@pytest.mark.parametrize("controller_class", [MPC, NMPC])
@pytest.mark.parametrize(("arguments", "parameter"), [
    ({"limits": {"steer": (-1, 1)}}, "limits"),
    ({"limits": {"a": (1, -1)}}, "limits['a']"),
    ({"limits": {"a": (0, "x")}}, "limits['a']"),
    ({"Q": (1, 1)}, "Q"),
    ({"R": (1, -1)}, "R"),
    ({"N": 0}, "N"),
    ({"dt": -0.02}, "dt"),
])
def test_bad_arguments_are_refused(controller_class, arguments, parameter):
    with pytest.raises(flatnr.ParameterError) as error:
        controller_class(MODEL, CIRCLE, **arguments)
    assert error.value.parameter == parameter


@pytest.mark.parametrize("controller_class", [MPC, NMPC])
def test_a_model_without_the_bicycle_states_is_refused(controller_class):
    with pytest.raises(flatnr.ParameterError, match="bicycle"):
        controller_class(flatnr.unicycle.model, CIRCLE)


def test_a_bad_state_is_refused():
    controller = MPC(MODEL, CIRCLE)
    with pytest.raises(flatnr.ParameterError, match="state"):
        controller.step([0.0, 0.0, 0.0], 0.0)


def lean_mpc():
    """bench/lean_mpc.py, the same QP written apart from flatnr."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "bench" / "lean_mpc.py"
    spec = importlib.util.spec_from_file_location("lean_mpc", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_mpc_step_is_the_lean_same_qp():
    """On the limited lane change the MPC's inputs are those of the lean implementation of
    the same QP (closed-form reference and Jacobians, scipy's expm, the linearisation
    computed before the run): the grid cache and the partial matrix updates change
    nothing."""
    tasks = comparison.tasks
    planned = tasks.get_task("lane-change")
    task = tasks.Task("lane change from 0.5 m off", planned.model, planned.reference, 1.0,
                      tasks.offset_start(planned.model, planned.reference, 0.5), 0.0,
                      planned.limits)
    lean = lean_mpc().LeanMPC(task.reference, 3.0, task.limits, 50)
    ours = comparison.run("mpc", task, limits=True)
    theirs = comparison.run(lean, task, limits=True)
    np.testing.assert_allclose(ours.commands, theirs.commands, rtol=0, atol=1e-9)
    assert np.abs(ours.commands[:-1, 1]).max() == pytest.approx(1.0)  # at the ω_δ limit


def test_solver_outcomes_are_counted():
    """Every solve's outcome is counted; an iteration limit of 1 makes every solve one."""
    reference, state = CASES["circle"]
    for controller_class in (MPC, NMPC):
        controller = controller_class(MODEL, reference, dt=DT, N=10, max_iterations=1)
        run(controller, reference, state, duration=0.1)
        assert controller.outcomes["iteration_limit"] == 5
        assert sum(controller.outcomes.values()) == 5
        controller.reset(state)
        assert sum(controller.outcomes.values()) == 0


def test_rti_equals_mpc_on_the_reference():
    """Started on the reference, the real-time-iteration MPC linearises where the MPC does
    (its roll-out under u_r is the reference): the same first input; its next guess is
    its prediction shifted by one step."""
    from flatnr.baselines.mpc_rti import RealTimeIterationMPC

    t = 0.6
    states, _ = circle_reference([t])
    linear, iterated = (kind(MODEL, CIRCLE, dt=DT, N=20, limits=LIMITS)
                        for kind in (MPC, RealTimeIterationMPC))
    linear.reset(states[:, 0], t)
    iterated.reset(states[:, 0], t)
    assert iterated.step(states[:, 0], t) == pytest.approx(linear.step(states[:, 0], t),
                                                           abs=1e-9)
    predicted = iterated._reference[0] + iterated.solution[: 5 * 21].reshape(21, 5).T
    np.testing.assert_allclose(iterated.guess[0][:, :-1], predicted[:, 1:], atol=1e-12)
