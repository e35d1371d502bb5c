"""Property tests of the real-conditions, barrier and Monte-Carlo arguments with careless
input (hypothesis).

Contract: a call returns a finite result, or raises ParameterError naming one of its
arguments (``parameter: message``, one line); nothing else. Every example that failed once
is kept as an ``@example``.
"""

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

import flatnr
from flatnr import barriers

TINY = 0.02
"""The horizon [s] of the fuzzed runs."""
BOUNDS = st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True),
                   st.floats(-10, 10), st.integers(-10**400, 10**400), st.booleans(),
                   st.text(max_size=1))
NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-1, 1),
                    st.integers(-3, 3), st.none(), st.text(max_size=1), st.booleans())
NAMES = st.sampled_from(["a", "omega_delta", "v", "delta", "px", "p_x", "acc", 1])


def assert_refusal(error, names):
    assert error.parameter in names, error
    text = str(error)
    assert text.startswith(f"{error.parameter}: ") and "\n" not in text


@settings(max_examples=60, deadline=None)
@given(limits=st.one_of(st.none(), st.dictionaries(NAMES, st.tuples(BOUNDS, BOUNDS),
                                                   max_size=2)),
       windup=st.sampled_from(["none", "clamp", "reinit", "clip", None]),
       noise=st.one_of(st.none(), st.dictionaries(NAMES, NUMBERS, max_size=2)),
       seed=st.one_of(st.none(), st.integers(-2, 2**33), st.just([1, 2]), st.just(1.0)),
       delay=NUMBERS)
@example(limits={"a": (-10**400, 1.0)}, windup="none", noise=None, seed=None, delay=0.0)
@example(limits=None, windup="none", noise=None, seed=None, delay=1e300)
@example(limits=None, windup="none", noise=None, seed=None, delay=10.0)
@example(limits=None, windup="none", noise=None, seed=None, delay=4e-4)
def test_real_conditions(limits, windup, noise, seed, delay):
    names = {"limits", "windup", "noise", "seed", "delay"} | set(noise or {})
    try:
        run = flatnr.simulate("bicycle", "sine", 30.0, 0.8, t_final=TINY, limits=limits,
                              windup=windup, noise=noise, seed=seed, delay=delay)
    except flatnr.ParameterError as error:
        assert_refusal(error, names)
        return
    except flatnr.TrajectoryError as error:
        assert np.all(np.isfinite(error.state))
        return
    assert np.all(np.isfinite(run.z))
    assert run.applied is None or np.all(np.isfinite(run.applied))
    assert all(math.isfinite(seconds) for seconds in run.saturated.values())


COORDINATES = st.one_of(st.lists(NUMBERS, min_size=0, max_size=3),
                        st.lists(st.floats(-1e300, 1e300), min_size=2, max_size=2),
                        st.just({1, 0}), st.just("xy"), NUMBERS)


@settings(max_examples=150, deadline=None)
@given(kind=st.sampled_from(["HalfPlane", "Disc"]), point=COORDINATES, size=NUMBERS,
       gains=st.one_of(st.none(), NUMBERS, st.lists(NUMBERS, max_size=3)))
@example(kind="Disc", point=[0.0, 0.0], size=1e200, gains=None)
@example(kind="HalfPlane", point={1, 0}, size=1.0, gains=None)
def test_barrier_constructors(kind, point, size, gains):
    """A barrier is refused by name, or h(y) is finite at a finite flat output."""
    try:
        barrier = getattr(barriers, kind)(point, size, gains=gains)
    except flatnr.ParameterError as error:
        assert_refusal(error, {"normal", "offset", "centre", "radius", "gains"}
                       | {f"{name}[{i}]" for name in ("normal", "centre", "gains")
                          for i in range(3)})
        return
    import sympy as sp

    y = sp.symbols(f"y:{barrier.dimension}")
    value = float(barrier.function(y).subs(dict.fromkeys(y, 1.0)))
    assert math.isfinite(value)


@settings(max_examples=4, deadline=None)
@given(normal=st.sampled_from([(1e200, 0.0), (1e-300, 0.0), (0.0, -3.0)]),
       offset=st.sampled_from([0.0, 5.0]))
@example(normal=(1e200, 0.0), offset=0.0)
def test_barrier_runs_are_finite_and_safe(normal, offset):
    """Half-planes the sine start satisfies: the run is finite and h stays >= 0 up to the
    Euler O(dt) (relative to the normal's scale)."""
    barrier = barriers.HalfPlane(normal, offset * max(map(abs, normal)))
    run = flatnr.simulate("bicycle", "sine", 30.0, 0.8, t_final=TINY, barriers=barrier)
    assert np.all(np.isfinite(run.z))
    assert np.all(run.barrier[:, 0] / max(map(abs, normal)) >= -1e-6)


SPREADS = st.one_of(NUMBERS, st.tuples(NUMBERS, NUMBERS), st.just((-1e308, 1e308)),
                    st.just(1e308))


@settings(max_examples=40, deadline=None)
@given(runs=st.one_of(st.integers(-1, 3), st.just(2.0)),
       initial=st.one_of(st.none(), st.dictionaries(st.sampled_from(["px0", "theta0", "p0"]),
                                                    SPREADS, max_size=1)),
       parameters=st.one_of(st.none(), st.dictionaries(st.sampled_from(["l", "L"]), SPREADS,
                                                       max_size=1)),
       chunk=st.one_of(st.none(), st.integers(-1, 2)),
       executor=st.sampled_from([None, "threads", ThreadPoolExecutor, 2]),
       extra=st.sampled_from([{}, {"colour": 1}, {"noise": {"px": 0.01}}, {"delay": 10.0}]))
@example(runs=1, initial={"px0": (-1e308, 1e308)}, parameters=None, chunk=None,
         executor=None, extra={})
@example(runs=1, initial={"px0": 1e308}, parameters=None, chunk=None, executor=None,
         extra={})
@example(runs=2, initial=None, parameters=None, chunk=None, executor=ThreadPoolExecutor,
         extra={})
@example(runs=1, initial=None, parameters=None, chunk=None, executor=None,
         extra={"colour": 1})
def test_monte_carlo_arguments(runs, initial, parameters, chunk, executor, extra):
    names = {"runs", "chunk", "executor", "initial", "parameters", "delay", "l", "L", "p0",
             *extra, *(initial or {})}
    pool = ThreadPoolExecutor(2) if executor == "threads" else None
    try:
        table = flatnr.monte_carlo("bicycle", "sine", alpha=30.0, T=0.8, t_final=TINY,
                                   runs=runs, seed=0, initial=initial, parameters=parameters,
                                   chunk=chunk, executor=pool or executor, **extra)
    except flatnr.ParameterError as error:
        assert_refusal(error, names)
        return
    finally:
        if pool is not None:
            pool.shutdown()
    assert len(table) == runs
    finished = ~table["diverged"]
    assert np.all(np.isfinite(table.loc[finished, ["final_error", "max_error", "rms_error"]]))


@settings(max_examples=25, deadline=None)
@given(seed=st.one_of(st.none(), st.integers(-1, 3), st.lists(st.integers(0, 3), max_size=3),
                      st.just([[1, 2]])),
       chunk=st.one_of(st.none(), st.integers(-1, 2), st.just("a")),
       delay=st.sampled_from([0.0, 1e-3, 5.0, 1e300]))
@example(seed=[1, 2, 3], chunk=None, delay=0.0)
@example(seed=[[1, 2]], chunk=None, delay=0.0)
@example(seed=None, chunk=0, delay=0.0)
@example(seed=None, chunk=None, delay=1e300)
def test_simulate_batch_arguments(seed, chunk, delay):
    try:
        summary = flatnr.simulate_batch("bicycle", "sine", alpha=[30.0, 31.0], T=0.8,
                                        t_final=TINY, after=0.0, noise={"px": 0.01},
                                        seed=seed, chunk=chunk, delay=delay)
    except flatnr.ParameterError as error:
        assert_refusal(error, {"seed", "chunk", "delay"})
        return
    assert np.all(np.isfinite(summary.final_error[~summary.diverged]))
    assert summary.seeds.shape == (2,)
