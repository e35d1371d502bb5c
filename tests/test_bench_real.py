"""flatnr.bench.real_conditions: the real-conditions target, at a small size (its timings are
reported, never asserted)."""

import math

import numba
import numpy as np

import flatnr
from flatnr import bench, commonroad

WORKERS = (1, min(2, numba.config.NUMBA_NUM_THREADS))


def test_real_conditions_times_the_batch_it_reports():
    """The summary is simulate_batch's with noise and the BMW's limits; the speed-up is the
    ratio of the reported seconds; the batch kernel's thread count is restored."""
    threads = numba.get_num_threads()
    real = bench.real_conditions(runs=6, t_final=2.0, workers=WORKERS)
    assert numba.get_num_threads() == threads
    limits = dict(commonroad.limits())
    del limits["v"]
    assert real["limits"] == limits and set(limits) == {"delta", "omega_delta", "a"}
    summary = flatnr.simulate_batch("bicycle", "spiral", alpha=np.full(6, 30.0), T=0.8,
                                    t_final=2.0, after=2.0, limits=limits,
                                    noise={"px": 0.01, "py": 0.01}, seed=0)
    assert real["diverged"] == int(summary.diverged.sum())
    assert real["worst_max_error"] == float(np.nanmax(summary.max_error))
    assert real["median_saturated"]["omega_delta"] == float(
        np.median(summary.saturated["omega_delta"])) > 0
    assert real["steps"] == 2000 and real["workers"] == list(WORKERS)
    seconds = real["seconds"]
    assert math.isclose(real["speedup"], seconds[str(WORKERS[0])] / seconds[str(WORKERS[-1])])
    assert real["met"]["speedup"] == (real["speedup"] >= bench.TARGETS["real_speedup"])


def test_the_noise_reaches_the_runs():
    """Two seeds of the same noisy batch differ, so the timed runs are noisy ones."""
    options = {"alpha": np.full(2, 30.0), "T": 0.8, "t_final": 2.0, "after": 1.0,
               "limits": bench.real_limits(), "noise": bench.REAL_NOISE}
    first = flatnr.simulate_batch("bicycle", "spiral", seed=0, **options)
    other = flatnr.simulate_batch("bicycle", "spiral", seed=1, **options)
    assert (first.max_error != other.max_error).all()
    assert first.max_error[0] != first.max_error[1]


def test_the_table_shows_the_real_conditions_row():
    real = {"runs": 10_000, "steps": 20_000, "model": "bicycle", "reference": "spiral",
            "workers": [1, 2], "seconds": {"1": 40.0, "2": 21.0}, "speedup": 40.0 / 21.0,
            "diverged": 0}
    line = bench.real_conditions_line(real)
    assert "10000 runs × 20000 steps" in line and "2 workers 21.00 s" in line
    assert "speed-up 1.90×" in line and "1 worker 40.00 s" in line
