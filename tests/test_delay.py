"""The delay margin of flatnr.delay against P_α, the α T scaling, python-control's Padé loop
and a direct simulation of the delay differential equation of the k = 0 chain."""

import math

import control
import numpy as np
import pytest
import sympy as sp

import flatnr
from flatnr import delay, linear
from flatnr.symbols import T as T_symbol
from flatnr.symbols import alpha as alpha_symbol
from flatnr.symbols import s

CASES = [(0, 5.0, 0.6), (1, 5.0, 0.6), (1, 30.0, 0.8), (3, 40.0, 0.5)]


def _gains(k, alpha, T):
    """K_x, K_u of the NR law on the chain, from eq. (controller) by hand."""
    K = alpha * math.factorial(k + 1) / T ** (k + 1)
    return -K * np.array([[T**i / math.factorial(i) for i in range(k + 1)]]), -alpha


@pytest.mark.parametrize("channel", delay.CHANNELS)
@pytest.mark.parametrize(("k", "alpha", "T"), CASES)
def test_without_delay_the_quasi_polynomial_is_p_alpha(k, alpha, T, channel):
    P, Q = delay.quasi_polynomial(k, alpha, T, channel)
    expected = sp.Poly(linear.p_alpha(1, k).subs({alpha_symbol: alpha, T_symbol: T}), s)
    assert np.allclose(np.polyadd(P, Q), [float(c) for c in expected.all_coeffs()], rtol=1e-12)
    assert len(Q) < len(P)


@pytest.mark.parametrize("channel", delay.CHANNELS)
@pytest.mark.parametrize(("k", "beta"), [(0, 3.0), (1, 7.5), (2, 20.0)])
def test_margin_depends_on_alpha_T_and_scales_with_T(k, beta, channel):
    theta = delay.normalised_delay_margin(k, beta, channel)
    for T in (0.1, 0.6, 2.5):
        assert math.isclose(delay.delay_margin(k, beta / T, T, channel), T * theta,
                            rel_tol=1e-9)
    assert not math.isclose(delay.normalised_delay_margin(k, 1.5 * beta, channel), theta,
                            rel_tol=1e-3)


def _pade_loop(k, alpha, T, tau, channel, order=10):
    """The loop with python-control's Padé approximant of e^{-sτ} in ``channel`` (its input, a
    disturbance added to the delayed signal, leaves the poles alone)."""
    K_x, K_u = _gains(k, alpha, T)
    A, B, _ = linear.trivial_system(1, k)
    states = [f"x[{i}]" for i in range(k + 1)]
    num, den = control.pade(tau, order)
    pade = control.ss(control.tf(num, den), inputs="p_in", outputs="p_out", name="pade")
    if channel == "input":
        chain = control.ss(A, B, np.eye(k + 1), 0, inputs="p_out", outputs=states, name="chain")
        law = control.ss([[K_u]], K_x, [[1.0]], 0, inputs=states, outputs="p_in", name="law")
        systems = [chain, pade, law]
    else:
        chain = control.ss(A, B, np.eye(k + 1), 0, inputs="u", outputs=states, name="chain")
        integrator = control.ss(0, 1, 1, 0, inputs="p_out", outputs="u", name="integrator")
        law = control.ss([], np.zeros((0, k + 2)), np.zeros((1, 0)), np.hstack([K_x, [[K_u]]]),
                         inputs=[*states, "u"], outputs="p_in", name="law")
        systems = [chain, integrator, pade, law]
    return control.interconnect(systems, inputs="p_in", outputs=states)


@pytest.mark.parametrize("channel", delay.CHANNELS)
@pytest.mark.parametrize(("k", "alpha", "T"), CASES)
def test_pade_loop_loses_stability_at_the_margin(k, alpha, T, channel):
    tau = delay.delay_margin(k, alpha, T, channel)
    below = _pade_loop(k, alpha, T, 0.97 * tau, channel).poles()
    above = _pade_loop(k, alpha, T, 1.03 * tau, channel).poles()
    assert below.real.max() < 0 < above.real.max()
    omegas, delays = delay.crossing_delays(k, alpha, T, channel)
    at = _pade_loop(k, alpha, T, tau, channel).poles()
    nearest = at[np.argmin(np.abs(at - 1j * omegas[np.argmin(delays)]))]
    assert abs(nearest.real) < 1e-3 * omegas.max()


def _simulate_k0(alpha, T, tau, channel, t_final, dt):
    """Forward Euler of the k = 0 loop with a delay buffer (history: y = 1, ẏ = u = 0)."""
    lag = round(tau / dt)
    steps = round(t_final / dt)
    y, u = np.ones(steps + 1), np.zeros(steps + 1)
    for n in range(steps):
        old = max(n - lag, 0)
        if channel == "input":
            y[n + 1] = y[n] + dt * u[old]
            u[n + 1] = u[n] + dt * (-(alpha / T) * y[n] - alpha * u[n])
        else:
            y[n + 1] = y[n] + dt * u[n]
            u[n + 1] = u[n] + dt * (-(alpha / T) * (y[old] + T * u[old]))
    return y


@pytest.mark.parametrize("channel", delay.CHANNELS)
def test_simulated_delay_equation_decays_below_and_grows_above_the_margin(channel):
    alpha, T = 5.0, 0.6
    tau = delay.delay_margin(0, alpha, T, channel)
    dt = tau / 2000
    t_final = 60 * tau
    window = round(5 * tau / dt)
    for factor, grows in ((0.9, False), (1.1, True)):
        y = _simulate_k0(alpha, T, factor * tau, channel, t_final, dt)
        early, late = np.abs(y[window:2 * window]).max(), np.abs(y[-window:]).max()
        assert (late > early) == grows


def test_refused_without_stability_at_zero_delay():
    with pytest.raises(flatnr.ParameterError, match="alpha"):
        delay.delay_margin(1, 1.0, 0.6)
    with pytest.raises(flatnr.ParameterError, match="channel"):
        delay.delay_margin(0, 5.0, 0.6, "output")
    with pytest.raises(flatnr.ParameterError, match="T"):
        delay.delay_margin(0, 5.0, -1.0)
