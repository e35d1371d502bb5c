"""The kinematic car (flatnr.kincar, declared without Φ) against python-control's
``examples/kincar.py`` and a Φ derived here by hand.

The oracle is the example's flat system, written out below in numpy from the example
(``_kincar_flat_forward``, ``_kincar_flat_reverse``, ``_kincar_update``; wheelbase 3 m,
forward driving): its forward map gives the flat flag [y, ẏ, ÿ] from (x, u) with v̇ = 0,
its reverse map (x, u) from the flag. Tracking is checked against the linear chain the
flat output obeys under the "flat" law (§III), run by python-control, and against that
chain's steady state on a circle, a closed form. The hand-written Φ below (heading the
direction of ẏ, speed its length, tan δ = l θ̇ / v with θ̇ = ẏ × ÿ / v²) is compared with
the one flatnr derives.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import control
import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose

import flatnr
from flatnr import kincar
from flatnr.symbols import flat_output_derivatives

model = kincar.model
WHEELBASE = 3.0
ROOT = Path(__file__).resolve().parents[1]
RADIUS, RATE = 20.0, 0.25
"""The circle r(t) = 20 (cos t/4, sin t/4) [m]: 5 m/s."""
ALPHA, T = 10.0, 0.5
START = dict(x0=21.0, y0=0.0, theta0=1.6, v0=5.0)
EULER = 5e-3
"""Relative offset of forward Euler at dt = 1 ms from the chain's exact steady error on the
circle (first order in dt: 0.3 % here, a quarter of it at dt = 0.25 ms)."""


def hand_parametrisation():
    """Φ of the car by hand: every state and input in y = (x, y) and its derivatives."""
    (y_1, y_2), (dy_1, dy_2), (ddy_1, ddy_2) = flat_output_derivatives(2, 2)
    speed = sp.sqrt(dy_1**2 + dy_2**2)
    return {kincar.x: y_1, kincar.y: y_2, kincar.theta: sp.atan2(dy_2, dy_1), kincar.v: speed,
            kincar.delta: sp.atan(kincar.l * (dy_1 * ddy_2 - dy_2 * ddy_1) / speed**3)}


def example_forward(x, u):
    """python-control's kincar forward map: the flag per flat output, [y, ẏ, ÿ] (v̇ = 0)."""
    theta_rate = u[0] / WHEELBASE * np.tan(u[1])
    return [np.array([x[0], u[0] * np.cos(x[2]), -u[0] * theta_rate * np.sin(x[2])]),
            np.array([x[1], u[0] * np.sin(x[2]), u[0] * theta_rate * np.cos(x[2])])]


def example_reverse(zflag):
    """python-control's kincar reverse map (driving forward): (x, y, θ) and (v, δ)."""
    theta = np.arctan2(zflag[1][1], zflag[0][1])
    speed = zflag[0][1] * np.cos(theta) + zflag[1][1] * np.sin(theta)
    rate_times_speed = zflag[1][2] * np.cos(theta) - zflag[0][2] * np.sin(theta)
    steering = np.arctan2(rate_times_speed, speed**2 / WHEELBASE)
    return np.array([zflag[0][0], zflag[1][0], theta]), np.array([speed, steering])


def example_update(x, u):
    """python-control's kincar dynamics, ẋ = f(x, u)."""
    return np.array([np.cos(x[2]) * u[0], np.sin(x[2]) * u[0], u[0] / WHEELBASE * np.tan(u[1])])


def circle():
    return flatnr.Reference.from_expressions([RADIUS * sp.cos(RATE * flatnr.t),
                                              RADIUS * sp.sin(RATE * flatnr.t)])


def steady_circle_error(alpha, T):
    """|r - y| on the circle once the chain has settled: y'' = α/T (r(t+T) - y - T ẏ) is
    the k = 0 chain under the "flat" law, whose response to e^{iωt} is H(iω) r."""
    s = 1j * RATE
    response = (alpha / T) * np.exp(s * T) / (s**2 + alpha * s + alpha / T)
    return RADIUS * abs(1.0 - response)


def random_car_states(count, seed):
    """States (x, y, θ) and inputs (v, δ) with v > 0, |δ| < π/2 (the example's domain)."""
    rng = np.random.default_rng(seed)
    x = rng.uniform([-5, -5, -np.pi], [5, 5, np.pi], (count, 3))
    u = rng.uniform([0.2, -1.3], [8.0, 1.3], (count, 2))
    return x, u


def test_declaration_and_chain():
    """v is extended once, δ not; k = 0 with z = (x, y, θ, v) = (x_d, u_d) split, so every
    NR controller applies; singular where v = 0."""
    chain = model.chain
    assert model.parameters == {kincar.l: (WHEELBASE, "m")}
    assert chain.input_orders == {kincar.v: 1, kincar.delta: 2}
    assert chain.k == 0 and chain.extension_orders == {kincar.v: 1, kincar.delta: 0}
    assert [c.name for c in chain.z] == ["x", "y", "theta", "v"]
    assert chain.split and [c.name for c in chain.u_d] == ["theta", "v"]
    assert [c.name for c in chain.controls] == ["thetadot", "vdot"]
    assert {"flat", "direct", "direct+extra", "modified"} <= set(model.controllers.names)
    assert all(holds for _, _, holds, _ in chain.assumptions())
    assert chain.singular_factors == (kincar.v,)
    assert flatnr.alpha_threshold(0, 1.0) == 0.0


def test_derived_phi_is_the_hand_phi():
    """The Φ flatnr derives equals the hand-written one at random flat flags (y, ẏ, ÿ)."""
    derived, hand = model.parametrisation, hand_parametrisation()
    assert set(derived) == set(hand)
    top = sum(flat_output_derivatives(2, 2), [])
    rng = np.random.default_rng(4)
    for symbol, expression in hand.items():
        both = sp.lambdify([*top, kincar.l], [derived[symbol], expression], "numpy")
        values = both(*rng.uniform(-4, 4, (len(top), 200)), WHEELBASE)
        assert_allclose(*np.broadcast_arrays(*values), rtol=1e-12, atol=1e-12)


def test_dynamics_are_the_examples():
    x, u = random_car_states(30, seed=1)
    dynamics = model.numeric.dynamics()
    for state, inputs in zip(x, u, strict=True):
        assert_allclose(dynamics(*state, *inputs, *model.numeric.parameter_array),
                        example_update(state, inputs), rtol=1e-12, atol=1e-12)


def test_psi_is_the_examples_forward_map():
    """Ψ(z) and the flag of model.flatsys() (with u̇_d = (θ̇, 0)) are the example's flag."""
    x, u = random_car_states(30, seed=2)
    forward = model.flatsys().forward
    for state, inputs in zip(x, u, strict=True):
        expected = example_forward(state, inputs)
        z = np.array([*state, inputs[0]])
        w = model.numeric.psi(z)
        assert_allclose(w, [expected[0][0], expected[1][0], expected[0][1], expected[1][1]],
                        atol=1e-12)
        theta_rate = inputs[0] / WHEELBASE * np.tan(inputs[1])
        assert_allclose(forward(z, [theta_rate, 0.0]), expected, rtol=1e-9, atol=1e-9)


def test_phi_is_the_examples_reverse_map():
    """Φ(w) and the inputs recovered from model.flatsys()'s reverse map are the example's
    (x, u) at random flags with ẏ ≠ 0."""
    rng = np.random.default_rng(3)
    reverse = model.flatsys().reverse
    for _ in range(30):
        flag = [rng.uniform(-4, 4, 3), rng.uniform(-4, 4, 3)]
        state, inputs = example_reverse(flag)
        z = model.numeric.phi(np.array([flag[0][0], flag[1][0], flag[0][1], flag[1][1]]))
        assert_allclose(z, [*state, inputs[0]], rtol=1e-12, atol=1e-12)
        z_flat, controls = reverse(flag)
        assert_allclose(z_flat, z, rtol=1e-12, atol=1e-12)
        assert_allclose(model.numeric.inputs(z_flat, controls), inputs, rtol=1e-9, atol=1e-12)


def _linear_chain_output(alpha, T, times, reference, w0):
    """y(t) of one output's k = 0 linear chain, ẇ = A w + B ν̇ with ν̇ = α/T (r(t+T) - y
    - T ẏ), built here by hand and run by python-control from w0 = (y, ẏ)."""
    system = control.ss([[0.0, 1.0], [-alpha / T, -alpha]], [[0.0], [alpha / T]], [[1.0, 0.0]],
                        0)
    return control.forced_response(system, times, reference, X0=w0).outputs


def test_flat_output_follows_the_linear_chain():
    """Under the "flat" law the car's flat output obeys the linear chain exactly (§III)."""
    times = np.linspace(0.0, 10.0, 10001)
    reference = circle()
    run = flatnr.simulate(model, reference, ALPHA, T, dt=0.01, t_final=10.0,
                          method="accurate", **START)
    ahead = np.array([reference(time + T) for time in times]).T
    w0 = model.numeric.psi(np.array(run.z[0]))
    for i in range(2):
        linear = _linear_chain_output(ALPHA, T, times, ahead[i], w0[i::2])
        assert_allclose(run.w[:, i], linear[::10], atol=1e-6)


@pytest.mark.parametrize("controller", ["flat", "direct", "direct+extra"])
def test_tracks_a_circle(controller):
    """On the circle every controller whose flat output obeys the linear chain settles at
    its steady error; "direct" is "flat" here, as ∂u_d/∂ỹ = 0 when k = 0 (§III-C)."""
    run = flatnr.simulate(model, circle(), ALPHA, T, t_final=40.0, controller=controller,
                          **START)
    expected = steady_circle_error(ALPHA, T)
    assert 0.05 < expected < 0.15
    assert_allclose(run.error[run.t >= 30.0], expected, rtol=EULER)


def test_modified_tracks_a_circle():
    run = flatnr.simulate(model, circle(), ALPHA, T, t_final=40.0, controller="modified",
                          **START)
    late = run.error[run.t >= 30.0]
    assert late.max() < 1.0 and np.ptp(late) < 1e-3


def test_command_line(tmp_path):
    """``python -m flatnr simulate flatnr.kincar:model "expr, expr"``: the settled error on
    the circle."""
    environment = os.environ | {"PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-m", "flatnr", "simulate", "flatnr.kincar:model",
         "20*cos(t/4), 20*sin(t/4)", "--alpha", str(ALPHA), "--T", str(T), "--t-final", "30",
         *sum((["--initial", f"{key}={value}"] for key, value in START.items()), []),
         "--json"], cwd=tmp_path, env=environment, capture_output=True, text=True, timeout=300)
    assert (done.returncode, done.stderr) == (0, "")
    document = json.loads(done.stdout)
    assert document["model"] == "kinematic car"
    assert document["parameters"]["initial_state"] == {key[:-1]: value
                                                       for key, value in START.items()}
    assert document["final_error"] == pytest.approx(steady_circle_error(ALPHA, T), rel=EULER)
