"""The planar quadrotor of flatnr.pvtol against independent oracles: the hand-written Φ of
tests/test_extension.py, python-control's own flat maps of its pvtol example, the linear
chain's frequency response and python-control's damped vector field."""

import math

import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose
from test_extension import _quadrotor

import flatnr
from flatnr import ParameterError, pvtol

M, J, R, G = 4.0, 0.0475, 0.25, 9.8
EPSILON = J / (M * R)
HOVER = dict(x0=2.0, y0=0.0, theta0=0.0, xdot0=0.0, ydot0=0.0, thetadot0=0.0, f0=G, fdot0=0.0)
CIRCLE = flatnr.Reference.from_expressions([2 * sp.cos(flatnr.t / 2), 2 * sp.sin(flatnr.t / 2)])


def _pvtol_flat_forward(states, inputs):
    """python-control, examples/pvtol.py, ``_pvtol_flat_forward`` (transcribed): the flag
    [y, ẏ, ÿ, y⁽³⁾, y⁽⁴⁾] of the centre of oscillation from the state and (F₁, F₂), "assuming
    F₁, F₂ constant" for the third and fourth derivatives."""
    x, y, theta, xdot, ydot, thdot = states
    F1, F2 = inputs
    e, s, co = EPSILON, math.sin(theta), math.cos(theta)
    thddot = R * F1 / J
    return [np.array([
        x - e * s, xdot - e * co * thdot,
        (F1 * co - F2 * s) / M + e * s * thdot**2 - e * co * thddot,
        (-F1 * s - F2 * co) * (thdot / M) + e * co * thdot**3 + 3 * e * s * thdot * thddot,
        (-F1 * s - F2 * co) * (thddot / M) + (-F1 * co + F2 * s) * (thdot**2 / M)
        + 6 * e * co * thdot**2 * thddot + 3 * e * s * thddot**2 - e * s * thdot**4]),
        np.array([
            y + e * co, ydot - e * s * thdot,
            (F1 * s + F2 * co - M * G) / M - e * co * thdot**2 - e * s * thddot,
            (F1 * co - F2 * s) * (thdot / M) + e * s * thdot**3 - 3 * e * co * thdot * thddot,
            (F1 * co - F2 * s) * (thddot / M) + (-F1 * s - F2 * co) * (thdot**2 / M)
            - 6 * e * s * thdot**2 * thddot - 3 * e * co * thddot**2 + e * co * thdot**4])]


def _pvtol_flat_reverse(zflag):
    """python-control, examples/pvtol.py, ``_pvtol_flat_reverse`` (transcribed)."""
    theta = np.arctan2(-zflag[0][2], zflag[1][2] + G)
    s, co = math.sin(theta), math.cos(theta)
    x, y = zflag[0][0] + EPSILON * s, zflag[1][0] - EPSILON * co
    den = zflag[0][2] * s - (zflag[1][2] + G) * co
    thdot = (zflag[0][3] * co + zflag[1][3] * s) / den
    xdot, ydot = zflag[0][1] + EPSILON * co * thdot, zflag[1][1] + EPSILON * s * thdot
    F2 = M * ((zflag[1][2] + G) * co - zflag[0][2] * s + EPSILON * thdot**2)
    F1 = (J / R) * (zflag[0][4] * co + zflag[1][4] * s - 2 * zflag[0][3] * s * thdot
                    + 2 * zflag[1][3] * co * thdot - zflag[0][2] * co * thdot**2
                    - (zflag[1][2] + G) * s * thdot**2) / den
    return np.array([x, y, theta, xdot, ydot, thdot]), np.array([F1, F2])


def _pvtol_update(state, inputs, c):
    """python-control, examples/pvtol.py, ``_pvtol_update`` without its input clipping."""
    x, y, theta, xdot, ydot, thetadot = state
    F1, F2 = inputs
    return np.array([xdot, ydot, thetadot,
                     (F1 * math.cos(theta) - F2 * math.sin(theta) - c * xdot) / M,
                     (F1 * math.sin(theta) + F2 * math.cos(theta) - M * G - c * ydot) / M,
                     R * F1 / J])


def _circle_error(k, alpha, T, omega, amplitude):
    """Steady |r - y| of the "flat" law's linear chain on a circle: A |1 - H(iω)| with
    H = c e^{sT} / (s^{k+2} + c S_T(s)), c = α (k+1)!/T^{k+1}, S_T = Σ_{i<=k+1} (sT)^i/i!."""
    s, gain = 1j * omega, alpha * math.factorial(k + 1) / T ** (k + 1)
    predictor = sum((s * T) ** i / math.factorial(i) for i in range(k + 2))
    return amplitude * abs(1 - gain * np.exp(s * T) / (s ** (k + 2) + gain * predictor))


def test_the_declaration_is_the_thrust_per_mass_chain():
    chain = pvtol.model.chain
    assert [u.name for u in pvtol.model.inputs] == ["F_1", "f"]
    assert chain.k == 2 and chain.extension_orders == {pvtol.F_1: 0, pvtol.f: 2}
    assert {p.name: v for p, (v, _) in pvtol.model.parameters.items()} == dict(m=M, J=J, r=R,
                                                                               g=G)


def test_phi_equals_the_hand_phi_of_test_extension():
    hand = _quadrotor()
    w = hand.random_flat_states(30, seed=5)
    assert [c.name for c in pvtol.model.chain.w] == [c.name for c in hand.chain.w]
    assert_allclose(pvtol.model.numeric.phi(w), hand.numeric.phi(w), rtol=1e-9, atol=1e-9)


def test_phi_against_python_control_reverse_map():
    """Φ and python-control's reverse map agree on states and on (F₁, F₂ = m(f + ε θ̇²))."""
    system = pvtol.model.flatsys()
    rng = np.random.default_rng(1)
    for _ in range(20):
        zflag = [rng.uniform(-2, 2, 5), rng.uniform(-2, 2, 5)]
        states, (F1, F2) = _pvtol_flat_reverse(zflag)
        z, (control_F1, _) = system.reverse(zflag)
        assert_allclose(z[:6], states, rtol=1e-9, atol=1e-9)
        assert_allclose([control_F1, M * (z[6] + EPSILON * z[5] ** 2)], [F1, F2], rtol=1e-9)


def test_flag_against_python_control_forward_map():
    """python-control's forward map holds F₁ and F₂ constant; in z = (x, f, ḟ) with the
    controls (F₁, f̈) that is ḟ = -2 θ̇ F₁/m and f̈ = -2 r F₁²/(m J). Its y₂⁽⁴⁾ has
    -6 ε sin θ θ̇² θ̈ where the time derivative of its own y₂⁽³⁾ gives +6 ε sin θ θ̇² θ̈
    (a sign slip in the example): there the flag differs by exactly 12 ε sin θ θ̇² θ̈."""
    system = pvtol.model.flatsys()
    rng = np.random.default_rng(2)
    for _ in range(20):
        states = rng.uniform(-1, 1, 6)
        F1, F2 = rng.uniform(-2, 2), rng.uniform(30, 50)
        f = F2 / M - EPSILON * states[5] ** 2
        z = [*states, f, -2 * states[5] * F1 / M]
        ours = system.forward(z, [F1, -2 * R * F1**2 / (M * J)])
        theirs = _pvtol_flat_forward(states, [F1, F2])
        slip = 12 * EPSILON * math.sin(states[2]) * states[5] ** 2 * (R * F1 / J)
        assert_allclose(ours[0], theirs[0], rtol=1e-9, atol=1e-9)
        assert_allclose(ours[1], theirs[1] + [0, 0, 0, 0, slip], rtol=1e-9, atol=1e-9)


def test_python_control_inputs_fit_no_extension():
    with pytest.raises(ParameterError, match=r"F_1: 4, F_2: 3, which sum to 7, but there are "
                                             r"n = 6 states") as caught:
        pvtol.with_python_control_inputs()
    assert caught.value.parameter == "inputs"


def test_only_the_flat_laws_apply():
    assert not pvtol.model.chain.split
    with pytest.raises(ParameterError, match="Assumption 3"):
        pvtol.model.controllers.check("direct")


def test_circle_error_is_the_linear_chains():
    """Under "flat" the centre of oscillation obeys the k = 2 chain: its steady error on a
    circle is the chain's frequency response (accurate integration)."""
    alpha, T = 5.0, 1.0
    run = flatnr.simulate(pvtol.model, CIRCLE, alpha, T, t_final=40.0, method="accurate",
                          **HOVER)
    late = run.error[run.t >= 30.0]
    assert_allclose(late, _circle_error(2, alpha, T, 0.5, 2.0), rtol=1e-3)


def test_threshold_decides_on_the_circle():
    assert flatnr.alpha_threshold(pvtol.model.chain.k, 1.0) == pytest.approx(3.0)
    batch = flatnr.simulate_batch(pvtol.model, CIRCLE, alpha=[2.7, 3.3], T=1.0, t_final=60.0,
                                  after=40.0, **HOVER)
    below, above = batch.max_error
    assert below > 10.0 and above < 0.05


def test_damped_plant_is_python_controls_vector_field():
    plant = pvtol.damped_plant(np.zeros(6))
    rng = np.random.default_rng(4)
    for _ in range(10):
        state, (F1, f) = rng.uniform(-1, 1, 6), (rng.uniform(-1, 1), rng.uniform(5, 15))
        F2 = M * (f + EPSILON * state[5] ** 2)
        assert_allclose(plant.dynamics(0.0, state, np.array([F1, f])),
                        _pvtol_update(state, [F1, F2], pvtol.DAMPING), rtol=1e-12, atol=1e-12)


def test_undamped_plant_reproduces_the_model_run():
    """The Plant loop (plain Python) with c = 0 is the compiled loop on the model itself."""
    x0 = [HOVER[k] for k in ("x0", "y0", "theta0", "xdot0", "ydot0", "thetadot0")]
    own = flatnr.simulate(pvtol.model, CIRCLE, 5.0, 1.0, t_final=5.0, **HOVER)
    plant = flatnr.simulate(pvtol.model, CIRCLE, 5.0, 1.0, t_final=5.0,
                            plant=pvtol.damped_plant(x0, damping=0.0), **HOVER)
    assert_allclose(plant.z, own.z, rtol=1e-9, atol=1e-9)


def test_damped_plant_under_the_undamped_controller():
    """The controller designed for c = 0 still tracks the damped vehicle, with a larger
    error than on the flat model; the plant state differs from the undamped run's."""
    x0 = [HOVER[k] for k in ("x0", "y0", "theta0", "xdot0", "ydot0", "thetadot0")]
    flat = flatnr.simulate(pvtol.model, CIRCLE, 5.0, 1.0, t_final=30.0, **HOVER)
    damped = flatnr.simulate(pvtol.model, CIRCLE, 5.0, 1.0, t_final=30.0,
                             plant=pvtol.damped_plant(x0), **HOVER)
    late = damped.t >= 20.0
    assert damped.error[late].max() < 0.05
    assert damped.error[late].max() > 2 * flat.error[late].max()
    assert damped.plant_state.shape == (len(damped.t), 6)


def test_damping_is_checked():
    with pytest.raises(ParameterError, match="damping"):
        pvtol.damped_plant(np.zeros(6), damping=-1.0)
