"""Dynamic extensions of any order (flatnr.chain): a planar quadrotor whose thrust is
extended twice, the count that decides whether any extension fits, and the controllers
that apply when z does not split into (x_d, u_d).

The quadrotor's Φ is written here by hand (the centre-of-oscillation flat output of
python-control's pvtol example), independently of flatnr's derivation.
"""

import control
import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose

import flatnr
from flatnr import ParameterError
from flatnr.symbols import chain_derivative, flat_output_derivatives

x, y, theta, xdot, ydot, thetadot, F_1, F_2 = sp.symbols(
    "x y theta xdot ydot thetadot F_1 F_2", real=True)
f = sp.Symbol("f", positive=True)
m, J, r, g = sp.symbols("m J r g", positive=True)
EPSILON = J / (m * r)
PARAMETERS = {m: (4.0, "kg"), J: (0.0475, "kg m^2"), r: (0.25, "m"), g: (9.8, "m/s^2")}
(Y1, Y2), (D1, D2), (DD1, DD2), (DDD1, DDD2) = flat_output_derivatives(2, 3)


def _dynamics(thrust):
    return [xdot, ydot, thetadot, (F_1 * sp.cos(theta) - thrust * sp.sin(theta)) / m,
            (F_1 * sp.sin(theta) + thrust * sp.cos(theta)) / m - g, r * F_1 / J]


def _flat_output():
    return [x - EPSILON * sp.sin(theta), y + EPSILON * sp.cos(theta)]


def _quadrotor():
    """Inputs F_1 and f = F_2/m - ε θ̇² (the thrust per mass at the centre of oscillation)."""
    thrust = sp.sqrt(DD1**2 + (DD2 + g) ** 2)
    sine, cosine = -DD1 / thrust, (DD2 + g) / thrust
    rate = (DD1 * DDD2 - (DD2 + g) * DDD1) / thrust**2
    phi = {x: Y1 + EPSILON * sine, y: Y2 - EPSILON * cosine, theta: sp.atan2(-DD1, DD2 + g),
           xdot: D1 + EPSILON * rate * cosine, ydot: D2 + EPSILON * rate * sine,
           thetadot: rate, f: thrust, F_1: J / r * chain_derivative(rate, 2)}
    return flatnr.FlatModel("quadrotor", states=[x, y, theta, xdot, ydot, thetadot],
                            inputs=[F_1, f], dynamics=_dynamics(m * (f + EPSILON * thetadot**2)),
                            flat_output=_flat_output(), parametrisation=phi,
                            parameters=PARAMETERS)


@pytest.fixture(scope="module")
def quadrotor():
    return _quadrotor()


HOVER = dict(x0=2.0, y0=0.0, theta0=0.0, xdot0=0.0, ydot0=0.0, thetadot0=0.0, f0=9.8, fdot0=0.0)


def test_thrust_is_extended_twice(quadrotor):
    chain = quadrotor.chain
    assert chain.input_orders == {F_1: 4, f: 2}
    assert chain.k == 2
    assert chain.extension_orders == {F_1: 0, f: 2}
    assert [c.name for c in chain.z] == ["x", "y", "theta", "xdot", "ydot", "thetadot", "f",
                                        "fdot"]
    assert [c.name for c in chain.controls] == ["F_1", "fddot"]
    assert len(chain.z) == len(chain.w) == 8


def test_no_split_so_only_the_flat_laws(quadrotor):
    """ẋ, ẏ, θ̇ depend on ν = y⁽³⁾: Assumption 3 fails, the direct NR is refused."""
    assert not quadrotor.chain.split
    assert set(quadrotor.chain.u_d) == {xdot, ydot, thetadot, sp.Symbol("fdot", real=True)}
    assert "direct" not in quadrotor.controllers.names
    with pytest.raises(ParameterError, match="Assumption 3") as caught:
        quadrotor.controllers.check("direct")
    assert caught.value.parameter == "controller"
    with pytest.raises(ParameterError, match="flat, modified"):
        flatnr.simulate(quadrotor, flatnr.constant((0.0, 0.0)), 4.0, 1.0, controller="paper",
                        **HOVER)


def test_singular_set_is_zero_thrust(quadrotor):
    assert quadrotor.chain.singular_factors == (f,)


def test_psi_inverts_phi_numerically(quadrotor):
    w = quadrotor.random_flat_states(20, seed=3)
    assert_allclose(quadrotor.numeric.psi(quadrotor.numeric.phi(w)), w, atol=1e-9)


def test_python_control_inputs_fit_no_extension():
    """With python-control's inputs (F_1, F_2) the orders of Φ sum to 7 for 6 states: no
    dynamic extension of the inputs makes z and w the same size."""
    thrust = sp.sqrt(DD1**2 + (DD2 + g) ** 2)
    rate = (DD1 * DDD2 - (DD2 + g) * DDD1) / thrust**2
    model = _quadrotor()
    phi = dict(model.parametrisation)
    del phi[f]
    phi[F_2] = m * (thrust + EPSILON * rate**2)
    with pytest.raises(ParameterError, match=r"sum to 7, but there are n = 6 states") as caught:
        flatnr.FlatModel("pvtol", states=model.states, inputs=[F_1, F_2],
                         dynamics=_dynamics(F_2), flat_output=_flat_output(),
                         parametrisation=phi, parameters=PARAMETERS)
    assert caught.value.parameter == "inputs"


def _linear_chain_output(alpha, T, times, reference, w0):
    """y(t) of one output's linear trivial chain of order k = 2, ẇ = A w + B ν̇ with
    ν̇ = α 3!/T³ (r(t+T) - Σ T^i/i! y^(i)), built here by hand and run by python-control
    from the flat state w0 = (y, ẏ, ÿ, y⁽³⁾)."""
    gain = alpha * 6.0 / T**3
    row = np.array([1.0, T, T**2 / 2, T**3 / 6])
    last = np.eye(4)[:, [-1]]
    system = control.ss(np.diag(np.ones(3), 1) - gain * last @ row[None, :], gain * last,
                        np.eye(4)[[0]], 0)
    return control.forced_response(system, times, reference, X0=w0).outputs


@pytest.mark.parametrize("alpha", [2.5, 4.0])
def test_flat_output_follows_the_linear_chain(quadrotor, alpha):
    """Under the "flat" law the flat output obeys the linear chain exactly (§III):
    the accurate nonlinear run agrees with python-control's linear response."""
    T, times = 1.0, np.linspace(0.0, 8.0, 8001)
    reference = flatnr.Reference.from_expressions([2 * sp.cos(flatnr.t / 2),
                                                   2 * sp.sin(flatnr.t / 2)])
    run = flatnr.simulate(quadrotor, reference, alpha, T, dt=0.01, t_final=8.0,
                          method="accurate", **HOVER)
    w0 = quadrotor.numeric.psi(np.array(run.z[0]))
    ahead = np.array([reference(time + T) for time in times]).T
    for i in range(2):
        linear = _linear_chain_output(alpha, T, times, ahead[i], w0[i::2])
        assert_allclose(run.w[:, i], linear[::10], atol=1e-6)


def test_alpha_T_threshold_decides(quadrotor):
    """k = 2: the linear chain is α-stable exactly for α·T > 3 (flatnr.alpha_threshold);
    just below it the quadrotor does not settle on a circle, just above it does."""
    assert flatnr.alpha_threshold(2, 1.0) == pytest.approx(3.0)
    reference = flatnr.Reference.from_expressions([2 * sp.cos(flatnr.t / 2),
                                                   2 * sp.sin(flatnr.t / 2)])
    batch = flatnr.simulate_batch(quadrotor, reference, alpha=[2.7, 3.3], T=1.0, dt=1e-3,
                                  t_final=60.0, after=40.0, **HOVER)
    below, above = batch.max_error
    assert below > 10.0 and above < 0.05


def test_assumptions_of_the_quadrotor_and_the_bicycle(quadrotor):
    """Assumption 3 fails for the quadrotor (its velocities depend on ν = y⁽³⁾), holds for
    the paper's bicycle; the others hold for both."""
    holds = {number: ok for number, _, ok, _ in quadrotor.chain.assumptions()}
    assert holds == {1: True, 2: True, 3: False, 4: True}
    detail = quadrotor.chain.assumptions()[2][3]
    assert detail.startswith("4 components of z depend on ν = y^(3) (xdot, ydot, thetadot, fdot)")
    assert all(ok for _, _, ok, _ in flatnr.bicycle.model.chain.assumptions())
