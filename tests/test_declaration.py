"""Declaring a FlatModel: a bad or inconsistent declaration is refused when it is made, with
the argument named and what to fix."""

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import example, given, settings
from hypothesis import strategies as st

import flatnr
from flatnr.symbols import flat_output_derivatives

p_x, p_y, theta = sp.symbols("p_x p_y theta", real=True)
v = sp.Symbol("v", positive=True)
omega = sp.Symbol("omega", real=True)
(y_1, y_2), (dy_1, dy_2), (ddy_1, ddy_2) = flat_output_derivatives(2, 2)
UNICYCLE = dict(
    states=(p_x, p_y, theta), inputs=(v, omega),
    dynamics=(v * sp.cos(theta), v * sp.sin(theta), omega), flat_output=(p_x, p_y),
    parametrisation={p_x: y_1, p_y: y_2, theta: sp.atan2(dy_2, dy_1),
                     v: sp.sqrt(dy_1**2 + dy_2**2),
                     omega: (ddy_2 * dy_1 - dy_2 * ddy_1) / (dy_1**2 + dy_2**2)})


def declare(**changes):
    return flatnr.FlatModel("test unicycle", **(UNICYCLE | changes))


def test_the_unicycle_declares():
    model = declare()
    assert model.chain.k == 0 and model.chain.u_d == (theta, v)


def refused(parameter, match, **changes):
    with pytest.raises(flatnr.ParameterError, match=match) as caught:
        declare(**changes)
    assert caught.value.parameter == parameter
    return caught.value


def test_a_parameter_without_its_unit():
    l = sp.Symbol("l", positive=True)  # noqa: E741
    refused("l", r"give \(value, unit\)", dynamics=(v * sp.cos(theta), v * sp.sin(theta),
                                                      omega / l), parameters={l: 2.0})


def test_a_missing_parameter_is_named():
    l = sp.Symbol("l", positive=True)  # noqa: E741
    refused("dynamics", r"\['l'\] are neither states, inputs nor parameters",
            dynamics=(v * sp.cos(theta), v * sp.sin(theta), omega / l))


@pytest.mark.parametrize("value, match", [(-2.0, "declared positive"), (math.nan, "finite"),
                                          (True, "real number"), ("2", "real number")])
def test_parameter_values_follow_their_assumptions(value, match):
    with pytest.raises(flatnr.ParameterError, match=match) as caught:
        flatnr.bicycle.model.with_parameters(l=value)
    assert caught.value.parameter == "l"


def test_an_unknown_parameter_is_named():
    with pytest.raises(flatnr.ParameterError, match="not a parameter of the bicycle; use"):
        flatnr.bicycle.model.with_parameters(wheelbase=2.0)


def test_an_inconsistent_parametrisation_is_refused():
    """v_x = 2ẏ₁ in Φ: the residual d/dt Φ(x) - f(Φ) is not zero, and the error says where."""
    wrong = dict(UNICYCLE["parametrisation"], theta=None)
    wrong.pop("theta")
    wrong[theta] = sp.atan2(dy_2, 2 * dy_1)
    error = refused("parametrisation", "not a flat parametrisation", parametrisation=wrong)
    assert "p_x" in str(error) or "p_y" in str(error) or "theta" in str(error)


def test_a_wrong_inverse_is_refused():
    """Φ consistent with f, but the flat output is 2 p_x: Ψ(Φ(w)) = (2 y_1, …) ≠ w."""
    refused("parametrisation", r"Ψ\(Φ\(w\)\) ≠ w: component y_1", flat_output=(2 * p_x, p_y))


def test_missing_phi_entries_and_shapes():
    partial = dict(UNICYCLE["parametrisation"])
    partial.pop(omega)
    refused("parametrisation", r"missing \['omega'\]", parametrisation=partial)
    refused("dynamics", "one expression per state", dynamics=(v, omega))
    refused("flat_output", "as many components as there are inputs", flat_output=(p_x,))
    refused("states", "not a sympy Symbol", states=("p_x", p_y, theta))


def test_a_reference_in_any_symbol_named_t():
    """sp.Symbol("t") (no assumptions) is flatnr's t; other symbols are refused."""
    reference = flatnr.Reference.from_expressions([sp.Symbol("t"), 2 * sp.Symbol("t")])
    np.testing.assert_allclose(reference(1.5), [1.5, 3.0])
    with pytest.raises(flatnr.ParameterError, match=r"only the time t, found \['omega'\]"):
        flatnr.Reference.from_expressions([flatnr.t, sp.Symbol("omega")])
    with pytest.raises(flatnr.ParameterError, match="give sympy expressions"):
        flatnr.Reference.from_expressions(["t", "2*t"])


@settings(max_examples=25, deadline=None)
@example(1.3407807929942597e+154)
@given(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.booleans(), st.none(),
                 st.text(max_size=3), st.integers(-5, 5)))
def test_with_parameters_accepts_only_positive_finite_wheelbases(value):
    """Property: with_parameters(l=value) refuses, naming l, anything but a finite real
    l > 0, and succeeds for every wheelbase a vehicle could have (1 mm to 1 km)."""
    number = isinstance(value, int | float) and not isinstance(value, bool)
    if number and 1e-3 <= value <= 1e3:
        model = flatnr.bicycle.model.with_parameters(l=value)
        assert model.parameter_values[sp.Symbol("l", positive=True)] == float(value)
    elif number and math.isfinite(value) and value > 0:
        try:
            flatnr.bicycle.model.with_parameters(l=value)
        except flatnr.ParameterError as error:
            assert error.parameter == "l"
    else:
        with pytest.raises(flatnr.ParameterError) as caught:
            flatnr.bicycle.model.with_parameters(l=value)
        assert caught.value.parameter == "l"


@pytest.mark.parametrize("name", ["unicycle", "bicycle"])
def test_random_states_are_inside_phi_and_off_the_singular_set(name):
    """model.random_states: Φ(Ψ(z)) = z (inside Φ's branch), the singular product is not
    zero, reproducible by seed, and as many as asked for."""
    model = flatnr.get_model(name)
    z = model.random_states(50, seed=3)
    assert z.shape == (len(model.chain.z), 50)
    np.testing.assert_allclose(model.numeric.phi(model.numeric.psi(z)), z, atol=1e-9)
    singular = model.numeric.singular_product()
    assert min(abs(singular(*column)) for column in z.T) > 1e-9
    np.testing.assert_array_equal(z, model.random_states(50, seed=3))
    assert not np.array_equal(z, model.random_states(50, seed=4))
