"""The compiled Euler core (flatnr.kernels) against its plain-Python reference loop, and the
cache the generated code lives in (flatnr.cache).

Short horizons (2-3 s, 2000-3000 Euler steps) keep this file quick; the 100 s
comparisons are in the benchmark (python -m flatnr bench).
"""

import hashlib
import math
import os

import numpy as np
import pytest
from numpy.testing import assert_allclose

import flatnr
from flatnr import cache, kernels
from flatnr.simulation import batch
from flatnr.simulation.run import SINGULAR_TOLERANCE, _initial_state

HORIZON = 2.0
DT = 1e-3


def assert_same_run(model, reference, alpha, T, controller, t_final=HORIZON, **initial):
    """flatnr.simulate against kernels.python_euler: samples and crossings, or the step and
    state at which both stop."""
    z0 = _initial_state(model, reference, initial)
    status, n, samples, crossings, last = kernels.python_euler(
        model, controller, reference, z0, alpha, T, DT, round(t_final / DT))
    if status:
        with pytest.raises(flatnr.TrajectoryError) as caught:
            flatnr.simulate(model, reference, alpha, T, t_final=t_final, controller=controller,
                            **initial)
        assert caught.value.time == pytest.approx(n * DT)
        assert_allclose(caught.value.state, last, rtol=1e-12, atol=1e-12)
        assert ("singular set" in str(caught.value)) == (status == 3)
        return caught.value
    result = flatnr.simulate(model, reference, alpha, T, t_final=t_final, controller=controller,
                             **initial)
    assert_allclose(result.z, samples, rtol=1e-12, atol=1e-12)
    assert result.singular_crossings == tuple(c * DT for c in crossings)
    return result


@pytest.mark.parametrize("reference", ["sine", "spiral"])
@pytest.mark.parametrize("controller", flatnr.CONTROLLERS)
@pytest.mark.parametrize("name", ["unicycle", "bicycle"])
def test_compiled_core_is_the_reference_loop(name, controller, reference):
    """Every model, controller and reference: the same samples, crossings and failures."""
    setting = flatnr.paper.setting(name)
    assert_same_run(flatnr.get_model(name), flatnr.get_reference(reference), setting.alpha,
                    setting.T, controller)


def test_paper_transient_crossings():
    """The unicycle's Euler hop over v = 0 at the paper start is found by both loops."""
    result = assert_same_run(flatnr.unicycle.model, flatnr.sine(), 100.0, 0.02, "flat")
    assert result.singular_crossings


def test_divergence_is_the_same_error():
    """The literal bicycle formula on the spiral: same step and state, first bad quantity named."""
    error = assert_same_run(flatnr.bicycle.model, flatnr.spiral(), 30.0, 0.8, "paper", 5.0)
    assert 0 < error.time < 5
    assert np.all(np.isfinite(error.state))


def test_singular_set_and_overflow_are_the_same_errors():
    """v̇ = -αv at rest on the target: α dt = 1 lands on v = 0 in one step; a huge gain
    overflows. Both loops stop at the same step; the message names what became non-finite."""
    model, reference = flatnr.unicycle.model, flatnr.constant([0.0, 0.0])
    start = {"px0": 0.0, "py0": 0.0, "theta0": 0.0, "v0": 1.0}
    singular = assert_same_run(model, reference, 1000.0, 0.02, "flat", 0.01, **start)
    assert "singular set v = 0 of det(∂g/∂u_d) at t = 0.001 s" in str(singular)
    overflow = assert_same_run(model, flatnr.sine(), 1e7, 0.02, "flat", 1.0)
    message = str(overflow)
    name = message.split("diverged: ")[1].split(" became")[0]
    assert name in ("px", "py", "theta", "v")
    assert "became inf" in message or "became -inf" in message or "became nan" in message


def circle():
    return flatnr.Reference.from_callable(
        lambda t, order: [[math.cos(t), math.sin(t)], [-math.sin(t), math.cos(t)]][:order + 1],
        2, name="circle")


@pytest.mark.parametrize("controller", ["flat", "direct", "modified"])
def test_third_model_and_callable_reference(controller, point_mass):
    """A new FlatModel compiles from its declaration; a Python-callable reference is
    tabulated by numpy (it is not jittable)."""
    for reference in (flatnr.constant([1.0, -2.0]), circle()):
        assert_same_run(point_mass, reference, 4.0, 0.3, controller, px0=0.0, py0=0.0,
                        vx0=0.0, vy0=0.0)


def test_batch_summaries_equal_single_runs():
    """simulate_batch: per-run final and late max errors, and the divergence time."""
    model, T_final, after = flatnr.bicycle.model, 3.0, 1.0
    alpha = np.array([30.0, 20.0, 30.0])
    T = np.array([0.8, 0.8, 0.6])
    px0 = np.array([-12.0, -10.0, -12.0])
    summary = flatnr.simulate_batch(model, "spiral", alpha=alpha, T=T, t_final=T_final,
                                    after=after, px0=px0)
    for i in range(3):
        single = flatnr.simulate(model, "spiral", alpha[i], T[i], t_final=T_final, px0=px0[i])
        late = single.t >= after
        assert_allclose(summary.final_error[i], single.error[-1], rtol=1e-12)
        assert_allclose(summary.max_error[i], single.error[late].max(), rtol=1e-12)
        assert_allclose(summary.z0[i], single.z[0])
    assert not summary.diverged.any() and np.isnan(summary.failure_time).all()
    stopped = flatnr.simulate_batch(model, "spiral", alpha=30.0, T=0.8, t_final=5.0,
                                    controller="paper")
    with pytest.raises(flatnr.TrajectoryError) as caught:
        flatnr.simulate(model, "spiral", 30.0, 0.8, t_final=5.0, controller="paper")
    assert stopped.diverged[0] and stopped.failure_time[0] == pytest.approx(caught.value.time)
    assert stopped.singular[0] == ("singular set" in str(caught.value))
    assert np.isnan(stopped.final_error[0])


@pytest.mark.parametrize("options", [{}, {"limits": {"a": (-3.0, 3.0)}, "noise": {"px": 0.01},
                                      "delay": 0.002, "seed": 3}], ids=["free", "real"])
def test_parallel_batch_is_the_serial_one(monkeypatch, options):
    """A small batch runs the single-run loop one run after the other, a larger one the
    parallel kernel: the same summaries, stopped runs included."""
    call = dict(alpha=[30.0, 20.0, 30.0, 3000.0], T=[0.8, 0.8, 0.6, 0.8], t_final=4.0,
                after=1.0, px0=[-12.0, -10.0, -12.0, -12.0], **options)
    serial = flatnr.simulate_batch("bicycle", "spiral", **call)
    monkeypatch.setattr(batch, "SERIAL_RUNS", 0)
    parallel = flatnr.simulate_batch("bicycle", "spiral", **call)
    assert serial.diverged.any() and not serial.diverged.all()
    for name in ("final_error", "max_error", "diverged", "singular", "failure_time"):
        assert_allclose(getattr(parallel, name), getattr(serial, name), rtol=0, atol=0,
                        err_msg=name)
    if options:
        assert serial.saturated.keys() == parallel.saturated.keys()
        for name, seconds in serial.saturated.items():
            assert_allclose(parallel.saturated[name], seconds, rtol=0, atol=0, err_msg=name)


@pytest.mark.parametrize("arguments, parameter", [
    ({"alpha": [1.0, -1.0]}, "alpha"), ({"T": [0.02, math.nan]}, "T"),
    ({"alpha": [1.0, 2.0], "T": [0.02, 0.03, 0.04]}, "alpha"), ({"alpha": [[1.0]]}, "alpha"),
    ({"px0": ["a"]}, "px0"), ({"v0": [1.0, 0.0]}, "v0"), ({"T": [0.02, 1e-4]}, "dt"),
    ({"after": -1.0}, "after"), ({"controller": "pid"}, "controller"), ({"a0": 1.0}, "a0"),
    ({"alpha": True}, "alpha"), ({"t_final": 1e-4}, "t_final"),
])
def test_batch_bad_arguments_name_the_parameter(arguments, parameter):
    """Bad batch arguments raise ParameterError naming the parameter."""
    call = {"alpha": 100.0, "T": 0.02, "dt": 1e-3, "t_final": 0.01} | arguments
    with pytest.raises(flatnr.ParameterError) as caught:
        flatnr.simulate_batch("unicycle", "sine", **call)
    assert caught.value.parameter == parameter


def _grid_and_fused(model, reference, alpha, T, controller, t_final, **initial):
    """The outputs of the grid kernel and of the fused kernel on the same run."""
    z0 = np.array(_initial_state(model, reference, initial))
    steps = round(t_final / DT)
    outputs = []
    for fused in (False, True):
        samples, last = np.empty((steps + 1, len(z0))), np.empty(len(z0))
        crossings = np.empty(steps, dtype=np.int64)
        empty = np.empty((0, 2))
        if fused:
            result = kernels.fused(model, controller, reference).euler(
                z0.copy(), steps, empty, 0, alpha, T, DT, SINGULAR_TOLERANCE,
                model.numeric.parameter_array, samples, crossings, last)
        else:
            grid = kernels.reference_inputs(model, controller, reference,
                                            np.arange(steps + 1) * DT, T)
            result = kernels.kernel(model, controller).euler(
                z0.copy(), grid, empty, 0, alpha, T, DT, SINGULAR_TOLERANCE,
                model.numeric.parameter_array, samples, crossings, last)
        status, n, found = result[:3]
        outputs.append((status, n, samples[:n + (status == 0)], crossings[:found], last))
    return outputs


def assert_same_outcome(grid, fused):
    """The same status, step, samples, crossings and (on failure) last state, bit for bit."""
    assert grid[:2] == fused[:2]
    compared = grid[2:] if grid[0] else grid[2:4]
    for a, b in zip(compared, fused[2:], strict=False):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("reference", ["sine", "spiral"])
@pytest.mark.parametrize("controller", flatnr.CONTROLLERS)
@pytest.mark.parametrize("name", ["unicycle", "bicycle"])
def test_fused_reference_is_the_grid_path(name, controller, reference):
    """r(n dt + T) evaluated inside the loop gives the tabulated run, bit for bit."""
    setting = flatnr.paper.setting(name)
    assert_same_outcome(*_grid_and_fused(flatnr.get_model(name), flatnr.get_reference(reference),
                                         setting.alpha, setting.T, controller, HORIZON))


def test_fused_failures_are_the_grid_failures():
    """A diverging and a singular run stop at the same step with the same state."""
    cases = [(flatnr.bicycle.model, flatnr.spiral(), 30.0, 0.8, "paper", 5.0, {}),
             (flatnr.unicycle.model, flatnr.constant([0.0, 0.0]), 1000.0, 0.02, "flat", 0.01,
              {"px0": 0.0, "py0": 0.0, "theta0": 0.0, "v0": 1.0})]
    for model, reference, alpha, T, controller, t_final, initial in cases:
        grid, fused = _grid_and_fused(model, reference, alpha, T, controller, t_final, **initial)
        assert grid[0] != 0
        assert_same_outcome(grid, fused)


def test_callable_reference_takes_the_grid_path(point_mass):
    """A Python-callable reference is tabulated (it cannot be fused): same run as the loop."""
    result = assert_same_run(point_mass, circle(), 4.0, 0.3, "flat", 0.5, px0=0.0, py0=0.0,
                             vx0=0.0, vy0=0.0)
    assert result.z.shape == (501, 4)


# --- the cache ---------------------------------------------------------------------------

@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    directory = tmp_path / "cache"
    monkeypatch.setenv("FLATNR_CACHE", str(directory))
    monkeypatch.setattr(kernels, "_LOADED", {})
    monkeypatch.setattr(kernels, "_BY_KEY", {})
    return directory


def test_generated_module_is_named_by_its_hash(fresh_cache):
    """The generated source is deterministic and lands in $FLATNR_CACHE under its SHA-256,
    in a directory only the user can write."""
    model = flatnr.unicycle.model
    source = kernels.kernel_source(model, "flat")
    assert source == kernels.kernel_source(model, "flat")
    module = kernels.kernel(model, "flat")
    path = fresh_cache / f"{hashlib.sha256(source.encode()).hexdigest()}.py"
    assert path.read_text() == source and module.__file__ == str(path)
    assert fresh_cache.stat().st_mode & 0o077 == 0


def test_a_changed_entry_is_not_loaded(fresh_cache):
    """An entry whose content no longer matches its name is discarded and regenerated."""
    model = flatnr.unicycle.model
    module = kernels.kernel(model, "flat")
    path = module.__file__
    with open(path, "a") as handle:
        handle.write("\nraise SystemExit('tampered')\n")
    kernels._LOADED.clear()
    kernels._BY_KEY.clear()
    again = kernels.kernel(model, "flat")
    assert "tampered" not in open(again.__file__).read()
    assert again.euler is not None


def test_cache_refuses_a_directory_others_can_write(fresh_cache):
    """A cache directory others can write is never read: the process warns and caches in a
    private temporary directory instead; one that is a file is treated the same way."""
    fresh_cache.mkdir(mode=0o700)
    os.chmod(fresh_cache, 0o777)
    with pytest.warns(cache.CacheWarning, match="writable by nobody else"):
        module = kernels.kernel(flatnr.unicycle.model, "direct")
    assert not module.__file__.startswith(str(fresh_cache))
    assert list(fresh_cache.iterdir()) == []


def test_cache_that_is_a_file(tmp_path, monkeypatch):
    path = tmp_path / "a file"
    path.write_text("")
    monkeypatch.setenv("FLATNR_CACHE", str(path))
    monkeypatch.setattr(kernels, "_BY_KEY", {})
    with pytest.warns(cache.CacheWarning):
        module = kernels.kernel(flatnr.unicycle.model, "flat")
    assert module.euler is not None and path.read_text() == ""
    with pytest.raises(PermissionError, match="not a directory of yours"):
        cache.clear()


def test_cache_is_bounded_and_cleared(fresh_cache, monkeypatch):
    """Over FLATNR_CACHE_SIZE the least recently used entries go; clear() empties it."""
    monkeypatch.setenv("FLATNR_CACHE_SIZE", "3000")
    paths = [cache.store(bytes([i]) * 1000, "bin") for i in range(5)]
    entries, size = cache.usage()
    assert size <= 3000 and paths[-1].exists() and not paths[0].exists()
    assert cache.clear() == entries and cache.usage() == (0, 0)


def test_derivations_are_kept_between_processes(fresh_cache):
    """A derived expression is stored once and read back equal (the pickle is verified)."""
    model = flatnr.bicycle.model.with_parameters(l=2.5)
    expected = model.chain.singular_factors
    pickles = list(fresh_cache.glob("*.pickle"))
    assert pickles
    fresh = flatnr.bicycle.model.with_parameters(l=2.5)
    assert fresh.chain.singular_factors == expected
    assert sorted(fresh_cache.glob("*.pickle")) == sorted(pickles)
