"""The feedforward law "flat-ff": on the chain the tracking error obeys the homogeneous NR
loop (sympy, exact), and in simulation it decays at the rate of P_α's roots to the
integrator's floor, where "flat" keeps its steady bias."""

import math

import numpy as np
import pytest
import sympy as sp

import flatnr
from flatnr.comparison import tasks
from flatnr.symbols import (
    T,
    alpha,
    flat_output_derivatives,
    reference_ahead,
    reference_derivatives,
    s,
)
from flatnr.system.names import initial_keyword

DT = 1e-3


def toy_chain(m, k):
    """A chain of order k with m flat outputs and a nonlinear Φ (∂u_d/∂ν ≠ I, ∂u_d/∂ỹ·ỹ̇ ≠ 0):
    y_i, …, y_i^(k) are states, the top state is q_1 = y_1^(k+1) e^{-y_m} (and q_2 =
    y_2^(k+1) + sin y_1 for m = 2), q̇_i = u_i."""
    y = flat_output_derivatives(m, k + 2)
    p = [[sp.Symbol(f"p_{i}_{j}", real=True) for j in range(k + 1)] for i in range(m)]
    q = sp.symbols(f"q_1:{m + 1}", real=True)
    u = sp.symbols(f"u_1:{m + 1}", real=True)
    tops = [y[k + 1][0] * sp.exp(-y[0][m - 1])]
    rates = [q[0] * sp.exp(p[m - 1][0])]
    if m == 2:
        tops.append(y[k + 1][1] + sp.sin(y[0][0]))
        rates.append(q[1] - sp.sin(p[0][0]))
    parametrisation = {p[i][j]: y[j][i] for i in range(m) for j in range(k + 1)}
    parametrisation.update({q[i]: tops[i] for i in range(m)})
    parametrisation.update({u[i]: flatnr.symbols.chain_derivative(tops[i], m)
                            for i in range(m)})
    dynamics = []
    for i in range(m):
        dynamics += [p[i][j + 1] for j in range(k)] + [rates[i]]
    dynamics += list(u)
    states = tuple(c for row in p for c in row) + tuple(q)
    return flatnr.FlatModel(f"toy chain m={m} k={k}", states=states, inputs=u,
                            dynamics=dynamics, flat_output=[row[0] for row in p],
                            parametrisation=parametrisation)


def chain_residual(model, controller, *, simplify=True):
    """y^(k+2) - r^(k+2) + α c Σ_{i≤k+1} (y^(i) - r^(i)) T^i/i! under ``controller``, the
    y^(i) along the model's dynamics in z (the chain's Lie derivatives of h, y^(k+2) with the
    law's u̇_d): zero exactly when the error obeys the homogeneous NR loop."""
    chain = model.chain
    k, m = chain.k, chain.m
    law = model.controllers[controller]
    top = chain.flag[k + 2].xreplace(dict(zip(chain.controls, law, strict=True)))
    y = chain.flag[:k + 2]
    r = [sp.Matrix(row) for row in reference_derivatives(m, k + 2)]
    gain = alpha * sp.factorial(k + 1) / T ** (k + 1)
    homogeneous = gain * sum(((y[i] - r[i]) * T**i / sp.factorial(i) for i in range(k + 2)),
                             sp.zeros(m, 1))
    residual = top - r[k + 2] + homogeneous
    return residual.applyfunc(sp.simplify) if simplify else residual


@pytest.mark.parametrize("m", [1, 2])
@pytest.mark.parametrize("k", [0, 1, 2, 3])
def test_the_chain_error_obeys_the_homogeneous_loop(m, k):
    """Under flat-ff, e = y - r obeys e^(k+2) = -α (k+1)!/T^(k+1) Σ e^(i) T^i/i!, whose
    polynomial is P_α; under flat, the same residual is the forcing α c (r(t+T) -
    Σ r^(i) T^i/i!) - r^(k+2)."""
    model = toy_chain(m, k)
    assert model.chain.k == k and "flat-ff" in model.controllers.names
    assert chain_residual(model, "flat-ff") == sp.zeros(m, 1)
    r = [sp.Matrix(row) for row in reference_derivatives(m, k + 2)]
    gain = alpha * sp.factorial(k + 1) / T ** (k + 1)
    forcing = gain * (reference_ahead(m) - sum((r[i] * T**i / sp.factorial(i)
                                                for i in range(k + 2)), sp.zeros(m, 1))) - r[-1]
    assert (chain_residual(model, "flat") - forcing).applyfunc(sp.simplify) == sp.zeros(m, 1)
    polynomial = s ** (k + 2) + gain * sum((s * T) ** i / sp.factorial(i) for i in range(k + 2))
    assert sp.expand(polynomial - flatnr.p_alpha(1, k)) == 0


@pytest.mark.parametrize("name", ["unicycle", "bicycle"])
def test_the_paper_models_error_obeys_the_homogeneous_loop(name):
    """The same identity through the unicycle's and the bicycle's own Φ, at random states
    and reference derivatives (sympy's simplification of their trigonometry is slow)."""
    model = flatnr.get_model(name)
    residual = chain_residual(model, "flat-ff", simplify=False)
    symbols = [*model.chain.z, *model.controllers.reference_symbols("flat-ff"), alpha, T]
    values = np.random.default_rng(0).uniform(0.3, 1.2, size=(len(symbols), 50))
    function = model.numeric.expression(residual, symbols)
    assert np.abs(function(*values)).max() < 1e-9


def test_flat_ff_is_a_law_of_every_model(point_mass):
    """Listed for every model, and reading r … r^(k+2), not r(t+T)."""
    for model in (flatnr.unicycle.model, flatnr.bicycle.model, point_mass):
        assert "flat-ff" in model.controllers.names
        k = model.chain.k
        assert model.controllers.reference_order("flat-ff") == k + 2
        assert model.controllers.reference_order("flat") is None
        symbols = model.controllers["flat-ff"].free_symbols
        assert not symbols & set(reference_ahead(2))
        assert set(reference_derivatives(2, k + 2)[-1]) <= symbols


def near_start(model, reference, offset):
    """z0 = Φ of the reference's flag at t = 0, p_x moved by ``offset`` [m]."""
    z = model.numeric.phi(reference.derivatives(0.0, model.chain.k + 1).ravel())
    z[0] += offset
    return {initial_keyword(c): float(value) for c, value in zip(model.chain.z, z, strict=True)}


def slowest_root(k, alpha_value, T_value):
    """The root of P_α (numpy) with the largest real part."""
    polynomial = sp.Poly(flatnr.p_alpha(1, k).subs({alpha: alpha_value, T: T_value}), s)
    roots = np.roots([float(c) for c in polynomial.all_coeffs()])
    return roots[np.argmax(roots.real)]


GAINS = {"unicycle": (10.0, 0.5), "bicycle": (30.0, 0.8)}
"""α, T with flat's bias well above Euler's floor (the unicycle's paper αT = 2 = k + 2
cancels the bias to leading order)."""


@pytest.mark.parametrize("reference", ["sine", "spiral"])
@pytest.mark.parametrize("name", ["unicycle", "bicycle"])
def test_no_steady_bias_near_the_reference(name, reference):
    """From 5 cm off the reference: flat keeps a steady bias, flat-ff's late error is orders
    below it and Euler's (it halves with dt), and DOP853 takes it to round-off."""
    model, reference = flatnr.get_model(name), flatnr.get_reference(reference)
    a, h = GAINS[name]
    start = near_start(model, reference, 0.05)
    late = slice(round(10 / DT), None)

    def late_error(controller, dt=DT):
        run = flatnr.simulate(model, reference, a, h, dt=dt, t_final=30.0,
                              controller=controller, **start)
        return run.error[round(10 / dt):].max()

    flat, feedforward = late_error("flat"), late_error("flat-ff")
    assert flat > 1e-3
    assert feedforward < flat / 10
    assert late_error("flat-ff", dt=DT / 2) == pytest.approx(feedforward / 2, rel=0.1)
    accurate = flatnr.simulate(model, reference, a, h, t_final=10.5, controller="flat-ff",
                               method="accurate", **start)
    decayed = 10 * 0.05 * math.exp(slowest_root(model.chain.k, a, h).real * 10)
    assert accurate.error[late].max() < max(decayed, 1e-12)
    assert accurate.error[late].max() < flat / 1000


@pytest.mark.parametrize("name", ["unicycle", "bicycle"])
def test_the_error_decays_at_the_rate_of_p_alpha(name):
    """DOP853: ‖e‖ falls as e^{σ t}, σ the largest real part of P_α's roots (the maxima over a
    period of the slowest pair for the bicycle's complex roots); Euler follows it."""
    model, reference = flatnr.get_model(name), flatnr.sine()
    a, h = GAINS[name]
    root = slowest_root(model.chain.k, a, h)
    start = near_start(model, reference, 0.05)
    period = 2 * math.pi / abs(root.imag) if root.imag else 0.2
    t1, t2 = 1.5, 1.5 + max(period, 3.0)
    accurate = flatnr.simulate(model, reference, a, h, t_final=t2 + period, controller="flat-ff",
                               method="accurate", **start)
    euler = flatnr.simulate(model, reference, a, h, t_final=t2 + period, controller="flat-ff",
                            **start)
    window = round(period / DT)

    def envelope(time):
        first = round(time / DT)
        return accurate.error[first:first + window].max()

    rate = math.log(envelope(t2) / envelope(t1)) / (t2 - t1)
    assert rate == pytest.approx(root.real, rel=0.05)
    assert np.abs(euler.error - accurate.error).max() < 2e-4
    assert euler.error[round(t1 / DT)] == pytest.approx(accurate.error[round(t1 / DT)], rel=0.02)


def test_the_controls_and_inputs_of_a_flat_ff_run():
    """Simulation.controls and .inputs evaluate the law on the samples as the loop did:
    the rates of the samples are the loop's (forward differences of the extended input a)."""
    model, reference = flatnr.bicycle.model, flatnr.sine()
    start = near_start(model, reference, 0.05)
    run = flatnr.simulate(model, reference, 30.0, 0.8, t_final=1.0, controller="flat-ff",
                          **start)
    a_rate = np.diff(run.state("a")) / DT
    np.testing.assert_allclose(run.controls[:-1, 1], a_rate, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(run.input("a"), run.state("a"))
    assert run.reference_inputs.shape == (run.t.size, 2 * 4)


def test_the_cubic_spline_course():
    """The Stanley course (a cubic spline: r‴ jumps at the knots, r⁗ returned as 0). The
    bicycle (k = 1) reads r … r‴ only: e, ė, ë stay continuous across a knot and the error
    equation stays homogeneous, so flat-ff tracks it to Euler's floor, orders below flat; the
    jumps of r‴ reach the steering rate δ̇ as jumps at the knots. (A model with k ≥ 2 reads
    r⁗ = 0: exact between knots, the Dirac impulses of r⁗ at the knots missed, so each knot
    starts a transient of P_α from e‴ jumping by -Δr‴.)"""
    model, course = flatnr.bicycle.model, tasks.stanley_course()
    assert model.controllers.reference_order("flat-ff") == 3
    start = near_start(model, course, 0.0)
    runs = {(c, dt): flatnr.simulate(model, course, 30.0, 0.8, dt=dt, t_final=15.0,
                                     controller=c, **start)
            for c, dt in (("flat", DT), ("flat-ff", DT), ("flat-ff", DT / 2))}
    flat, feedforward = (runs[c, DT].error.max() for c in ("flat", "flat-ff"))
    assert feedforward < flat / 10
    assert runs["flat-ff", DT / 2].error.max() == pytest.approx(feedforward / 2, rel=0.1)
    run = runs["flat-ff", DT]
    third = course.derivatives(run.t, 3)[3]
    n = int(np.argmax(np.abs(np.diff(third, axis=-1)).max(axis=0)))
    gain = model.numeric.expression(model.chain.du_dnu.reshape(4, 1), model.chain.z)
    predicted = gain(*run.z[n]).reshape(2, 2) @ (third[:, n + 1] - third[:, n])
    np.testing.assert_allclose(run.controls[n + 1] - run.controls[n], predicted, rtol=0.05)


def test_real_conditions_and_batches_read_the_derivatives():
    """Under limits (the real loop) and in simulate_batch, flat-ff is the same law: a run with
    limits that never bind, and a batch of one, give the paper loop's samples and error."""
    model, reference = flatnr.bicycle.model, flatnr.sine()
    start = near_start(model, reference, 0.05)
    plain = flatnr.simulate(model, reference, 30.0, 0.8, t_final=2.0, controller="flat-ff",
                            **start)
    limited = flatnr.simulate(model, reference, 30.0, 0.8, t_final=2.0, controller="flat-ff",
                              limits={"delta": (-1.5, 1.5)}, **start)
    np.testing.assert_allclose(limited.z, plain.z, rtol=1e-9, atol=1e-9)
    batch = flatnr.simulate_batch(model, reference, alpha=30.0, T=[0.8, 0.8], dt=DT,
                                  t_final=2.0, controller="flat-ff", after=1.0, **start)
    assert batch.final_error == pytest.approx(plain.error[-1], rel=1e-9)


def test_barriers_refuse_flat_ff():
    """The barriers filter a law of r(t+T): one line naming the controller."""
    from flatnr.conditions import barriers

    with pytest.raises(flatnr.ParameterError) as caught:
        barriers.filtered_model(flatnr.unicycle.model, (), "flat-ff")
    assert caught.value.parameter == "controller"
