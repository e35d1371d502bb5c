"""Tests of flatnr.tracking_error: the steady-state error of the linear NR loop on the flat chain.

The oracles are independent of the module: python-control's own evaluation and time
simulation of ``LinearNR(...).closed_loop()`` (an interconnection of the plant and the
NR controller, built apart from the augmented matrix the module uses), the transfer
functions of the k = 0 and k = 1 loops written by hand and expanded by sympy, a Cauchy
integral for the Taylor coefficients, the references' own lambdified expressions, and the
nonlinear vehicle simulations of :func:`flatnr.simulate`.
"""

import math

import control
import numpy as np
import pytest
import sympy as sp
from flatnr.references import t as time_symbol

import flatnr
from flatnr import tracking_error

LOOPS = [(0, 100.0, 0.02), (1, 30.0, 0.8), (0, 5.0, 0.5), (2, 30.0, 0.8)]
"""(k, alpha, T): the paper's unicycle and bicycle loops, a slow k = 0 loop, a k = 2 loop."""


def python_control_loop(k, alpha, T, dt=None):
    """The closed loop from r(t+T) to y as a python-control system (forward Euler with dt)."""
    loop = flatnr.LinearNR(*flatnr.trivial_system(1, k), alpha, T).closed_loop()
    A, B, C = loop.A, loop.B, loop.C[:1]
    if dt is None:
        return control.ss(A, B, C, 0)
    return control.ss(np.eye(len(A)) + dt * A, dt * B, C, 0, dt)


def evaluate(system, point, dt=None):
    """G(point) of the SISO ``system`` by python-control; at e^{point dt} for a discrete one."""
    return complex(np.squeeze(system(point if dt is None else np.exp(point * dt))))


def transfer_by_hand(k, alpha, T):
    """H(s) for k = 0, 1 from the loop written out: y^(k+1) = ν,
    ν' = c (r(t+T) - Σ_{i<=k+1} T^i y^(i) / i!), c = α (k+1)! / T^(k+1)."""
    s = sp.Symbol("s")
    alpha, T = sp.Rational(alpha), sp.Rational(T)
    c = alpha * math.factorial(k + 1) / T ** (k + 1)
    predictor = sum(T**i * s**i / sp.factorial(i) for i in range(k + 2))
    return s, 1 - c * sp.exp(s * T) / (s ** (k + 2) + c * predictor)


def custom_reference():
    """A ramp-squared plus a growing sinusoid, and a growing spiral-like component."""
    t = time_symbol
    return flatnr.Reference.from_expressions(
        [sp.Rational(1, 100) * t**2 + t * sp.sin(sp.Rational(3, 10) * t) + 2,
         sp.exp(sp.Rational(1, 50) * t) * sp.cos(t) + sp.cosh(sp.Rational(1, 100) * t)],
        name="custom")


# ---------------------------------------------------------------------------
# the reference as exponential terms


@pytest.mark.parametrize("reference", [flatnr.sine(), flatnr.spiral(), custom_reference()],
                         ids=lambda r: r.name)
def test_terms_rebuild_the_reference(reference):
    terms = tracking_error.exponential_terms(reference)
    times = np.linspace(0.0, 100.0, 41)
    rebuilt = np.zeros((reference.m, len(times)), dtype=complex)
    for term in terms:
        rebuilt[term.component] += term.coefficient * times**term.power * np.exp(
            term.exponent * times)
    np.testing.assert_allclose(rebuilt.real, reference(times), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rebuilt.imag, 0.0, atol=1e-12)


def test_terms_of_the_sine():
    # t/5 is one ramp term; 10 sin(ω t) = -5i e^{iωt} + 5i e^{-iωt}, ω = 2π/50
    omega = 2 * math.pi / 50
    terms = {(term.component, term.power, round(term.exponent.imag, 12)): term.coefficient
             for term in tracking_error.exponential_terms(flatnr.sine())}
    assert set(terms) == {(0, 1, 0.0), (1, 0, round(omega, 12)), (1, 0, round(-omega, 12))}
    assert terms[0, 1, 0.0] == pytest.approx(0.2)
    assert terms[1, 0, round(omega, 12)] == pytest.approx(-5j)


def test_terms_of_the_spiral():
    # r1 + i r2 = e^{λ s'} with s' = 284 - t, λ = 0.0125 + 0.25 i: exponents -λ and its conjugate
    exponents = {term.exponent for term in tracking_error.exponential_terms(flatnr.spiral())}
    assert {complex(round(e.real, 12), round(e.imag, 12)) for e in exponents} == {
        -0.0125 - 0.25j, -0.0125 + 0.25j}


@pytest.mark.parametrize("expressions", [[time_symbol**sp.Rational(1, 2), 0],
                                         [sp.sin(time_symbol**2), 0],
                                         [1 / (1 + time_symbol), 0]])
def test_terms_reject_other_references(expressions):
    reference = flatnr.Reference.from_expressions(expressions)
    with pytest.raises(flatnr.ParameterError, match="reference"):
        tracking_error.exponential_terms(reference)


def test_terms_need_expressions():
    reference = flatnr.Reference.from_callable(lambda t, order: np.zeros((order + 1, 2)), 2)
    with pytest.raises(flatnr.ParameterError, match="from_expressions"):
        tracking_error.exponential_terms(reference)
    with pytest.raises(flatnr.ParameterError, match="Reference"):
        tracking_error.exponential_terms("sine")


# ---------------------------------------------------------------------------
# the error transfer function and its Taylor coefficients


@pytest.mark.parametrize(("k", "alpha", "T"), LOOPS)
@pytest.mark.parametrize("dt", [None, 1e-3])
def test_error_transfer_matches_python_control(k, alpha, T, dt):
    points = np.array([0.1j, 2j, -0.0125 - 0.25j, 0.3 + 1j, 5.0])
    system = python_control_loop(k, alpha, T, dt)
    G = np.array([evaluate(system, p, dt) for p in points])
    expected = 1 - np.exp(points * T) * G
    np.testing.assert_allclose(tracking_error.error_transfer(points, k, alpha, T, dt), expected,
                               rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize(("k", "alpha", "T"), [(0, 100.0, 0.02), (1, 30.0, 0.8), (0, 5.0, 0.5)])
@pytest.mark.parametrize("point", [0.0, 0.25j, -0.0125 + 0.25j])
def test_coefficients_match_sympy(k, alpha, T, point):
    s, H = transfer_by_hand(k, alpha, T)
    expected = [complex(sp.N(H.diff(s, i).subs(s, sp.nsimplify(point)) / sp.factorial(i), 30))
                for i in range(5)]
    computed = tracking_error.error_transfer_coefficients(point, 4, k, alpha, T)
    scale = max(abs(c) for c in expected)
    np.testing.assert_allclose(computed, expected, rtol=1e-7, atol=1e-10 * scale)


@pytest.mark.parametrize(("k", "alpha", "T"), LOOPS)
@pytest.mark.parametrize("dt", [None, 1e-3])
def test_coefficients_match_a_cauchy_integral(k, alpha, T, dt):
    # H^(i)(λ)/i! = (1/N) Σ_j H(λ + ρ e^{iφ_j}) ρ^{-i} e^{-i i φ_j}, H from python-control
    system = python_control_loop(k, alpha, T, dt)
    point, radius, count = -0.0125 + 0.25j, 0.2, 64
    angles = 2 * np.pi * np.arange(count) / count
    circle = point + radius * np.exp(1j * angles)
    values = np.array([1 - np.exp(c * T) * evaluate(system, c, dt) for c in circle])
    expected = [np.mean(values * np.exp(-1j * i * angles)) / radius**i for i in range(4)]
    computed = tracking_error.error_transfer_coefficients(point, 3, k, alpha, T, dt)
    scale = max(abs(c) for c in expected)
    np.testing.assert_allclose(computed, expected, rtol=1e-6, atol=1e-9 * scale)


def test_the_paper_loops_at_zero():
    # the unicycle's α T = 2 cancels h2 = (T/α)(1 - αT/2); k = 1 gives h3 = T²/(2α) - T³/6
    unicycle = tracking_error.error_transfer_coefficients(0.0, 3, 0, 100.0, 0.02)
    np.testing.assert_allclose(unicycle, [0, 0, 0, -0.02**3 / 6], atol=1e-18)
    bicycle = tracking_error.error_transfer_coefficients(0.0, 3, 1, 30.0, 0.8)
    np.testing.assert_allclose(bicycle, [0, 0, 0, 0.8**2 / 60 - 0.8**3 / 6], atol=1e-15)


# ---------------------------------------------------------------------------
# the steady-state error against time simulations


@pytest.mark.parametrize(("k", "alpha", "T"), LOOPS[1:])
@pytest.mark.parametrize("reference", [flatnr.sine(), flatnr.spiral(), custom_reference()],
                         ids=lambda r: r.name)
def test_steady_state_matches_forced_response(k, alpha, T, reference):
    # every loop's transient has decayed by e^{-25} or more at 30 s
    step, t_final = 1e-3, 40.0
    times = np.arange(0.0, t_final + step / 2, step)
    system = python_control_loop(k, alpha, T)
    r_ahead = reference(times + T)
    y = np.array([control.forced_response(system, times, r_ahead[c]).outputs
                  for c in range(reference.m)])
    late = times >= 30.0
    simulated = (reference(times) - y)[:, late]
    predicted = tracking_error.steady_state_error(reference, times, k, alpha, T)[:, late]
    assert np.abs(simulated).max() > 1e-5                       # a non-trivial error
    # forced_response holds r(t+T) linear between samples: an input error <= step²/8 |r''|
    hold = step**2 / 8 * np.abs(reference.derivatives(times + T, 2)[2]).max()
    np.testing.assert_allclose(predicted, simulated, atol=1e-4 * np.abs(simulated).max() + hold)


@pytest.mark.parametrize(("k", "alpha", "T"), LOOPS[:2])
@pytest.mark.parametrize("reference", [flatnr.sine(), flatnr.spiral()], ids=lambda r: r.name)
def test_steady_state_matches_the_euler_recursion(k, alpha, T, reference):
    dt = 1e-3
    times = np.arange(round(40.0 / dt) + 1) * dt
    system = python_control_loop(k, alpha, T, dt)
    r_ahead = reference(times + T)
    y = np.array([control.forced_response(system, times, r_ahead[c]).outputs
                  for c in range(reference.m)])
    late = times >= 20.0
    simulated = (reference(times) - y)[:, late]
    predicted = tracking_error.steady_state_error(reference, times, k, alpha, T, dt)[:, late]
    continuous = tracking_error.steady_state_error(reference, times, k, alpha, T)[:, late]
    assert np.abs(predicted - continuous).max() > 1e-3 * np.abs(simulated).max()  # dt matters
    np.testing.assert_allclose(predicted, simulated, atol=1e-6 * np.abs(simulated).max())


def test_predicted_error_is_the_norm():
    times = np.linspace(20.0, 30.0, 11)
    vector = tracking_error.steady_state_error(flatnr.spiral(), times, 1, 30.0, 0.8)
    np.testing.assert_allclose(tracking_error.predicted_error(flatnr.spiral(), times, 1, 30.0,
                                                              0.8),
                               np.hypot(*vector), rtol=1e-14)


def test_the_bicycle_euler_run_on_the_spiral():
    # stated tolerance: after 20 s the Euler run is the Euler-discretised chain to 1 %
    run = flatnr.simulate("bicycle", "spiral", 30.0, 0.8, t_final=40.0)
    late = run.t >= 20.0
    predicted = tracking_error.predicted_error(run.reference, run.t[late], 1, 30.0, 0.8, run.dt)
    np.testing.assert_allclose(run.error[late], predicted, rtol=1e-2)


def test_the_accurate_bicycle_run_on_the_sine():
    # stated tolerance: after 20 s the accurate run is the continuous chain to 1e-4 of its max
    run = flatnr.simulate("bicycle", "sine", 30.0, 0.8, t_final=40.0, method="accurate")
    late = run.t >= 20.0
    predicted = tracking_error.predicted_error(run.reference, run.t[late], 1, 30.0, 0.8)
    np.testing.assert_allclose(run.error[late], predicted, atol=1e-4 * predicted.max())


# ---------------------------------------------------------------------------
# bad arguments


@pytest.mark.parametrize(("arguments", "parameter"), [
    ({"k": -1}, "k"), ({"k": 1.5}, "k"), ({"alpha": 0.0}, "alpha"), ({"T": -1.0}, "T"),
    ({"dt": 0.0}, "dt"), ({"dt": 0.05}, "dt"),                    # Euler makes it unstable
    ({"k": 1, "alpha": 0.1}, "alpha"),                            # below the α threshold
    ({"k": 4}, "alpha"),                                          # no α stabilises k = 4
])
def test_bad_loop_arguments(arguments, parameter):
    values = {"k": 0, "alpha": 100.0, "T": 0.02, "dt": None} | arguments
    with pytest.raises(flatnr.ParameterError) as caught:
        tracking_error.error_transfer(0.1j, **values)
    assert caught.value.parameter == parameter
    with pytest.raises(flatnr.ParameterError):
        tracking_error.steady_state_error(flatnr.sine(), [1.0], **values)


def test_bad_points_and_times():
    with pytest.raises(flatnr.ParameterError) as caught:
        tracking_error.error_transfer(np.inf, 0, 100.0, 0.02)
    assert caught.value.parameter == "s"
    with pytest.raises(flatnr.ParameterError, match="order"):
        tracking_error.error_transfer_coefficients(0.0, -1, 0, 100.0, 0.02)
    with pytest.raises(flatnr.ParameterError, match="times"):
        tracking_error.steady_state_error(flatnr.sine(), [[1.0]], 0, 100.0, 0.02)


def test_a_reference_faster_than_the_loop():
    fast = flatnr.Reference.from_expressions([sp.exp(-100 * time_symbol), 0])
    with pytest.raises(flatnr.ParameterError, match="slowest pole"):
        tracking_error.steady_state_error(fast, [1.0], 1, 30.0, 0.8)
