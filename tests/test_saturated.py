"""``Simulation.saturated`` counts the time at or beyond a bound, not only the clipped steps.

Under windup "clamp" the controller's integrator (the bicycle's ``a``) is held exactly at its
bound, so the input it gives is never beyond the bound and never clipped: a count of clipped
steps would miss the whole time the input rides its limit. The oracle here is the recorded
trajectory itself: the steps whose applied input sits at a bound.
"""

import numpy as np
import pytest

import flatnr

ALPHA, T, STEPS, DT = 30.0, 0.8, 3000, 1e-3
LIMITS = {"a": (-1.0, 1.0)}


def run(**options):
    return flatnr.simulate("bicycle", "sine", ALPHA, T, t_final=STEPS * DT, limits=LIMITS,
                           **options)


def at_bound_seconds(simulation, name):
    """The time [s] the applied input ``name`` spent at its bound, from the trajectory
    (the last sample is not a step of the run)."""
    low, high = LIMITS[name]
    applied = simulation.input(name)[:-1]
    return float(np.sum((applied <= low) | (applied >= high))) * simulation.dt


def test_a_clamped_integrator_held_at_its_bound_is_saturated():
    clamped = run(windup="clamp")
    integrator, applied = clamped.state("a")[:-1], clamped.input("a")[:-1]
    held = np.abs(integrator) == 1.0
    # the integrator rides its bound for a long stretch and gives the plant exactly that
    assert held.sum() > 100 and np.array_equal(applied[held], integrator[held])
    assert np.abs(integrator).max() <= 1.0          # so nothing was ever clipped
    assert clamped.saturated["a"] == pytest.approx(at_bound_seconds(clamped, "a"), abs=1e-12)
    assert clamped.saturated["a"] >= held.sum() * DT > 0.1


def test_the_plain_python_loop_counts_the_same():
    """A Plant in plain Python (its own loop) counts the clamped integrator's time too."""
    dynamics = flatnr.bicycle.model.numeric.dynamics()
    parameters = flatnr.bicycle.model.numeric.parameter_array

    def f(t, x, u):
        return np.array(dynamics(*x, *u, *parameters))

    compiled = run(windup="clamp")
    python = run(windup="clamp", plant=flatnr.plants.Plant(f, compiled.z[0, :5]))
    assert python.saturated["a"] == pytest.approx(compiled.saturated["a"], abs=1e-12)
    assert python.saturated["a"] == pytest.approx(at_bound_seconds(python, "a"), abs=1e-12)


@pytest.mark.parametrize("windup", ["none", "reinit"])
def test_clipped_inputs_are_counted_as_before(windup):
    simulation = run(windup=windup)
    assert simulation.saturated["a"] == pytest.approx(at_bound_seconds(simulation, "a"),
                                                      abs=1e-12)
    assert simulation.saturated["a"] > 0
