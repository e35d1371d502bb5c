"""Tests of flatnr.chain_limits: the flat chain's accuracy on a sinusoid and its Euler limit.

Expected values come from independent computations: python-control's frequency response
and Euler discretisation (``c2d``) of the NR loop built by :class:`flatnr.LinearNR`, an
ODE integration of the chain, mpmath at high precision, numpy roots of eq. (Palpha) built
here by hand, and the NR law stepped with forward Euler; never from the code under test.
"""

import math

import control
import flatnr.chain_limits as chain_limits
import mpmath
import numpy as np
import pytest
import scipy.integrate
import scipy.optimize
from numpy.testing import assert_allclose

from flatnr import LinearNR, ParameterError, alpha_threshold, trivial_system

DT = 1e-3

# ---------------------------------------------------------------------------
# independent references


def p_alpha_coefficients(k, alpha, T):
    """Eq. (Palpha), m = 1, by hand: s^(k+2) + α (k+1)!/T^(k+1) Σ_i T^i s^i / i!."""
    coefficients = np.zeros(k + 3)
    coefficients[0] = 1.0
    for i in range(k + 2):
        coefficients[k + 2 - i] += alpha * math.factorial(k + 1) / T ** (k + 1) * T**i \
            / math.factorial(i)
    return coefficients


def radius_by_roots(k, alpha, T, dt=DT):
    """max |1 + s dt| over the roots s of P_α: the Euler map's spectral radius."""
    return float(np.abs(1 + dt * np.roots(p_alpha_coefficients(k, alpha, T))).max())


def loop(k, alpha, T):
    """The NR loop on the order-k chain, as python-control systems (input r(t+T))."""
    return LinearNR(*trivial_system(1, k), alpha, T).closed_loop()


def responses(k, alpha, T, omega):
    """|1 - e^{iωT} Y/R_ahead| and |1 - Ŷ/R_ahead| from python-control's frequency response."""
    response = control.frequency_response(loop(k, alpha, T), [omega]).complex[:, 0, 0]
    return abs(1 - np.exp(1j * omega * T) * response[0]), abs(1 - response[1])


def bisect_boundary(k, T, stable, unstable, dt=DT):
    """The α between ``stable`` and ``unstable`` where radius_by_roots crosses 1."""
    assert radius_by_roots(k, stable, T, dt) < 1 < radius_by_roots(k, unstable, T, dt)
    for _ in range(80):
        middle = math.sqrt(stable * unstable)
        stable, unstable = ((middle, unstable) if radius_by_roots(k, middle, T, dt) < 1
                            else (stable, middle))
    return math.sqrt(stable * unstable)


def euler_steps(k, alpha, T, steps, dt=DT):
    """max |[x; u]| after ``steps`` forward-Euler steps of the NR law u' of LinearNR, r = 0."""
    nr = LinearNR(*trivial_system(1, k), alpha, T)
    x, u = np.ones(k + 1), np.ones(1)
    for _ in range(steps):
        x, u = x + dt * (nr.A @ x + nr.B @ u), u + dt * nr.u_dot(x, u, np.zeros(1))
    return float(np.abs(np.r_[x, u]).max())


# ---------------------------------------------------------------------------
# steady errors on a sinusoid


@pytest.mark.parametrize("k, alpha, T, omega", [
    (0, 100.0, 0.02, 2 * np.pi / 50), (0, 3.0, 0.5, 1.0), (0, 2000.0, 0.004, 0.25),
    (1, 30.0, 0.8, 2 * np.pi / 50), (1, 2.0, 0.8, 0.5), (1, 500.0, 0.05, 3.0),
    (2, 20.0, 0.5, 0.3), (3, 50.0, 0.4, 0.2),
])
def test_steady_errors_match_python_control(k, alpha, T, omega):
    assert alpha > alpha_threshold(k, T)
    assert_allclose(chain_limits.steady_errors(k, alpha, T, omega),
                    responses(k, alpha, T, omega), rtol=1e-6)


def test_steady_errors_match_an_integrated_chain():
    """The late amplitude of r - p for p''' = c (r(t+T) - S_T p), r = sin ωt, integrated."""
    k, alpha, T, omega = 1, 6.0, 0.8, 0.7
    gain = alpha * math.factorial(k + 1) / T ** (k + 1)

    def rate(t, y):
        predicted = y[0] + T * y[1] + T**2 / 2 * y[2]
        return [y[1], y[2], gain * (math.sin(omega * (t + T)) - predicted)]

    t = np.linspace(60.0, 60.0 + 4 * np.pi / omega, 4001)
    solution = scipy.integrate.solve_ivp(rate, (0.0, t[-1]), [0.0, 0.0, 0.0], t_eval=t,
                                         method="DOP853", rtol=1e-11, atol=1e-12)
    amplitude = np.abs(np.sin(omega * t) - solution.y[0]).max()
    tracking, _ = chain_limits.steady_errors(k, alpha, T, omega)
    assert amplitude == pytest.approx(tracking, rel=1e-4)


def test_steady_errors_broadcast():
    alphas = np.geomspace(1.0, 1e3, 7)
    tracking, prediction = chain_limits.steady_errors(0, alphas, 0.02, np.array([[0.1], [1.0]]))
    assert tracking.shape == prediction.shape == (2, 7)
    assert_allclose(tracking[1, 3], responses(0, alphas[3], 0.02, 1.0)[0], rtol=1e-6)
    assert isinstance(chain_limits.steady_errors(0, 5.0, 0.02, 0.1)[0], float)


@pytest.mark.parametrize("k, T", [(0, 0.02), (1, 0.8), (2, 0.5)])
def test_leading_order_is_the_small_omega_limit(k, T):
    omega = 1e-2 / T                                   # ωT = 0.01
    alphas = np.array([1.5, 10.0, 1e3]) * chain_limits.cancellation_alpha(k, T)
    exact = np.array([responses(k, a, T, omega) for a in alphas]).T
    assert_allclose(chain_limits.leading_order_errors(k, alphas, T, omega), exact, rtol=3e-2)


@pytest.mark.parametrize("k, T, omega", [(0, 0.02, 2 * np.pi / 50), (1, 0.8, 2 * np.pi / 50),
                                         (1, 0.05, 0.4), (2, 0.3, 0.1)])
def test_accuracy_floor_is_the_predictor_bias(k, T, omega):
    """The α → ∞ limit of 1 - H is 1 - e^{iωT}/S_T(iωT) (mpmath, 50 digits)."""
    with mpmath.workdps(50):
        x = 1j * mpmath.mpf(omega) * mpmath.mpf(T)
        series = sum(x**i / mpmath.factorial(i) for i in range(k + 2))
        bias = float(abs(1 - mpmath.exp(x) / series))
    floor = chain_limits.accuracy_floor(k, T, omega)
    assert floor == pytest.approx(bias, rel=2 * omega * T)     # leading order in ωT
    # python-control at a large finite α: the floor plus the 1/α prediction part
    tracking, prediction = responses(k, 1e5 * chain_limits.cancellation_alpha(k, T), T, omega)
    assert tracking == pytest.approx(bias, rel=1e-3)
    assert prediction < 1e-4 * tracking


@pytest.mark.parametrize("k, T", [(0, 0.02), (0, 0.5), (1, 0.8), (1, 0.1), (2, 0.5)])
def test_cancellation_minimises_the_tracking_error(k, T):
    omega = 1e-2 / T                                   # ωT = 0.01
    threshold = max(alpha_threshold(k, T), 1e-3 / T)
    result = scipy.optimize.minimize_scalar(
        lambda log_alpha: responses(k, math.exp(log_alpha), T, omega)[0],
        bounds=(math.log(1.05 * threshold), math.log(1e3 / T)), method="bounded",
        options={"xatol": 1e-6})
    assert math.exp(result.x) == pytest.approx(chain_limits.cancellation_alpha(k, T), rel=1e-2)


# ---------------------------------------------------------------------------
# the forward-Euler step


@pytest.mark.parametrize("k, alpha, T", [(0, 100.0, 0.02), (0, 1900.0, 0.02), (0, 2100.0, 0.02),
                                         (1, 30.0, 0.8), (1, 2100.0, 0.8), (1, 1.0, 0.8),
                                         (2, 300.0, 0.05), (3, 40.0, 0.5)])
def test_euler_spectral_radius_matches_roots_and_c2d(k, alpha, T):
    radius = chain_limits.euler_spectral_radius(k, alpha, T, DT)
    assert radius == pytest.approx(radius_by_roots(k, alpha, T), rel=1e-9)
    discrete = control.c2d(control.ss(loop(k, alpha, T)), DT, method="euler")
    assert radius == pytest.approx(np.abs(discrete.poles()).max(), rel=1e-9)


@pytest.mark.parametrize("T", [0.0011, 0.002, 0.02, 0.8, 3.0])
def test_euler_limit_closed_forms_of_the_page(T):
    assert chain_limits.euler_limit(0, T, DT) == pytest.approx(4 / (DT * (2 - DT / T)),
                                                               rel=1e-12)
    assert chain_limits.euler_limit(1, T, DT) == pytest.approx(
        4 / (DT * (2 - 2 * DT / T + DT**2 / T**2)), rel=1e-12)


@pytest.mark.parametrize("k", [0, 1, 2, 3])
@pytest.mark.parametrize("T", [0.02, 0.1, 0.8, 3.0])
def test_euler_limit_is_where_the_euler_map_loses_stability(k, T):
    limit = chain_limits.euler_limit(k, T, DT)
    assert limit == pytest.approx(bisect_boundary(k, T, 1.0 / DT, 10.0 / DT), rel=1e-9)
    assert chain_limits.euler_stable_interval(k, T, DT)[1] == pytest.approx(limit, rel=1e-9)
    assert 2 / DT < limit


@pytest.mark.parametrize("k, T, steps", [(0, 0.02, 3000), (1, 0.8, 12000)])
def test_euler_steps_of_the_nr_law_decay_below_and_grow_above_the_limit(k, T, steps):
    limit = chain_limits.euler_limit(k, T, DT)
    assert euler_steps(k, 0.98 * limit, T, steps) < 1e-3
    assert euler_steps(k, 1.02 * limit, T, steps) > 1e3


def test_euler_limit_broadcasts_over_T():
    T = np.geomspace(0.004, 3.0, 5)
    limits = chain_limits.euler_limit(1, T, DT)
    assert limits.shape == (5,)
    assert_allclose(limits, [chain_limits.euler_limit(1, float(h), DT) for h in T], rtol=0)


@pytest.mark.parametrize("k, T", [(1, 0.002), (1, 0.004), (1, 0.02), (1, 0.8), (2, 0.004),
                                  (2, 0.8), (3, 0.02), (3, 3.0)])
def test_euler_stable_interval_lower_end(k, T):
    low, high = chain_limits.euler_stable_interval(k, T, DT)
    threshold = alpha_threshold(k, T)
    assert low >= threshold
    # the roots' bisection, started inside the interval and below the threshold
    assert low == pytest.approx(bisect_boundary(k, T, math.sqrt(low * high), 0.5 * threshold),
                                rel=1e-8)
    for alpha in np.geomspace(low, high, 9)[1:-1]:
        assert radius_by_roots(k, alpha, T) < 1


@pytest.mark.parametrize("T", [0.0011, 0.02, 3.0])
def test_euler_stable_interval_of_the_first_order_chain_starts_at_zero(T):
    low, high = chain_limits.euler_stable_interval(0, T, DT)
    assert low == 0.0
    for alpha in np.geomspace(1e-6, 0.999 * high, 25):
        assert radius_by_roots(0, alpha, T) < 1


@pytest.mark.parametrize("k, T", [(1, 0.0011), (2, 0.002), (3, 0.004)])
def test_euler_stable_interval_raises_when_no_alpha_is_stable(k, T):
    alphas = np.geomspace(1e-3, 1e5, 400)
    assert all(radius_by_roots(k, alpha, T) > 1 for alpha in alphas)
    with pytest.raises(ParameterError, match="unstable for every alpha"):
        chain_limits.euler_stable_interval(k, T, DT)


# ---------------------------------------------------------------------------
# bad arguments


@pytest.mark.parametrize("call, parameter", [
    (lambda: chain_limits.steady_errors(-1, 1.0, 0.1, 1.0), "k"),
    (lambda: chain_limits.steady_errors(1.0, 1.0, 0.1, 1.0), "k"),
    (lambda: chain_limits.steady_errors(True, 1.0, 0.1, 1.0), "k"),
    (lambda: chain_limits.steady_errors(0, [1.0, 0.0], 0.1, 1.0), "alpha"),
    (lambda: chain_limits.steady_errors(0, 1.0, -0.1, 1.0), "T"),
    (lambda: chain_limits.steady_errors(0, 1.0, 0.1, math.nan), "omega"),
    (lambda: chain_limits.leading_order_errors(0, "fast", 0.1, 1.0), "alpha"),
    (lambda: chain_limits.accuracy_floor(0, 0.1, []), "omega"),
    (lambda: chain_limits.cancellation_alpha(0, math.inf), "T"),
    (lambda: chain_limits.euler_limit(0, 0.02, 0.0), "dt"),
    (lambda: chain_limits.euler_limit(0, [0.02, 1e-3], 1e-3), "dt"),
    (lambda: chain_limits.euler_spectral_radius(0, [1.0, 2.0], 0.02, DT), "alpha"),
    (lambda: chain_limits.euler_spectral_radius(0, 1.0, 0.02, 0.05), "dt"),
    (lambda: chain_limits.euler_stable_interval(1, [0.8, 0.9], DT), "T"),
])
def test_bad_arguments_raise_parameter_error(call, parameter):
    with pytest.raises(ParameterError) as raised:
        call()
    assert raised.value.parameter == parameter
