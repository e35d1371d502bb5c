"""flatnr.simulate under real conditions (flatnr.plants, flatnr.kernels.real): limits, noise,
delay, a mismatched plant, and the parameter values as run-time arguments of the core.

Short horizons (a few seconds) keep the file quick.
"""

import numpy as np
import pytest

import flatnr
from flatnr import kernels
from flatnr.simulation.run import _initial_state

ALPHA, T = 30.0, 0.8


def bicycle(**options):
    return flatnr.simulate("bicycle", "sine", ALPHA, T, t_final=3.0, **options)


def test_limits_hold_and_the_saturated_time_is_counted():
    """The plant never receives an input outside its limits; the saturated time equals the
    count of recorded steps at a limit; a state limit clips the state."""
    run = bicycle(limits={"a": (-1.0, 1.0), "v": (None, 1.05)})
    a = run.input("a")
    assert a.min() >= -1.0 and a.max() <= 1.0
    at_limit = np.sum(np.abs(a[:-1]) == 1.0) * run.dt
    assert at_limit > 0 and run.saturated["a"] == pytest.approx(at_limit, abs=1e-12)
    v = run.state("v")
    assert v.max() <= 1.05 and run.saturated["v"] == pytest.approx(
        np.sum(v[1:] == 1.05) * run.dt, abs=1e-12)
    assert np.abs(run.z - bicycle().z).max() > 1e-3


@pytest.mark.parametrize("windup", ["none", "clamp", "reinit"])
def test_windup_rules(windup):
    """"none" lets the controller's integrator a wind up beyond its limits; "clamp" holds it
    inside; "reinit" restarts it each step from the applied (clipped) input."""
    run = bicycle(limits={"a": (-1.0, 1.0)}, windup=windup)
    integrator, applied = run.state("a"), run.input("a")
    if windup == "none":
        assert np.abs(integrator).max() > 1.5
    elif windup == "clamp":
        assert np.abs(integrator).max() <= 1.0
    else:
        step = integrator[1:] - applied[:-1]
        free = bicycle(limits={"a": (-1.0, 1.0)}).state("a")
        assert np.abs(step).max() < np.abs(free).max() - 1.0
        assert not np.array_equal(integrator, free)


def test_noise_zero_is_noiseless_and_a_seed_reproduces():
    limits = {"a": (-1.0, 1.0)}
    noiseless = bicycle(limits=limits)
    zero = bicycle(limits=limits, noise={"px": 0.0, "py": 0.0}, seed=5)
    np.testing.assert_array_equal(zero.z, noiseless.z)
    first, again = (bicycle(noise={"px": 0.01, "py": 0.01}, seed=7) for _ in range(2))
    np.testing.assert_array_equal(first.z, again.z)
    other = bicycle(noise={"px": 0.01, "py": 0.01}, seed=8)
    assert np.abs(first.z - other.z).max() > 1e-6
    assert first.seed == 7


def test_delay_zero_is_the_default_run():
    np.testing.assert_array_equal(bicycle(delay=0.0).z, bicycle().z)


def test_delay_on_the_point_mass_is_a_buffered_euler_loop(point_mass):
    """ṗ = v, v̇ = a(t - delay): an independent Euler loop with the NR law of the k = 0
    chain, v̇_d = α/T (r(t+T) - p - T v), written by hand."""
    alpha, horizon, dt, delay, steps = 2.0, 0.5, 1e-3, 0.05, 2000
    run = flatnr.simulate(point_mass, flatnr.constant([1.0, -2.0]), alpha, horizon, dt=dt,
                          t_final=steps * dt, delay=delay, px0=0.0, py0=0.0, vx0=0.0,
                          vy0=0.0)
    target, lag = np.array([1.0, -2.0]), round(delay / dt)
    p, v, sent = np.zeros(2), np.zeros(2), []
    states = [np.concatenate([p, v])]
    for n in range(steps):
        sent.append(alpha / horizon * (target - p - horizon * v))
        a = sent[max(n - lag, 0)]
        p, v = p + dt * v, v + dt * a
        states.append(np.concatenate([p, v]))
    np.testing.assert_allclose(run.z, np.array(states), rtol=1e-12, atol=1e-12)
    undelayed = flatnr.simulate(point_mass, flatnr.constant([1.0, -2.0]), alpha, horizon,
                                dt=dt, t_final=steps * dt, px0=0.0, py0=0.0, vx0=0.0, vy0=0.0)
    assert np.abs(run.z - undelayed.z).max() > 1e-4


def _mismatched_loop(model, plant, reference, z0, steps, dt):
    """The controller of ``model`` on ``plant``, by numpy's vector functions (parameters
    substituted), one Euler step at a time."""
    rows = len(model.states)
    z, states = np.array(z0, dtype=float), [np.array(z0, dtype=float)]
    times = np.arange(steps) * dt + T
    ahead = reference.derivatives(times, 0)[0]
    f = plant.numeric.expression(plant.dynamics, [*plant.states, *plant.inputs])
    for n in range(steps):
        controls = model.numeric.controls("flat", z[:, None], ahead[:, n:n + 1], ALPHA, T)
        u = model.numeric.inputs(z[:, None], controls)
        x = z[:rows] + dt * np.ravel(f(*z[:rows], *u[:, 0]))
        z = np.concatenate([x, z[rows:] + dt * controls[1:, 0]])  # the bicycle's ȧ
        states.append(z)
    return np.array(states)


def test_mismatched_plant():
    """The same model as plant is the default run; a wheelbase of 2.4 m under the 2 m
    controller differs, and is an independent Euler loop of the mismatched closed loop."""
    np.testing.assert_array_equal(bicycle(plant=flatnr.bicycle.model).z, bicycle().z)
    plant = flatnr.bicycle.model.with_parameters(l=2.4)
    run = bicycle(plant=plant)
    assert np.abs(run.z - bicycle().z).max() > 1e-3
    z0 = run.z[0]
    expected = _mismatched_loop(flatnr.bicycle.model, plant, flatnr.sine(), z0, 3000, 1e-3)
    np.testing.assert_allclose(run.z, expected, rtol=1e-9, atol=1e-9)


def test_callable_plant_runs_the_same_scheme():
    """A Plant with the model's own f(x, u) in Python is the compiled run (to rounding)."""
    dynamics = flatnr.bicycle.model.numeric.dynamics()
    parameters = flatnr.bicycle.model.numeric.parameter_array

    def f(t, x, u):
        return np.array(dynamics(*x, *u, *parameters))

    z0 = bicycle().z[0]
    run = bicycle(plant=flatnr.plants.Plant(f, z0[:5]), limits={"a": (-1.0, 1.0)})
    compiled = bicycle(limits={"a": (-1.0, 1.0)})
    np.testing.assert_allclose(run.z, compiled.z, rtol=1e-9, atol=1e-9)
    assert run.saturated["a"] == pytest.approx(compiled.saturated["a"])


def test_parameters_are_arguments(tmp_path, monkeypatch):
    """Two wheelbases generate one module; each run is the plain-Python loop of its model."""
    monkeypatch.setenv("FLATNR_CACHE", str(tmp_path))
    monkeypatch.setattr(kernels, "_BY_KEY", {})
    modules = []
    for wheelbase in (2.2, 2.7):
        model = flatnr.bicycle.model.with_parameters(l=wheelbase)
        run = flatnr.simulate(model, "sine", ALPHA, T, t_final=1.0)
        modules.append(sorted(tmp_path.glob("*.py")))
        z0 = _initial_state(model, flatnr.sine(), {})
        _, _, samples, _, _ = kernels.python_euler(model, "flat", flatnr.sine(), z0,
                                                   ALPHA, T, 1e-3, 1000)
        np.testing.assert_allclose(run.z, samples, rtol=1e-12, atol=1e-12)
    assert modules[0] == modules[1] and len(modules[0]) == 1


@pytest.mark.parametrize("options, parameter", [
    ({"limits": {"x": (0, 1)}}, "limits"), ({"limits": {"a": (1, -1)}}, "limits"),
    ({"noise": {"a": 0.1}}, "noise"), ({"noise": {"px": -1.0}}, "noise"),
    ({"delay": -0.1}, "delay"), ({"windup": "hold"}, "windup"), ({"seed": -1}, "seed"),
    ({"plant": flatnr.unicycle.model}, "plant"), ({"delay": 0.1, "method": "accurate"},
                                                  "method"),
])
def test_bad_conditions_name_the_parameter(options, parameter):
    with pytest.raises(flatnr.ParameterError) as caught:
        flatnr.simulate("bicycle", "sine", ALPHA, T, t_final=0.01, **options)
    assert caught.value.parameter == parameter


def test_batch_passes_the_conditions_through():
    """Each batch run is the single run with its seed: errors and saturated times."""
    options = {"limits": {"a": (-1.0, 1.0)}, "noise": {"px": 0.01, "py": 0.01}}
    summary = flatnr.simulate_batch("bicycle", "sine", alpha=[30.0, 20.0], T=T, t_final=3.0,
                                    after=1.0, seed=11, **options)
    for i, alpha in enumerate((30.0, 20.0)):
        single = flatnr.simulate("bicycle", "sine", alpha, T, t_final=3.0,
                                 seed=int(summary.seeds[i]), **options)
        np.testing.assert_allclose(summary.final_error[i], single.error[-1], rtol=1e-12)
        np.testing.assert_allclose(summary.max_error[i], single.error[single.t >= 1.0].max(),
                                   rtol=1e-12)
        assert summary.saturated["a"][i] == pytest.approx(single.saturated["a"])
    again = flatnr.simulate_batch("bicycle", "sine", alpha=[30.0, 20.0], T=T, t_final=3.0,
                                  after=1.0, seed=11, **options)
    np.testing.assert_array_equal(again.final_error, summary.final_error)
