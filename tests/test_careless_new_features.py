"""A careless new user declares systems of their own (a drag-damped double integrator with
a one-component flat output, a point mass in the plane) and feeds the real-condition
features bad input. Contract: a call returns a finite result, or raises one
ParameterError naming the real culprit (``parameter: message``, one line), or a
TrajectoryError for a loop that diverged; nothing else. Every example that failed once is
kept as an ``@example``.
"""

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import example, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import flatnr
from flatnr import barriers, delay, plants

DT, HORIZON = 1e-2, 0.2
"""The Euler step and horizon [s] of every run here: the numbers do not matter."""
x, v, u = sp.symbols("x v u", real=True)
c = sp.Symbol("c", positive=True)
DRAG = flatnr.FlatModel("drag", states=[x, v], inputs=[u], dynamics=[v, -c * v + u],
                        flat_output=[x], parameters={c: (0.5, "1/s")})
"""A cart with linear drag, pushed by the force u: one input, flat output x."""
px, py, vx, vy, ax, ay = sp.symbols("p_x p_y v_x v_y a_x a_y", real=True)
MASS = flatnr.FlatModel("mass", states=[px, py, vx, vy], inputs=[ax, ay],
                        dynamics=[vx, vy, ax, ay], flat_output=[px, py])
"""A point mass in the plane, pushed by (a_x, a_y)."""
LINE = flatnr.Reference.from_expressions([flatnr.t], start=(0.0,))
CIRCLE = flatnr.Reference.from_expressions([3 * sp.cos(flatnr.t), 3 * sp.sin(flatnr.t)],
                                           start=(3.0, 0.0))


def drag(**options):
    return flatnr.simulate(DRAG, LINE, **({"alpha": 5.0, "T": 0.5, "dt": DT,
                                           "t_final": HORIZON, "v0": 1.0} | options))


def mass(**options):
    return flatnr.simulate(MASS, CIRCLE, **({"alpha": 5.0, "T": 0.5, "dt": DT,
                                             "t_final": HORIZON, "vx0": 0.0, "vy0": 3.0}
                                            | options))


def drag_field(t, state, force):
    """The drag cart's f(t, x, u) as a user's Plant gives it (c = 0.5 1/s)."""
    return [state[1], -0.5 * state[1] + force[0]]


def mass_field(t, state, force):
    return [state[2], state[3], force[0], force[1]]


def assert_refusal(error, names):
    assert error.parameter in names, error
    text = str(error)
    assert text.startswith(f"{error.parameter}: ") and "\n" not in text


def test_a_one_input_model_runs_under_real_conditions():
    """The compiled loop of a model with one input (it failed to compile) matches the Python
    loop of the same plant given as a Plant, an independent implementation."""
    limits = {"u": (-0.5, 0.5)}
    compiled = drag(limits=limits, delay=0.03)
    python = drag(limits=limits, delay=0.03, plant=plants.Plant(drag_field, [0.0, 1.0]))
    assert_allclose(compiled.z, python.z, rtol=1e-12, atol=1e-12)
    assert_allclose(compiled.applied, python.applied, rtol=1e-12, atol=1e-12)
    assert np.all(np.abs(compiled.applied) <= 0.5) and compiled.saturated["u"] > 0


REFUSED = {
    "a reference start given as one number": (
        lambda: flatnr.Reference.from_expressions([flatnr.t], start=0.0), "start"),
    "a reference start given as a 0-d array": (
        lambda: flatnr.Reference.from_expressions([flatnr.t], start=np.array(0.0)), "start"),
    "a half-plane normal given as a 0-d array": (
        lambda: barriers.HalfPlane(np.array(1.0), 1.0), "normal"),
    "a disc centre given as a 2-d array": (
        lambda: barriers.Disc(np.array([[1.0, 0.0]]), 1.0), "centre"),
    "a Plant start beyond the float range": (
        lambda: plants.Plant(drag_field, [10**400, 0.0]), "x0"),
    "a Plant f without the time argument": (
        lambda: plants.Plant(lambda state, force: state, [0.0, 1.0]), "dynamics"),
    "a Plant measure of two arguments": (
        lambda: plants.Plant(drag_field, [0.0, 1.0], measure=lambda t, state: state),
        "measure"),
    "a Plant f that divides by zero": (
        lambda: drag(plant=plants.Plant(lambda t, state, force: [1 / 0, 0.0], [0.0, 1.0])),
        "dynamics"),
    "a Plant actuate that returns None": (
        lambda: mass(plant=plants.Plant(mass_field, [3.0, 0.0, 0.0, 3.0],
                                        actuate=lambda force: None)), "actuate"),
    "a Plant actuate that drops an input": (
        lambda: mass(plant=plants.Plant(mass_field, [3.0, 0.0, 0.0, 3.0],
                                        actuate=lambda force: force[:1])), "dynamics"),
    "a Plant measure that raises": (
        lambda: mass(plant=plants.Plant(mass_field, [3.0, 0.0, 0.0, 3.0],
                                        measure=lambda state: state[9])), "measure"),
    "a Plant start where the controller is not finite": (
        lambda: mass(plant=plants.Plant(mass_field, [1.7e308, 0.0, 1.7e308, 3.0])), "x0"),
    "a Monte-Carlo study of more runs than memory holds": (
        lambda: flatnr.monte_carlo(DRAG, LINE, alpha=5.0, T=0.5, dt=DT, t_final=HORIZON,
                                   runs=10**12, seed=0, v0=1.0), "runs"),
    "the delay margin of a chain of order one million": (
        lambda: delay.delay_margin(10**6, 5.0, 0.5), "k"),
    "a complex numpy speedup": (lambda: drag(alpha=np.complex128(5 + 1j)), "alpha"),
    "a complex numpy limit": (lambda: drag(limits={"u": (np.complex128(-1), 1.0)}), "limits"),
    "noise on the input of the drag cart": (lambda: drag(noise={"u": 0.1}), "noise"),
    "limits with low == high": (lambda: drag(limits={"u": (1.0, 1.0)}), "limits"),
    "a state limit the start violates": (lambda: drag(limits={"v": (2.0, 3.0)}), "v0"),
    "a delay as long as the run": (lambda: drag(delay=HORIZON), "delay"),
    "dt = T": (lambda: drag(dt=0.5, T=0.5), "dt"),
    "a two-component half-plane on a one-component output": (
        lambda: drag(barriers=barriers.HalfPlane((1.0, 0.0), 5.0)), "barriers"),
    "the unicycle's names on the point mass": (lambda: mass(limits={"omega": (-1, 1)}),
                                               "limits"),
}


@pytest.mark.parametrize("call, parameter", REFUSED.values(), ids=REFUSED.keys())
def test_refused_by_name(call, parameter):
    with pytest.raises(flatnr.ParameterError) as caught:
        call()
    assert_refusal(caught.value, {parameter})


def test_a_plant_that_overflows_is_a_diverged_loop_not_a_result():
    """A Plant whose state runs away: the loop stops with the time, never returns inf."""
    runaway = plants.Plant(lambda t, state, force: [1e308] * 4, [3.0, 0.0, 0.0, 3.0])
    with pytest.raises(flatnr.TrajectoryError) as caught:
        mass(plant=runaway)
    assert np.all(np.isfinite(caught.value.state))


WRAPPERS = {"float": float, "numpy float32": np.float32, "0-d array": np.array,
            "sympy Float": sp.Float, "sympy Rational": lambda value: sp.Rational(str(value))}


@settings(max_examples=10, deadline=None)
@given(wrap=st.sampled_from(sorted(WRAPPERS)), bound=st.sampled_from([0.25, 0.5, 2.0]))
@example(wrap="sympy Float", bound=0.5)
@example(wrap="0-d array", bound=0.5)
def test_any_real_number_is_a_number(wrap, bound):
    """A limit, a sigma, a delay, α and an initial value given as a numpy or sympy number
    run as the same float does (they were refused as "not a real number")."""
    wrapped = WRAPPERS[wrap]
    as_given = drag(alpha=wrapped(5.0), limits={"u": (wrapped(-bound), wrapped(bound))},
                    noise={"x": wrapped(0.01)}, seed=3, delay=wrapped(0.02), v0=wrapped(1.0))
    as_float = drag(alpha=5.0, limits={"u": (-bound, bound)}, noise={"x": 0.01}, seed=3,
                    delay=0.02, v0=1.0)
    assert_allclose(as_given.z, as_float.z, rtol=1e-6)
    assert np.all(np.abs(as_given.applied) <= bound)


FUNCTIONS = {
    "returns None": lambda *arguments: None,
    "returns text": lambda *arguments: "ab",
    "returns a matrix": lambda *arguments: [[0.0, 0.0]],
    "returns one value": lambda *arguments: [0.0],
    "raises": lambda *arguments: 1 / 0,
    "returns NaN": lambda *arguments: [math.nan, math.nan],
    "returns huge": lambda *arguments: [1e308, 1e308],
    "takes nothing": lambda: [0.0, 0.0],
    "is fine": None,
}


@settings(max_examples=25, deadline=None)
@given(dynamics=st.sampled_from(sorted(FUNCTIONS)), measure=st.sampled_from(sorted(FUNCTIONS)),
       actuate=st.sampled_from(sorted(FUNCTIONS)))
@example(dynamics="raises", measure="is fine", actuate="is fine")
@example(dynamics="takes nothing", measure="is fine", actuate="is fine")
@example(dynamics="is fine", measure="is fine", actuate="returns None")
@example(dynamics="returns huge", measure="is fine", actuate="is fine")
@example(dynamics="is fine", measure="raises", actuate="is fine")
def test_careless_plant_functions(dynamics, measure, actuate):
    """A Plant of careless functions for the drag cart: refused naming the function at
    fault, a diverged loop, or a finite run."""
    chosen = {name: FUNCTIONS[key] for name, key in
              (("dynamics", dynamics), ("measure", measure), ("actuate", actuate))}
    chosen["dynamics"] = chosen["dynamics"] or drag_field
    try:
        run = drag(plant=plants.Plant(x0=[0.0, 1.0], **chosen))
    except flatnr.ParameterError as error:
        assert_refusal(error, {"dynamics", "measure", "actuate", "x0"})
        return
    except flatnr.TrajectoryError as error:
        assert np.all(np.isfinite(error.state))
        return
    assert np.all(np.isfinite(run.z)) and np.all(np.isfinite(run.applied))
    assert np.all(np.isfinite(run.plant_state))


@settings(max_examples=6, deadline=None)
@given(start=st.sampled_from([1e160, 1e200, 1e300, -1e300, 3.0]))
@example(start=1e160)
@example(start=1e300)
def test_huge_errors_are_reported_not_overflowed(start):
    """A far start: the batch's and the Monte-Carlo study's errors equal the run's own
    ‖r - y‖ (they were inf: a squared distance overflows at 1e154)."""
    run = drag(x0=start)
    summary = flatnr.simulate_batch(DRAG, LINE, alpha=[5.0], T=0.5, dt=DT, t_final=HORIZON,
                                    after=0.0, v0=1.0, x0=[start])
    assert_allclose(summary.final_error, [run.error[-1]], rtol=1e-9)
    assert_allclose(summary.max_error, [run.error.max()], rtol=1e-9)
    table = flatnr.monte_carlo(DRAG, LINE, alpha=5.0, T=0.5, dt=DT, t_final=HORIZON, runs=1,
                               seed=0, after=0.0, v0=1.0, initial={"x0": (start, start)})
    exact = np.sqrt(np.mean(run.error.astype(np.longdouble) ** 2))
    assert_allclose(table["rms_error"], [float(exact)], rtol=1e-9)
