"""CommonRoad's ST model as a plant: its limits, the measure map, agreement with the flat
kinematic bicycle at low speed and small steering, and a plain-Python closed loop."""

import math

import numpy as np
import pytest
import scipy.integrate
import sympy as sp
from vehiclemodels.parameters_vehicle2 import parameters_vehicle2

import flatnr
from flatnr import commonroad


def test_limits_and_wheelbase_are_the_bmw_320i_ones():
    p = parameters_vehicle2()
    assert commonroad.limits()["delta"] == (-1.066, 1.066)
    assert commonroad.limits()["omega_delta"] == (-0.4, 0.4)
    assert commonroad.limits()["a"] == (-11.5, 11.5)
    assert math.isclose(commonroad.wheelbase(), p.a + p.b)
    model = commonroad.controller_model()
    assert set(commonroad.limits()) <= {s.name for s in model.states + model.inputs}
    assert math.isclose(model.parameter_values[flatnr.bicycle.l], p.a + p.b)


def test_measure_of_a_known_state_and_the_round_trip():
    l_r = parameters_vehicle2().b
    x = np.array([10.0, 5.0, 0.1, 4.0, math.pi / 3, 0.2, 0.05])
    expected = [10.0 - l_r / 2, 5.0 - l_r * math.sqrt(3) / 2, math.pi / 3, 4.0 * math.cos(0.05),
                0.1]
    assert np.allclose(commonroad.measure(x), expected, rtol=1e-14, atol=1e-14)
    w = np.random.default_rng(0).uniform([-5, -5, -3, 0.5, -0.5], [5, 5, 3, 20, 0.5], (8, 5)).T
    states = np.array([commonroad.initial_state(*column) for column in w.T]).T
    assert np.allclose(commonroad.measure(states), w, rtol=1e-12, atol=1e-12)
    assert np.allclose(commonroad.actuate([1.5, -0.2]), [-0.2, 1.5])


def _open_loop(speed, steering_rate, t_final=10.0):
    """Rear-axle positions, headings and speeds of ST (measured) and of the flat bicycle
    (l = l_f + l_r) under the same inputs, both by DOP853."""
    model = commonroad.controller_model()
    field = sp.lambdify([*model.states, *model.inputs],
                        list(model.dynamics.xreplace(model.parameter_values)))

    def inputs(t):
        return np.array([0.1 * math.cos(0.3 * t), steering_rate * math.sin(0.5 * t)])

    w0 = np.array([0.0, 0.0, 0.3, speed, 0.0])
    times = np.linspace(0.0, t_final, 201)
    options = dict(t_eval=times, rtol=1e-9, atol=1e-9, method="DOP853")
    plant = scipy.integrate.solve_ivp(
        lambda t, x: commonroad.dynamics(t, x, commonroad.actuate(inputs(t))), (0, t_final),
        commonroad.initial_state(*w0), **options)
    bicycle = scipy.integrate.solve_ivp(lambda t, w: field(*w, *inputs(t)), (0, t_final), w0,
                                        **options)
    return commonroad.measure(plant.y), bicycle.y


def test_low_speed_small_steering_agrees_with_the_flat_bicycle():
    measured, bicycle = _open_loop(2.0, 0.02)
    assert np.abs(bicycle[4]).max() < 0.1
    difference = measured - bicycle
    assert np.hypot(difference[0], difference[1]).max() < 0.05
    assert np.abs(difference[2]).max() < 3e-3
    assert np.abs(difference[3]).max() < 5e-3
    measured, bicycle = _open_loop(10.0, 0.05)
    assert np.hypot(*(measured - bicycle)[:2]).max() > 0.5


def test_a_plain_python_loop_tracks_with_the_flat_controller():
    model = commonroad.controller_model()
    alpha, T, dt, t_final = 5.0, 0.8, 0.01, 20.0
    reference = flatnr.Reference.from_expressions(
        [3 * flatnr.symbols.t, 2 * sp.sin(flatnr.symbols.t / 5)])
    x = commonroad.initial_state(0.0, 0.5, 0.0, 3.0, 0.0)
    acceleration = 0.0
    errors = []
    for n in range(round(t_final / dt)):
        t = n * dt
        z = np.append(commonroad.measure(x), acceleration)
        steering_rate, jerk = model.numeric.controls("flat", z, reference(t + T), alpha, T)
        x = x + dt * commonroad.dynamics(t, x, commonroad.actuate([acceleration, steering_rate]))
        acceleration += dt * jerk
        errors.append(math.dist(commonroad.measure(x)[:2], reference(t + dt)))
    assert errors[0] > 0.4
    assert max(errors[-500:]) < 0.05


def test_bad_arguments():
    with pytest.raises(flatnr.ParameterError, match="x"):
        commonroad.measure([1.0, 2.0])
    with pytest.raises(flatnr.ParameterError, match="u"):
        commonroad.dynamics(0.0, np.zeros(7), [1.0])
