"""The HOCBF filter of flatnr.barriers against hand derivations, the MATLAB closed forms, a
numerical QP, finite differences along a run and the plain-Python Euler loop."""

import numpy as np
import pytest
import scipy.optimize
import sympy as sp

import flatnr
from flatnr import barriers, kernels, kinematic_bicycle, safety
from flatnr.symbols import flat_output_derivatives

(Y1, Y2), (DY1, DY2), (DDY1, DDY2), (NU1, NU2) = flat_output_derivatives(2, 3)


def test_half_plane_condition_is_the_matlab_lane_change_zeta():
    gains = (10, 3, 100)
    sigma = 2
    a, b = barriers.HalfPlane((1, 0), sigma, gains=gains).condition(kinematic_bicycle.model)
    g1, g2, g3 = gains
    # kinematic_bicycle_lanechange.m: ζ with α φ_1 replaced by ν̇_1
    zeta = (NU1 + (g1 + g2 + g3) * DDY1 + (g1 * g2 + g1 * g3 + g2 * g3) * DY1
            + g1 * g2 * g3 * (Y1 + sigma))
    assert a == sp.Matrix([1, 0])
    assert sp.expand((a.T * sp.Matrix([NU1, NU2]))[0] + b - zeta) == 0


def test_disc_condition_differs_from_the_matlab_zeta_by_the_missing_gamma_1_terms():
    g1, g2, g3 = sp.Rational(100, 49), sp.Rational(80, 39), sp.Rational(1, 2)
    o = sp.Matrix([2, 2])
    y, dy, ddy, nu = (sp.Matrix(v) for v in ([Y1, Y2], [DY1, DY2], [DDY1, DDY2], [NU1, NU2]))
    disc = barriers.Disc((2, 2), 2, gains=tuple(map(float, (g1, g2, g3))))
    a, b = disc.condition(kinematic_bicycle.model)
    derived = (a.T * nu)[0] + b
    h = (y - o).dot(y - o) - 4
    h1, h2 = 2 * (y - o).dot(dy), 2 * (y - o).dot(ddy) + 2 * dy.dot(dy)
    h3 = 2 * (y - o).dot(nu) + 6 * dy.dot(ddy)
    by_hand = h3 + (g1 + g2 + g3) * h2 + (g1 * g2 + g1 * g3 + g2 * g3) * h1 + g1 * g2 * g3 * h
    matlab = h3 + (g2 + g3) * h2 + (g1 * g2 + g2 * g3) * h1 + g1 * g2 * g3 * h  # 2 ζ
    assert sp.expand(a - 2 * (y - o)) == sp.zeros(2, 1)
    assert _negligible(derived - by_hand)
    assert _negligible(derived - matlab - (g1 * h2 + g1 * g3 * h1))
    assert not _negligible(derived - matlab)


def _negligible(expression):
    """Whether every coefficient of the polynomial ``expression`` is below 1e-12."""
    expanded = sp.expand(expression)
    if not expanded.free_symbols:
        return abs(float(expanded)) < 1e-12
    return max(abs(float(c)) for c in sp.Poly(expanded, *expanded.free_symbols).coeffs()) < 1e-12


def test_sequence_is_the_hocbf_recursion_of_finite_differences_along_a_run():
    scenario = safety.obstacle()
    simulation = safety.run(scenario)
    barrier = scenario.barriers[0]
    psi = barriers.sequence_values(scenario.filtered_model, barrier, simulation.z.T)
    gains = barrier.gains(1)
    dt = simulation.dt
    for i in range(2):
        rate = np.gradient(psi[i], dt)
        step = rate + gains[i] * psi[i]
        inner = slice(5, -5)
        scale = np.max(np.abs(psi[i + 1]))
        assert np.max(np.abs(step[inner] - psi[i + 1][inner])) < 2e-2 * scale
    assert np.allclose(psi[0], barriers.values(simulation, scenario.barriers)[:, 0])


def test_single_projection_is_the_qp_optimum():
    scenario = safety.obstacle()
    model, barrier = scenario.model, scenario.barriers[0]
    z = model.random_states(6, seed=3, scale=3.0)
    r_ahead = np.array([[1.5, 2.5]] * 6).T
    arguments = [*model.chain.z, *flatnr.symbols.reference_ahead(2), flatnr.symbols.alpha,
                 flatnr.symbols.T]
    nominal = model.numeric.expression(barriers.nominal_nu_dot(model), arguments)
    safe = model.numeric.expression(barriers.safe_nu_dot(model, barrier), arguments)
    a, b = barrier.condition(model)
    chain = model.chain
    in_z = {w: p for w, p in zip(chain.w, chain.psi, strict=True)}
    half = model.numeric.expression(sp.Matrix([*a.xreplace(in_z), b.xreplace(in_z)]),
                                    chain.z)
    corrected = 0
    for column in range(6):
        values = (*z[:, column], *r_ahead[:, column], 5.0, 1.0)
        start = nominal(*values)
        a1, a2, offset = half(*z[:, column])
        result = scipy.optimize.minimize(
            lambda x, s=start: np.sum((x - s) ** 2), start, method="SLSQP", tol=1e-12,
            constraints=[{"type": "ineq",
                          "fun": lambda x, a1=a1, a2=a2, c=offset: a1 * x[0] + a2 * x[1] + c}])
        expected = safe(*values)
        assert np.allclose(result.x, expected, rtol=1e-5, atol=1e-5 * np.abs(start).max())
        corrected += not np.allclose(expected, start)
    assert corrected >= 1


def test_filtered_law_equals_the_flat_law_where_no_barrier_binds():
    model = kinematic_bicycle.model
    far = barriers.HalfPlane((1, 0), 1e6)
    law = barriers.filtered_law(model, far)
    arguments = [*model.chain.z, *flatnr.symbols.reference_ahead(2), flatnr.symbols.alpha,
                 flatnr.symbols.T]
    z = model.random_states(5, seed=1)
    values = (*z, *np.ones((2, 5)), 5.0, 0.6)
    filtered = model.numeric.expression(law, arguments)(*values)
    flat = model.numeric.expression(model.controllers["flat"], arguments)(*values)
    assert np.allclose(filtered, flat, rtol=1e-12, atol=1e-12)


def test_compiled_filter_matches_the_plain_python_loop():
    scenario = safety.lane_change()
    simulation = safety.run(scenario)
    steps = 1000
    model, controller = scenario.filtered_model, barriers.filtered_name("flat")
    status, _, samples, _, _ = kernels.python_euler(
        model, controller, scenario.reference, tuple(simulation.z[0]),
        scenario.alpha, scenario.T, scenario.dt, steps)
    assert status == 0
    assert np.allclose(samples, simulation.z[:steps + 1], rtol=1e-9, atol=1e-9)
    assert barriers.effort(simulation, scenario.barriers)[:steps + 1].max() > 0


def test_other_nominal_controllers_are_filtered_too():
    model = kinematic_bicycle.model
    barrier = barriers.Disc((2, 2), 2, gains=1.0)
    arguments = [*model.chain.z, *flatnr.symbols.reference_ahead(2), flatnr.symbols.alpha,
                 flatnr.symbols.T]
    z = model.random_states(4, seed=2)
    values = (*z, *np.ones((2, 4)), 5.0, 0.6)
    for name in ("flat", "modified"):
        nominal = model.numeric.expression(barriers.nominal_nu_dot(model, name), arguments)
        law = model.numeric.expression(model.controllers[name], arguments)
        mapped = model.numeric.expression(
            model.chain.extra_terms + model.chain.du_dnu * barriers.nominal_nu_dot(model, name),
            arguments)
        assert np.allclose(mapped(*values), law(*values), rtol=1e-9)
        assert np.all(np.isfinite(nominal(*values)))
    assert barriers.filtered_name("modified") in barriers.filtered_model(
        model, barrier, "modified").controllers.names


def test_bad_arguments():
    with pytest.raises(flatnr.ParameterError, match="normal"):
        barriers.HalfPlane((0, 0), 1)
    with pytest.raises(flatnr.ParameterError, match="radius"):
        barriers.Disc((0, 0), -1)
    with pytest.raises(flatnr.ParameterError, match="gains"):
        barriers.Disc((0, 0), 1, gains=(1, 2)).sequence(kinematic_bicycle.model)
    with pytest.raises(flatnr.ParameterError, match="gains"):
        barriers.Disc((0, 0), 1, gains=0)
    with pytest.raises(flatnr.ParameterError, match="barriers"):
        barriers.filtered_law(kinematic_bicycle.model, [])
    with pytest.raises(flatnr.ParameterError, match="barriers"):
        barriers.filtered_law(kinematic_bicycle.model, barriers.Disc((0, 0, 0), 1))
    with pytest.raises(flatnr.ParameterError, match="controller"):
        barriers.filtered_model(kinematic_bicycle.model, barriers.Disc((0, 0), 1), "nope")
