"""The MATLAB's safety scenarios: the filter keeps h >= 0 where the nominal law does not, and
tracking recovers once the constraint stops binding."""

import math

import numpy as np
import pytest
import sympy as sp

import flatnr
from flatnr import barriers, bicycle, kinematic_bicycle, safety


@pytest.mark.parametrize("name", ["lane change", "obstacle"])
def test_filter_keeps_the_constraint_the_nominal_law_violates(name):
    scenario = safety.get_scenario(name)
    z0 = np.array([scenario.initial[key] for key in ("px0", "py0", "theta0", "v0", "delta0",
                                                      "a0")])
    for barrier in scenario.barriers:
        assert np.all(barriers.sequence_values(scenario.model, barrier, z0) >= 0)
    nominal = safety.run(scenario, filtered=False)
    filtered = safety.run(scenario)
    assert nominal.controller == "flat" and filtered.controller == "flat+barrier"
    assert barriers.values(nominal, scenario.barriers).min() < -0.1
    assert barriers.values(filtered, scenario.barriers).min() >= 0
    assert barriers.conditions(filtered, scenario.barriers).min() > -1e-9


@pytest.mark.parametrize("name", ["lane change", "obstacle"])
def test_tracking_recovers_after_the_constraint_stops_binding(name):
    scenario = safety.get_scenario(name)
    simulation = safety.run(scenario)
    binding = np.flatnonzero(barriers.effort(simulation, scenario.barriers) > 0)
    assert binding.size > 0
    last = binding[-1]
    assert simulation.t[last] < simulation.t[-1] - 0.25
    assert simulation.error[-1] < 0.01
    if name == "obstacle":
        assert simulation.error[last] > 1.0
        assert simulation.error[-1] < 0.01 * simulation.error[last]


def test_the_references_are_the_matlab_ones_delayed_by_T():
    lane = safety.lane_change()
    t = np.array([0.0, 5.0, 6.0, 6.5, 7.0, 10.0]) + lane.T
    x, y = lane.reference(t)
    s = 0.5
    assert np.allclose(x, [2, 2, 2, 2 - 12 * s**2 + 8 * s**3, -2, -2])
    assert np.allclose(y, [5, 30, 35, 35 + 10 * s - 18 * s**2 + 12 * s**3, 39, 69])
    obstacle = safety.obstacle()
    r0 = np.array([-6.4, -6.6])
    direction = (np.array([8, 6]) - r0) / math.hypot(14.4, 12.6)
    assert np.allclose(obstacle.reference(np.array([1.0, 5.0])).T,
                       [r0 + 0.01 * direction, r0 + 4.01 * direction])
    assert np.allclose(obstacle.reference(40.0), [8, 6])
    assert math.isclose(obstacle.t_final, math.floor(math.hypot(14.4, 12.6) / 0.01) * 0.01)


def test_kinematic_bicycle_is_the_paper_bicycle_with_l_the_wheelbase():
    model = kinematic_bicycle.model
    assert model.parameter_values == {kinematic_bicycle.l_f: 1.4, kinematic_bicycle.l_r: 1.6}
    paper = bicycle.model.with_parameters(l=3.0)
    z = paper.random_states(6, seed=4)
    r_ahead = np.array([[1.0, -2.0]] * 6).T
    for name in ("flat", "direct"):
        assert np.allclose(model.numeric.controls(name, z, r_ahead, 5.0, 0.6),
                           paper.numeric.controls(name, z, r_ahead, 5.0, 0.6), rtol=1e-10)
    wheelbase = kinematic_bicycle.l_f + kinematic_bicycle.l_r
    assert sp.simplify(model.dynamics - bicycle.model.dynamics.xreplace(
        {bicycle.l: wheelbase})) == sp.zeros(5, 1)


def test_bad_arguments():
    with pytest.raises(flatnr.ParameterError, match="scenario"):
        safety.run("lane")
    with pytest.raises(flatnr.ParameterError, match="filtered"):
        safety.run("obstacle", filtered="yes")


def test_simulate_with_barriers_is_the_filtered_controller():
    """``simulate(..., barriers=...)`` runs the filtered law of flatnr.barriers, bit for
    bit, and records h(t)."""
    scenario = safety.get_scenario("obstacle")
    direct = flatnr.simulate(scenario.filtered_model, scenario.reference, scenario.alpha,
                             scenario.T, dt=scenario.dt, t_final=scenario.t_final,
                             controller=barriers.filtered_name("flat"), **scenario.initial)
    through = safety.run(scenario)
    assert through.controller == "flat+barrier"
    np.testing.assert_array_equal(through.z, direct.z)
    np.testing.assert_array_equal(through.barrier, barriers.values(direct, scenario.barriers))
    assert through.barrier.min() >= 0.0
