"""flatnr.montecarlo: the draws, the table against single flatnr.simulate runs, and the same
table (and simulate_batch's summary) on a process pool and a dask cluster."""

import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import distributed
import numpy as np
import pandas as pd
import pytest
from flatnr.montecarlo import monte_carlo
from pandas.testing import assert_frame_equal

import flatnr
from flatnr import montecarlo

BICYCLE = {"alpha": 30.0, "T": 0.8, "dt": 1e-2, "t_final": 3.0, "after": 1.0}
"""A short run of the paper's bicycle on the spiral (coarse steps: some draws diverge)."""


def bicycle_table(**arguments):
    return monte_carlo("bicycle", "spiral", **(BICYCLE | arguments))


def late_errors(simulation, after):
    """Maximum and RMS of the tracking error over [after, t_final], from the samples."""
    late = simulation.error[simulation.t >= after]
    return late.max(), math.sqrt(np.mean(np.square(late)))


@pytest.fixture(scope="module")
def pool():
    """Two worker processes started by a fork server: a plain fork of a process whose numba
    batch kernel already ran OpenMP threads is refused by GNU OpenMP."""
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("forkserver")) as executor:
        yield executor


@pytest.fixture(scope="module")
def cluster():
    """A dask.distributed cluster of two worker processes (they inherit FLATNR_CACHE)."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as local, \
            distributed.Client(local) as client:
        yield client.get_executor()


def test_same_seed_same_table_other_seed_other_table():
    arguments = {"runs": 4, "initial": {"px0": 0.5, "theta0": 0.2}}
    first = bicycle_table(seed=3, **arguments)
    assert_frame_equal(first, bicycle_table(seed=3, **arguments), check_exact=True)
    other = bicycle_table(seed=4, **arguments)
    assert (first[["px0", "theta0"]] != other[["px0", "theta0"]]).all().all()
    assert (first["final_error"] != other["final_error"]).all()


def test_draws_stay_within_the_spreads_in_the_documented_order():
    """±spread around simulate's start (px0 = -12 on the spiral, θ0 = π/2), or (low, high)."""
    table = bicycle_table(runs=40, seed=5, t_final=0.5, after=0.0,
                          initial={"theta0": 0.3, "py0": (-14.0, -12.0), "px0": 0.5})
    assert list(table.columns[:3]) == ["px0", "py0", "theta0"]
    bounds = {"px0": (-12.5, -11.5), "py0": (-14.0, -12.0),
              "theta0": (math.pi / 2 - 0.3, math.pi / 2 + 0.3)}
    rng = np.random.default_rng(5)
    for name in sorted(bounds):
        low, high = bounds[name]
        assert table[name].between(low, high).all()
        assert table[name].min() < low + 0.2 * (high - low) < high - 0.2 * (high - low) \
            < table[name].max()
        np.testing.assert_array_equal(table[name], rng.uniform(low, high, 40))
    assert table.index.equals(pd.RangeIndex(40, name="run"))


def test_drawn_parameters_are_the_runs_models():
    """A drawn wheelbase is the model simulate runs: each row equals a single run at it."""
    table = bicycle_table(runs=2, seed=6, parameters={"l": 0.2}, initial={"px0": 0.5})
    assert table["l"].between(1.6, 2.4).all() and table["l"].nunique() == 2
    for run, row in table.iterrows():
        simulation = flatnr.simulate(flatnr.bicycle.model.with_parameters(l=row["l"]),
                                     "spiral", 30.0, 0.8, dt=1e-2, t_final=3.0,
                                     px0=row["px0"])
        assert row["final_error"] == simulation.error[-1], run
        assert (row["max_error"], row["rms_error"]) == pytest.approx(
            late_errors(simulation, 1.0), rel=1e-14)


def test_a_zero_spread_reproduces_the_nominal_simulate_run():
    table = bicycle_table(runs=2, seed=7, parameters={"l": 0.0}, initial={"px0": 0.0})
    nominal = flatnr.simulate("bicycle", "spiral", 30.0, 0.8, dt=1e-2, t_final=3.0)
    worst, rms = late_errors(nominal, 1.0)
    assert (table["l"] == 2.0).all() and (table["px0"] == -12.0).all()
    assert (table["final_error"] == nominal.error[-1]).all()
    assert (table["max_error"] == worst).all()
    assert table["rms_error"].to_numpy() == pytest.approx([rms, rms], rel=1e-15)
    assert not table["diverged"].any() and (table["failure"] == "").all()


def test_stopped_runs_are_rows_with_the_trajectory_error():
    """θ0 = π/2 ± 1 with dt = 1e-2: some runs diverge; every row agrees with simulate."""
    table = bicycle_table(runs=8, seed=0, initial={"theta0": 1.0})
    assert 0 < table["diverged"].sum() < len(table)
    for _, row in table.iterrows():
        if row["diverged"]:
            with pytest.raises(flatnr.TrajectoryError) as caught:
                flatnr.simulate("bicycle", "spiral", 30.0, 0.8, dt=1e-2, t_final=3.0,
                                theta0=row["theta0"])
            assert row["failure_time"] == caught.value.time
            assert row["failure"] == str(caught.value)
            assert np.isnan(row[["final_error", "max_error", "rms_error"]].astype(float)).all()
        else:
            simulation = flatnr.simulate("bicycle", "spiral", 30.0, 0.8, dt=1e-2, t_final=3.0,
                                         theta0=row["theta0"])
            assert row["final_error"] == simulation.error[-1]
            assert np.isnan(row["failure_time"]) and row["failure"] == ""


def test_noise_runs_get_their_own_seeds(monkeypatch):
    """With noise=, each run's simulate gets seed = the table's noise_seed, drawn after the
    variations (which stay as without noise)."""
    calls = {}

    def recording(model, reference, alpha, T, *, seed=None, noise=None, **options):
        if noise is not None:
            calls[options["px0"]] = (seed, noise)
        return flatnr.simulate(model, reference, alpha, T, **options)

    monkeypatch.setattr(montecarlo, "simulate", recording)
    noisy = bicycle_table(runs=4, seed=8, initial={"px0": 0.5}, noise=0.01, chunk=3)
    plain = bicycle_table(runs=4, seed=8, initial={"px0": 0.5})
    assert_frame_equal(noisy.drop(columns="noise_seed"), plain, check_exact=True)
    rng = np.random.default_rng(8)
    rng.uniform(size=4)
    assert noisy["noise_seed"].tolist() == rng.integers(flatnr.plants.SEED_LIMIT,
                                                          size=4).tolist()
    assert {calls[px0] for px0 in noisy["px0"]} == {(seed, 0.01) for seed in
                                                     noisy["noise_seed"]}
    assert noisy["noise_seed"].nunique() == 4


def test_noisy_runs_are_the_runs_of_simulate_with_their_seeds():
    """Without a stand-in for simulate: each noisy row is simulate's run at its noise seed
    (simulate takes seeds below 2**32), and two seeds give two errors."""
    noise = {"px": 0.02, "py": 0.02}
    table = bicycle_table(runs=2, seed=11, noise=noise, limits={"a": (-3.0, 3.0)})
    assert (table["noise_seed"] < 2**32).all() and table["noise_seed"].nunique() == 2
    for _, row in table.iterrows():
        simulation = flatnr.simulate("bicycle", "spiral", 30.0, 0.8, dt=1e-2, t_final=3.0,
                                     noise=noise, seed=int(row["noise_seed"]),
                                     limits={"a": (-3.0, 3.0)})
        assert row["final_error"] == simulation.error[-1]
    assert table["final_error"].nunique() == 2


def _python_plant(wheelbase, z0):
    """The bicycle's f(x, u) at ``wheelbase``, as a flatnr.plants.Plant (the Python loop)."""
    dynamics = flatnr.bicycle.model.numeric.dynamics()

    def f(t, x, u):
        return np.array(dynamics(*x, *u, wheelbase))

    assert [s.name for s in flatnr.bicycle.model.parameters] == ["l"]
    return flatnr.plants.Plant(f, z0[:5])


def test_plant_parameters_draw_the_plant_alone():
    """plant_l is the wheelbase of the plant the nominal (l = 2 m) controller drives: each
    row is the Python loop of a Plant with that wheelbase; the same draws given to
    parameters= (controller and plant together) give other errors."""
    plant = bicycle_table(runs=3, seed=12, plant_parameters={"l": 0.2})
    model = bicycle_table(runs=3, seed=12, parameters={"l": 0.2})
    assert list(plant.columns[:1]) == ["plant_l"]
    np.testing.assert_array_equal(plant["plant_l"], model["l"])
    assert plant["plant_l"].between(1.6, 2.4).all() and plant["plant_l"].nunique() == 3
    assert (plant["final_error"] != model["final_error"]).all()
    for _, row in plant.iterrows():
        nominal = flatnr.simulate("bicycle", "spiral", 30.0, 0.8, dt=1e-2, t_final=3.0)
        loop = flatnr.simulate("bicycle", "spiral", 30.0, 0.8, dt=1e-2, t_final=3.0,
                               plant=_python_plant(row["plant_l"], nominal.z[0]))
        assert row["final_error"] == pytest.approx(loop.error[-1], rel=1e-9, abs=1e-12)
        assert (row["max_error"], row["rms_error"]) == pytest.approx(
            late_errors(loop, 1.0), rel=1e-9)


def test_plant_parameters_with_a_zero_spread_are_the_nominal_run():
    """A zero spread draws the nominal wheelbase: the plain closed loop, also with limits."""
    limits = {"a": (-2.0, 2.0), "omega_delta": (-0.4, 0.4)}
    for options in ({}, {"limits": limits}):
        table = bicycle_table(runs=2, seed=13, plant_parameters={"l": 0.0}, **options)
        nominal = flatnr.simulate("bicycle", "spiral", 30.0, 0.8, dt=1e-2, t_final=3.0,
                                  **options)
        assert (table["plant_l"] == 2.0).all()
        assert (table["final_error"] == nominal.error[-1]).all()
        assert (table["max_error"] == late_errors(nominal, 1.0)[0]).all()


@pytest.mark.parametrize("executor", ["pool", "threads"])
def test_plant_parameters_on_an_executor_give_the_serial_table(executor, request):
    """Drawn plant and controller wheelbases, a drawn start and noise: the same table."""
    arguments = {"runs": 4, "seed": 14, "plant_parameters": {"l": 0.2},
                 "parameters": {"l": (1.9, 2.1)}, "initial": {"px0": 0.5},
                 "noise": {"px": 0.01}, "limits": {"a": (-3.0, 3.0)}}
    serial = bicycle_table(**arguments)
    assert not serial["diverged"].all()
    if executor == "threads":
        with ThreadPoolExecutor(2) as threads:
            remote = bicycle_table(**arguments, executor=threads, chunk=1)
    else:
        remote = bicycle_table(**arguments, executor=request.getfixturevalue(executor),
                               chunk=1)
    assert_frame_equal(remote, serial, check_exact=True)


@pytest.mark.parametrize("arguments, parameter", [
    ({"plant_parameters": {"k": 0.1}}, "k"), ({"plant_parameters": {"l": 1.0}}, "l"),
    ({"plant_parameters": {"l": (0.0, 1.0)}}, "l"), ({"plant_parameters": (0.1,)},
                                                     "plant_parameters"),
    ({"plant_parameters": {"l": 0.1}, "plant": flatnr.bicycle.model}, "plant_parameters"),
])
def test_bad_plant_parameters_name_the_parameter(arguments, parameter):
    with pytest.raises(flatnr.ParameterError) as caught:
        bicycle_table(**({"runs": 2, "seed": 0} | arguments))
    assert caught.value.parameter == parameter


@pytest.mark.parametrize("executor", ["pool", "cluster"])
def test_executors_give_the_serial_table(executor, request):
    """The paper's bicycle with drawn wheelbase and start, and a user's point mass."""
    executor = request.getfixturevalue(executor)
    arguments = {"runs": 3, "seed": 9, "parameters": {"l": 0.1},
                 "initial": {"px0": 0.5, "theta0": 1.0}}
    serial = bicycle_table(**arguments)
    assert_frame_equal(bicycle_table(**arguments, executor=executor, chunk=1), serial,
                       check_exact=True)
    assert_frame_equal(bicycle_table(**arguments, executor=executor, chunk=2), serial,
                       check_exact=True)


@pytest.mark.parametrize("executor", ["pool", "cluster"])
def test_executors_rebuild_a_users_model(executor, request, point_mass):
    executor = request.getfixturevalue(executor)
    arguments = {"alpha": 4.0, "T": 0.3, "runs": 4, "seed": 10, "dt": 1e-2, "t_final": 2.0,
                 "initial": {"px0": (-1.0, 1.0), "vx0": (-0.5, 0.5)}, "py0": 0.0, "vy0": 0.0}
    reference = flatnr.constant([1.0, -2.0])
    serial = monte_carlo(point_mass, reference, **arguments)
    assert (serial["final_error"] < serial["max_error"]).all()
    assert_frame_equal(monte_carlo(point_mass, reference, executor=executor, chunk=1,
                                   **arguments), serial, check_exact=True)


@pytest.mark.parametrize("executor", ["pool", "cluster"])
def test_simulate_batch_on_an_executor_gives_the_serial_summary(executor, request):
    executor = request.getfixturevalue(executor)
    arguments = {"alpha": [30.0, 20.0, 30.0, 30.0], "T": [0.8, 0.8, 0.6, 0.8], "dt": 1e-2,
                 "t_final": 3.0, "after": 1.0, "px0": [-12.0, -11.0, -13.0, -12.0],
                 "theta0": [1.6, 1.6, 1.6, 2.2]}
    serial = flatnr.simulate_batch("bicycle", "spiral", **arguments)
    remote = flatnr.simulate_batch("bicycle", "spiral", executor=executor, chunk=3, **arguments)
    assert serial.diverged.any() and not serial.diverged.all()
    for field in ("alpha", "T", "z0", "final_error", "max_error", "diverged", "singular",
                  "failure_time"):
        np.testing.assert_array_equal(getattr(remote, field), getattr(serial, field))
        assert getattr(remote, field).dtype == getattr(serial, field).dtype
    assert (remote.model, remote.reference, remote.z_names) == (serial.model, serial.reference,
                                                                serial.z_names)


def test_a_refused_draw_names_the_run_also_from_a_worker(pool):
    for executor in (None, pool):
        with pytest.raises(flatnr.ParameterError, match=r"run 0 \(drawn v0 = 0.0\).*singular"
                           ) as caught:
            bicycle_table(runs=2, seed=0, initial={"v0": (0.0, 0.0)}, executor=executor)
        assert caught.value.parameter == "v0"


@pytest.mark.parametrize("arguments, parameter", [
    ({"runs": 0}, "runs"), ({"seed": -1}, "seed"), ({"seed": 1.5}, "seed"),
    ({"parameters": {"k": 0.1}}, "k"), ({"parameters": {"l": 1.5}}, "l"),
    ({"parameters": {"l": (3.0, 1.0)}}, "l"), ({"parameters": {"l": (-1.0, 1.0)}}, "l"),
    ({"parameters": [0.1]}, "parameters"), ({"initial": {"foo0": 1.0}}, "foo0"),
    ({"initial": {"px0": -1.0}}, "px0"), ({"initial": {"px0": (1.0, 2.0, 3.0)}}, "px0"),
    ({"initial": {"px0": 0.1}, "px0": -12.0}, "px0"), ({"after": -1.0}, "after"),
    ({"after": 4.0}, "after"), ({"chunk": 0}, "chunk"), ({"executor": object()}, "executor"),
    ({"alpha": [30.0, 20.0]}, "alpha"), ({"T": -1.0}, "T"),
])
def test_bad_arguments_name_the_parameter(arguments, parameter):
    with pytest.raises(flatnr.ParameterError) as caught:
        bicycle_table(**({"runs": 2, "seed": 0} | arguments))
    assert caught.value.parameter == parameter


def test_simulate_batch_refuses_a_non_executor():
    with pytest.raises(flatnr.ParameterError) as caught:
        flatnr.simulate_batch("bicycle", "spiral", alpha=30.0, T=0.8, t_final=1.0,
                              executor="threads")
    assert caught.value.parameter == "executor"
