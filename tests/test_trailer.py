"""The unicycle with an on-axle trailer of flatnr.trailer against independent oracles: the
dynamics along polynomial flat-output trajectories differentiated by sympy in t, a Φ written
here from the hitch geometry, and the linear chains' frequency responses."""

import math

import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose

import flatnr
from flatnr import ParameterError, trailer
from flatnr.symbols import flat_output_derivative

D = 1.0
A, OMEGA = 3.0, 1.0 / 3.0
CIRCLE = flatnr.Reference.from_expressions([A * sp.cos(OMEGA * flatnr.t),
                                            A * sp.sin(OMEGA * flatnr.t)])
START = dict(x0=4.0, y0=1.0, theta0=math.pi / 2, theta10=math.pi / 2, v10=1.0, v1dot0=0.0)


def _trajectory(seed):
    """A flat output y(t) with random polynomial components, moving forward at t = 0."""
    rng = np.random.default_rng(seed)
    t = sp.Symbol("t")
    return t, [sum(sp.Float(c) * t**i for i, c in enumerate(rng.uniform(-1, 1, 5)))
               + (1 + i) * t for i in range(2)]


def _along(expression, t, outputs):
    """``expression`` of the y_i^(j) along the flat output ``outputs`` (functions of t)."""
    symbols = {s for s in expression.free_symbols if s.name.startswith("y_")}
    values = {}
    for symbol in symbols:
        for i, output in enumerate(outputs):
            for j in range(6):
                if flat_output_derivative(i + 1, j) == symbol:
                    values[symbol] = sp.diff(output, t, j)
    return expression.xreplace(values)


@pytest.mark.parametrize("seed", range(4))
def test_phi_satisfies_the_dynamics_along_trajectories(seed):
    """x(t) = Φ(y(t), …) and u(t) = Φ(…): sympy's d/dt x(t) equals f(x(t), u(t))."""
    model = trailer.model
    t, outputs = _trajectory(seed)
    along = {s: _along(model.parametrisation[s], t, outputs)
             for s in model.states + model.inputs}
    flow = model.dynamics.xreplace(along).subs(trailer.d, D)
    for row, state in enumerate(model.states):
        rate = sp.diff(along[state], t).subs(trailer.d, D)
        for time in (0.0, 0.1, 0.2):
            assert abs(float((rate - flow[row]).subs(t, time))) < 1e-9


def _geometric_phi(w):
    """Φ from the hitch geometry: the trailer moves along its heading θ₁ at v₁, turns at
    κ₁ v₁ (κ₁ its path's curvature), the tractor's axle is d ahead along θ₁ and
    tan(θ - θ₁) = d κ₁ (from θ̇₁ = (v/d) sin(θ - θ₁) and v₁ = v cos(θ - θ₁))."""
    y1, y2, d1, d2, dd1, dd2 = w
    theta_1, speed = np.arctan2(d2, d1), np.hypot(d1, d2)
    curvature = (d1 * dd2 - d2 * dd1) / speed**3
    return np.array([y1 + D * np.cos(theta_1), y2 + D * np.sin(theta_1),
                     theta_1 + np.arctan(D * curvature), theta_1, speed,
                     (d1 * dd1 + d2 * dd2) / speed])


def test_derived_phi_is_the_hitch_geometry():
    model = trailer.model
    assert [c.name for c in model.chain.w] == ["y_1", "y_2", "y_1^(1)", "y_2^(1)", "y_1^(2)",
                                               "y_2^(2)"]
    assert [c.name for c in model.chain.z] == ["x", "y", "theta", "theta_1", "v_1", "v_1dot"]
    w = model.random_flat_states(30, seed=2)
    derived, geometric = model.numeric.phi(w), _geometric_phi(w)
    turns = np.round((derived[2] - geometric[2]) / (2 * np.pi))      # θ is found mod 2π
    geometric[2] += 2 * np.pi * turns
    assert_allclose(derived, geometric, rtol=1e-9, atol=1e-9)


def _tractor_parametrisation():
    """Φ of the (v, ω) declaration, by hand: the trailer moves along θ₁ at v₁ = ‖ẏ‖ and
    turns at θ̇₁; tan(θ - θ₁) = d θ̇₁ / v₁ and v = sqrt(v₁² + d² θ̇₁²)."""
    from flatnr.symbols import chain_derivative, flat_output_derivatives

    (y1, y2), (d1, d2), (dd1, dd2) = flat_output_derivatives(2, 2)
    d = trailer.d
    speed = sp.sqrt(d1**2 + d2**2)
    turn = (d1 * dd2 - d2 * dd1) / speed**2
    heading = sp.atan2(d2, d1) + sp.atan(d * turn / speed)
    return {trailer.x: y1 + d * d1 / speed, trailer.y: y2 + d * d2 / speed,
            trailer.theta: heading, trailer.theta_1: sp.atan2(d2, d1),
            trailer.v: sp.sqrt(speed**2 + (d * turn) ** 2),
            trailer.omega: chain_derivative(heading, 2)}


def test_tractor_inputs_fit_no_extension():
    """The derivation refuses (v, ω) by the order count before solving, with the message
    the chain gives for the hand Φ of the same declaration."""
    with pytest.raises(ParameterError, match=r"v: 2, omega: 3, which sum to 5, but there are "
                                             r"n = 4 states") as caught:
        trailer.with_tractor_inputs()
    assert caught.value.parameter == "inputs"
    # by hand: extending v e_v = k + 2 - 2 and ω e_ω = k + 2 - 3 times, z has 4 + e_v + e_ω
    # components and w = (ỹ, ν) has 2 (k + 2), one more, for every k >= 1
    assert all(2 * (k + 2) - (4 + k + (k - 1)) == 1 for k in range(1, 6))
    assert "then has 1 component fewer than w" in str(caught.value)
    with pytest.raises(ParameterError) as by_hand:
        flatnr.FlatModel("unicycle with trailer (v, omega)", states=trailer.model.states,
                         inputs=[trailer.v, trailer.omega], dynamics=trailer.dynamics(trailer.v),
                         flat_output=trailer.FLAT_OUTPUT,
                         parametrisation=_tractor_parametrisation(),
                         parameters=trailer.PARAMETERS)
    assert str(by_hand.value) == str(caught.value)


def test_trailer_speed_is_extended_twice_and_splits():
    chain = trailer.model.chain
    assert chain.k == 1
    assert chain.extension_orders == {trailer.v_1: 2, trailer.omega: 0}
    assert chain.split
    assert [c.name for c in chain.u_d] == ["theta", "v_1dot"]
    assert set(trailer.model.controllers.names) >= {"flat", "direct", "modified"}


def _steady_error(controller, k, alpha, T):
    """Steady |r - y| on the circle of the linear chain each law makes of the flat output:
    "flat" y^(k+2) = c (r(t+T) - S_T y), "modified" (s + α) S_T(s) Y = α e^{sT} R."""
    s = 1j * OMEGA
    predictor = sum((s * T) ** i / math.factorial(i) for i in range(k + 2))
    if controller == "flat":
        gain = alpha * math.factorial(k + 1) / T ** (k + 1)
        response = gain * np.exp(s * T) / (s ** (k + 2) + gain * predictor)
    else:
        response = alpha * np.exp(s * T) / ((s + alpha) * predictor)
    return A * abs(1 - response)


@pytest.mark.parametrize("controller", ["flat", "modified"])
def test_circle_error_is_the_linear_chains(controller):
    alpha, T = 5.0, 1.0
    run = flatnr.simulate(trailer.model, CIRCLE, alpha, T, t_final=40.0, method="accurate",
                          controller=controller, **START)
    assert_allclose(run.error[run.t >= 30.0], _steady_error(controller, 1, alpha, T),
                    rtol=1e-3)


def test_direct_laws_track_and_direct_extra_is_flat():
    """§III-C: "direct" plus ∂u_d/∂ỹ·ỹ̇ is the "flat" law; "direct" alone still tracks."""
    runs = {c: flatnr.simulate(trailer.model, CIRCLE, 5.0, 1.0, t_final=40.0, controller=c,
                               **START) for c in ("flat", "direct", "direct+extra")}
    assert_allclose(runs["direct+extra"].z, runs["flat"].z, rtol=1e-8, atol=1e-8)
    late = runs["direct"].t >= 30.0
    assert runs["direct"].error[late].max() < 0.05 * A


def test_threshold_decides():
    """k = 1: α-stable exactly for α·T > 1; on the circle just below it the trailer does not
    settle, just above it does."""
    assert flatnr.alpha_threshold(1, 1.0) == pytest.approx(1.0)
    batch = flatnr.simulate_batch(trailer.model, CIRCLE, alpha=[0.8, 1.5], T=1.0,
                                  t_final=80.0, after=60.0, **START)
    below, above = batch.max_error
    assert (batch.diverged[0] or below > 1.0) and above < 0.5
