"""Reference signals (flatnr.references): values, analytic derivatives, errors (§V)."""

import math

import numpy as np
import pytest
import sympy as sp
from flatnr.references import Reference, t
from numpy.testing import assert_allclose

import flatnr
from flatnr.errors import ParameterError


def sine_by_hand(time):
    return np.array([time / 5, 10 * np.sin(2 * np.pi * time / 50)])


def spiral_by_hand(time):
    s = 284 - time
    return np.exp(0.0125 * s) * np.array([np.cos(0.25 * s), np.sin(0.25 * s)])


@pytest.mark.parametrize("reference, by_hand, start", [
    (flatnr.sine(), sine_by_hand, (12.0, -4.0)),
    (flatnr.spiral(), spiral_by_hand, (-12.0, -13.0)),
])
def test_paper_references(reference, by_hand, start):
    """§V: the sine and the spiral, and the start positions the paper pairs with them."""
    times = np.linspace(0, 100, 41)
    assert_allclose(reference(times), by_hand(times), rtol=1e-13, atol=1e-13)
    assert reference.position(37.5) == pytest.approx(tuple(by_hand(37.5)), rel=1e-13)
    assert reference.start == start


@pytest.mark.parametrize("reference", [flatnr.sine(), flatnr.spiral()], ids=["sine", "spiral"])
def test_derivatives_match_finite_differences(reference):
    """r^(j+1) against the central difference of r^(j), j = 0 … 3."""
    times = np.linspace(1, 99, 15)
    step = 1e-4
    values = reference.derivatives(times, 4)
    assert values.shape == (5, 2, times.size)
    ahead, behind = reference.derivatives(times + step, 3), reference.derivatives(times - step, 3)
    assert_allclose(values[1:], (ahead - behind) / (2 * step), rtol=1e-6, atol=1e-6)


def test_from_callable_and_constant():
    """A callable of (t, order) and the constant reference give the same API."""
    def circle(time, order):
        return np.array([[math.cos(time + j * math.pi / 2), math.sin(time + j * math.pi / 2)]
                         for j in range(order + 1)])

    reference = Reference.from_callable(circle, 2, name="circle")
    symbolic = Reference.from_expressions([sp.cos(t), sp.sin(t)])
    times = np.array([0.0, 0.5, 2.0])
    # r, ṙ, r̈ of the unit circle by hand, shape (order + 1, m, len(times))
    by_hand = np.array([[np.cos(times), np.sin(times)], [-np.sin(times), np.cos(times)],
                        [-np.cos(times), -np.sin(times)]])
    assert_allclose(reference.derivatives(times, 2), by_hand, atol=1e-15)
    assert_allclose(symbolic.derivatives(times, 2), by_hand, atol=1e-15)
    assert_allclose(reference.derivatives(0.5, 2), by_hand[:, :, 1], atol=1e-15)
    assert_allclose(reference(times), by_hand[0], atol=1e-15)
    assert reference.position(0.5) == pytest.approx((math.cos(0.5), math.sin(0.5)))
    assert symbolic.position(0.5) == pytest.approx((math.cos(0.5), math.sin(0.5)))
    assert reference.start is None
    fixed = flatnr.constant([3.0, -1.0])
    assert_allclose(fixed.derivatives(times, 2),
                    [np.tile([[3.0], [-1.0]], 3), np.zeros((2, 3)), np.zeros((2, 3))])
    assert fixed.position(7.0) == (3.0, -1.0)


@pytest.mark.parametrize("name, by_hand", [("sine", sine_by_hand), ("spiral", spiral_by_hand)])
def test_by_name(name, by_hand):
    """Names select the paper's references: the same values as §V's formulas."""
    reference = flatnr.get_reference(name)
    assert reference.name == name
    times = np.linspace(0, 100, 11)
    assert_allclose(reference(times), by_hand(times), rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("call, parameter", [
    (lambda: flatnr.get_reference("circle"), "reference"),
    (lambda: flatnr.sine().derivatives(1.0, -1), "order"),
    (lambda: flatnr.sine().derivatives(1.0, 1.5), "order"),
    (lambda: Reference.from_expressions([sp.Symbol("x"), t]), "expressions"),
    (lambda: flatnr.constant([0.0, math.inf]), "point[1]"),
    (lambda: flatnr.constant([math.nan, 0.0]), "point[0]"),
    (lambda: flatnr.constant(["a", 0.0]), "point[0]"),
])
def test_errors_name_the_parameter(call, parameter):
    """Bad arguments raise ParameterError whose .parameter is the argument."""
    with pytest.raises(ParameterError) as caught:
        call()
    assert caught.value.parameter == parameter
    assert str(caught.value).startswith(f"{parameter}: ")
