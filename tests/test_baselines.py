"""The baseline controllers: each tracks a straight line and a circle on the common plant, never
exceeds its limits, and uses a reference state from flatness that matches closed forms."""

import math

import control
import numpy as np
import pytest
import sympy as sp
from flatnr.baselines.loops import FlatReference
from flatnr.baselines.lqr import LQR
from flatnr.tracking_tasks import Task

import flatnr
from flatnr import baselines, comparison, tracking_tasks

CONTROLLERS = ("nr", "pure-pursuit", "stanley", "lqr")
TIGHT = {"a": (-1.0, 0.5), "omega_delta": (-0.3, 0.3), "delta": (-0.25, 0.25)}
"""Limits tighter than the tasks' own, so that every controller meets them."""


def line_task():
    """r(t) = (5 t, 0) from 0.5 m to the left, heading 0.2 rad off, for 6 s."""
    reference = flatnr.Reference.from_expressions([5 * flatnr.t, sp.Integer(0)], name="line")
    return Task("line", flatnr.bicycle.model, reference, 6.0, (0.0, 0.5, -0.2, 5.0, 0.0), 3.0,
                tracking_tasks.LIMITS)


def circle_task():
    """A circle of 10 m at 5 m/s from 0.5 m to its left, for 8 s."""
    reference = tracking_tasks.circle(10.0, 5.0)
    start = tracking_tasks.offset_start(flatnr.bicycle.model, reference, 0.5)
    return Task("circle", flatnr.bicycle.model, reference, 8.0, start, 4.0,
                tracking_tasks.LIMITS)


BOUNDS = {"line": (0.05, 0.05), "circle": (0.1, 0.1)}
"""(final error, RMS error after the transient) [m] every controller must beat: an offset
of 0.5 m must be mostly removed; a law with its feedback sign flipped leaves metres."""


@pytest.mark.parametrize("name", CONTROLLERS)
@pytest.mark.parametrize("make", [line_task, circle_task], ids=["line", "circle"])
def test_tracks_a_line_and_a_circle(name, make):
    task = make()
    result = comparison.run(name, task)
    assert result.failure is None
    scores = comparison.metrics(result)
    final = math.hypot(*(task.reference(result.t[-1]) - result.states[-1, :2]))
    final_bound, rms_bound = BOUNDS[task.name]
    assert final < final_bound
    assert scores["rms_error"] < rms_bound


@pytest.mark.parametrize("name", CONTROLLERS)
def test_commands_and_plant_stay_inside_the_limits(name):
    task = circle_task()
    task = Task("offset circle", task.model, task.reference, 4.0,
                (3.0, -2.0, 1.0, 3.0, 0.0), 0.0, TIGHT)
    result = comparison.run(name, task, limits=True)
    assert result.failure is None
    for column, key in enumerate(("a", "omega_delta")):
        low, high = TIGHT[key]
        for values in (result.commands[:-1, column], result.inputs[:, column]):
            assert np.all((values >= low - 1e-12) & (values <= high + 1e-12))
    assert np.all(np.abs(result.states[:, 4]) <= 0.25 + 1e-12)
    scores = comparison.metrics(result)
    assert scores["exceeded"] == 0
    assert scores["saturated"] > 0


def test_flat_reference_matches_the_circle_closed_forms():
    radius, speed = 12.0, 4.0
    model = flatnr.bicycle.model.with_parameters(l=2.5)
    times = np.linspace(0.0, 9.0, 7)
    states, inputs = FlatReference(model, tracking_tasks.circle(radius, speed)).at(times)
    omega = speed / radius
    np.testing.assert_allclose(states[0], radius * np.sin(omega * times), atol=1e-12)
    np.testing.assert_allclose(np.unwrap(states[2]), omega * times, atol=1e-12)
    np.testing.assert_allclose(states[3], speed, rtol=1e-12)
    np.testing.assert_allclose(states[4], math.atan(2.5 / radius), rtol=1e-12)
    np.testing.assert_allclose(inputs, 0.0, atol=1e-12)


def bicycle_field(x, u):
    """The bicycle's ẋ = f(x, u) by hand (wheelbase 2 m)."""
    return np.array([x[3] * math.cos(x[2]), x[3] * math.sin(x[2]),
                     x[3] / 2.0 * math.tan(x[4]), u[0], u[1]])


def discretised(x_r, u_r):
    """python-control's zero-order hold (dt = 0.02 s) of the finite-difference Jacobians of
    :func:`bicycle_field` at (x_r, u_r)."""
    h = 1e-6
    A = np.column_stack([(bicycle_field(x_r + h * e, u_r) - bicycle_field(x_r - h * e, u_r))
                         / (2 * h) for e in np.eye(5)])
    B = np.column_stack([(bicycle_field(x_r, u_r + h * e) - bicycle_field(x_r, u_r - h * e))
                         / (2 * h) for e in np.eye(2)])
    discrete = control.c2d(control.ss(A, B, np.eye(5), 0), 0.02, method="zoh")
    return discrete.A, discrete.B


def test_lqr_linearisation_and_gain_against_finite_differences_and_c2d():
    """The linearisation against finite differences and python-control's c2d; the gain
    against a backward Riccati recursion written here over those discretisations for 5 s
    ahead, started from P = Q (the recursion forgets its start: the gain is the
    time-varying one)."""
    model = flatnr.bicycle.model
    reference = tracking_tasks.figure_eight(0.3)
    controller = LQR(model, reference, dt=0.02)
    x_r, u_r, A_d, B_d = controller.linearisation(3.0)
    A, B = discretised(x_r, u_r)
    np.testing.assert_allclose(A_d, A, atol=1e-7)
    np.testing.assert_allclose(B_d, B, atol=1e-7)
    flat = FlatReference(model, reference)
    P, Q, R = controller.Q, controller.Q, controller.R
    for k in range(250, -1, -1):
        A, B = discretised(*flat.at(3.0 + 0.02 * k))
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P = Q + A.T @ P @ (A - B @ K)
    gain, _, _ = controller.gain(3.0)
    np.testing.assert_allclose(gain, K, rtol=1e-6, atol=1e-6)
    frozen, _, _ = control.dlqr(A, B, Q, R)
    assert np.abs(gain - frozen).max() > 1e-3 * np.abs(frozen).max()


def test_lqr_on_a_line_is_the_stationary_lqr():
    """Along a straight line the linearisation does not change: the time-varying gain is
    python-control's dlqr of it."""
    reference = flatnr.Reference.from_expressions([5 * flatnr.t, sp.Integer(0)], name="line")
    controller = LQR(flatnr.bicycle.model, reference, dt=0.02)
    gain, x_r, u_r = controller.gain(1.0)
    expected, _, _ = control.dlqr(*discretised(x_r, u_r), controller.Q, controller.R)
    np.testing.assert_allclose(gain, expected, rtol=1e-5, atol=1e-7)


def test_registry_knows_every_controller_and_refuses_others():
    assert {"nr", "pure-pursuit", "stanley", "lqr"} <= set(baselines.available())
    assert set(comparison.CONTROLLERS) <= set(baselines.BASELINES)
    for name in ("nr", "pure-pursuit", "stanley", "lqr"):
        assert baselines.get(name).name == name
    with pytest.raises(flatnr.ParameterError, match="controller"):
        baselines.get("pid")


@pytest.mark.parametrize("limits", [{"speed": (0, 1)}, {"a": (1.0, -1.0)}, {"a": 3.0}, [1]])
def test_bad_limits_are_refused(limits):
    with pytest.raises(flatnr.ParameterError, match="limits"):
        baselines.get("stanley")(flatnr.bicycle.model, tracking_tasks.circle(), limits=limits)


def test_a_model_without_the_bicycle_states_is_refused(point_mass):
    with pytest.raises(flatnr.ParameterError, match="model"):
        baselines.get("lqr")(point_mass, tracking_tasks.circle())


def test_nr_step_is_the_vector_law_of_the_model():
    """The scalar law of the NR step against ``model.numeric.controls`` (the vectorised
    lambdification of the same law), the reference ahead from ``reference.derivatives``,
    and the integral of ȧ against a hand-written Euler sum with clipping."""
    from flatnr.baselines.nr import NewtonRaphson

    model = flatnr.bicycle.model.with_parameters(l=2.9)
    reference = tracking_tasks.circle(10.0, 5.0)
    limits = {"a": (-0.5, 0.4), "omega_delta": (-0.3, 0.3)}
    controller = NewtonRaphson(model, reference, dt=0.02, limits=limits, alpha=20.0, T=0.5)
    controller.reset(None)
    rng = np.random.default_rng(7)
    acceleration = 0.0
    for step in range(40):
        t = 0.02 * step
        state = np.array([*rng.uniform(-1, 1, 3), rng.uniform(3, 6), rng.uniform(-0.2, 0.2)])
        ahead = reference.derivatives(t + 0.5, 0)[0]
        delta_rate, acceleration_rate = model.numeric.controls(
            "flat", [*state, acceleration], ahead, 20.0, 0.5)
        command = controller.step(state, t)
        assert command.shape == (2,)
        assert command[0] == pytest.approx(np.clip(acceleration, -0.5, 0.4), abs=1e-12)
        assert command[1] == pytest.approx(np.clip(delta_rate, -0.3, 0.3), rel=1e-10,
                                           abs=1e-12)
        acceleration = float(np.clip(acceleration + acceleration_rate * 0.02, -0.5, 0.4))
        assert controller.acceleration == pytest.approx(acceleration, rel=1e-10, abs=1e-12)


def test_pythonrobotics_stanley_law_by_hand():
    """PythonRobotics' law on a course along the x axis: 1 m to its left, heading along it,
    the front axle's offset is -1 m and the law steers right by atan(k/v); the target never
    goes back along the course."""
    from flatnr.comparison.baselines.stanley_pr import steering

    course = np.array([np.arange(0.0, 50.0, 0.1), np.zeros(500), np.zeros(500)])
    delta, index, error = steering((2.9, 1.0), 0.0, 4.0, course, 0, 0.5)
    assert error == pytest.approx(-1.0)
    assert delta == pytest.approx(-math.atan(0.5 / 4.0))
    assert index == 29
    assert steering((2.9, 1.0), 0.0, 4.0, course, 100, 0.5)[1] == 100


def test_pythonrobotics_stanley_scenario():
    """Their example: the course sampled near the way points, the end reached within
    their 100 s near the course length over 30 km/h, the front axle within a metre of the
    course after 5 s."""
    from flatnr.comparison.baselines.stanley_pr import course_samples, scenario

    course = course_samples()
    for point in tracking_tasks.COURSE_POINTS[:-1]:
        assert np.min(np.hypot(course[0] - point[0], course[1] - point[1])) < 0.1
    result = scenario()
    assert result["reached"]
    length = tracking_tasks.stanley_course().length
    assert length / (30 / 3.6) < result["end_time"] < length / (30 / 3.6) + 10
    assert 0 < result["mean_cross_track_error"] < result["max_cross_track_error"] < 1.0
    task = tracking_tasks.get_task("pythonrobotics-stanley")
    assert task.initial[:3] == (0.0, 5.0, math.radians(20.0))
