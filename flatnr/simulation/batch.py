"""Many Euler runs of one closed loop, compiled and in parallel over the runs (§V)."""

import multiprocessing
from dataclasses import dataclass

import numpy as np

from ..conditions import plants
from ..errors import ParameterError, require_number
from ..system.model import FlatModel
from ..system.names import initial_keyword
from ..system.references import Reference
from . import kernels
from .montecarlo import chunk_size, run_chunks
from .run import _SINGULAR, SINGULAR_TOLERANCE, _initial_state, _steps, _values, arguments


@dataclass(frozen=True)
class BatchSummary:
    """Per-run summaries of :func:`simulate_batch` (no trajectory is kept).

    Attributes
    ----------
    alpha, T : numpy.ndarray, shape (runs,)
        The speedup and horizon [s] of each run.
    z0 : numpy.ndarray, shape (runs, len(z_names))
        The initial states.
    final_error : numpy.ndarray, shape (runs,)
        ‖r - y‖ at ``t_final`` (NaN for a stopped run).
    max_error : numpy.ndarray, shape (runs,)
        Its maximum over [``after``, t_final] (NaN for a stopped run).
    diverged : numpy.ndarray of bool
        Whether the run stopped (non-finite state or singular set, as
        :class:`flatnr.TrajectoryError` in :func:`flatnr.simulate`).
    singular : numpy.ndarray of bool
        Whether it stopped on the singular set.
    failure_time : numpy.ndarray
        When it stopped [s] (NaN otherwise).
    saturated : dict of str to numpy.ndarray, or None
        Under real conditions, the time [s] each run spent saturated per limited name.
    seeds : numpy.ndarray or None
        The noise seed of each run.
    """

    model: FlatModel
    reference: Reference
    controller: str
    dt: float
    t_final: float
    after: float
    alpha: np.ndarray
    T: np.ndarray
    z0: np.ndarray
    z_names: tuple
    final_error: np.ndarray
    max_error: np.ndarray
    diverged: np.ndarray
    singular: np.ndarray
    failure_time: np.ndarray
    saturated: dict = None
    seeds: np.ndarray = None


_BLOCK_BYTES = 64e6
"""Memory for the tabulated r(t_n + T) of one block of horizons."""
SERIAL_RUNS = 8
"""A batch of at most this many runs goes through the compiled single-run loop, one run after
the other (the same results): compiling the parallel kernel would cost more than it saves."""


def _chunk(model, reference, chunk, dt, t_final, controller, after, options):
    """The per-run results of :func:`simulate_batch` for one chunk ``(alpha, T, seeds,
    initial)``, and the saturated times last."""
    alpha, T, seeds, initial = chunk
    summary = simulate_batch(model, reference, alpha=alpha, T=T, dt=dt, t_final=t_final,
                             controller=controller, after=after, seed=seeds, **options,
                             **initial)
    return tuple(getattr(summary, name) for name in _RESULTS) + (summary.saturated,)


_RESULTS = ("final_error", "max_error", "diverged", "singular", "failure_time")
"""The fields of a BatchSummary that the runs of a chunk give."""


def _serial(euler, z0, blocks, block, alpha, T, dt, r, start, tolerance, parameters, status,
            index, final, worst, last):
    """The generated ``batch`` (:mod:`flatnr.simulation.kernels`), one run after the other."""
    samples = np.empty((0, z0.shape[1]))
    crossings = np.empty(0, dtype=np.int64)
    for i in range(z0.shape[0]):
        status[i], index[i], _, final[i], worst[i] = euler(
            z0[i], blocks[block[i]], r, start, alpha[i], T[i], dt, tolerance, parameters,
            samples, crossings, last[i])


def _serial_real(real, z0, blocks, block, alpha, T, dt, r, start, tolerance, parameters,
                 plant_parameters, low, high, windup, sigma, seeds, delay, status, index, final,
                 worst, last, saturated):
    """The generated ``batch_real`` (:mod:`flatnr.simulation.kernels`), one run after the other."""
    samples = np.empty((0, z0.shape[1]))
    applied = np.empty((0, 0))                 # like ``samples``: empty, nothing is kept
    crossings = np.empty(0, dtype=np.int64)
    for i in range(z0.shape[0]):
        status[i], index[i], _, final[i], worst[i] = real(
            z0[i], blocks[block[i]], r, start, alpha[i], T[i], dt, tolerance, parameters,
            plant_parameters, low, high, windup, sigma, seeds[i], delay, samples, applied,
            saturated[i], crossings, last[i])


def simulate_batch(model, reference, *, alpha, T, dt=1e-3, t_final=100.0, controller="flat",
                   after=None, limits=None, windup="none", noise=None, seed=None, delay=0.0,
                   plant=None, executor=None, chunk=None, **initial):
    """Many Euler runs of one closed loop, compiled and in parallel over the runs (§V).

    Parameters
    ----------
    model, reference, dt, t_final, controller
        As in :func:`flatnr.simulate`.
    alpha, T : float or array_like, shape (runs,)
        Speedups and horizons [s].
    after : float, optional
        Start of the window of the maximum error [s], in [0, t_final]; default 20 s (the
        paper's window of its 100 s runs), or t_final / 5 for a run shorter than 20 s.
    limits, windup, noise, delay, plant
        Real conditions, as in :func:`flatnr.simulate` (a plant must be a FlatModel).
    seed : int or array_like of int, shape (runs,), optional
        One seed per run, or one seed from which the runs' are drawn
        (``numpy.random.SeedSequence(seed).generate_state(runs)``).
    executor : concurrent.futures.Executor, optional
        None runs here; otherwise chunks of runs go through ``executor.map``
        (:func:`flatnr.simulation.montecarlo.run_chunks`), with the same results.
    chunk : int, optional
        Runs per chunk with an executor (default: about
        :data:`flatnr.simulation.montecarlo.CHUNKS` chunks).
    **initial : float or array_like, shape (runs,)
        Initial values by keyword, as in :func:`flatnr.simulate`.

    All of ``alpha``, ``T`` and the initial values are broadcast together to one
    value per run; r(t_n + T) is tabulated once per distinct T. Up to
    :data:`SERIAL_RUNS` runs, and the runs of a worker process of an executor (any start
    method: a forked worker never touches its parent's OpenMP threads), go one after the
    other through the compiled single-run loop (with the same results), so that a small
    batch compiles no parallel kernel.

    Returns
    -------
    BatchSummary

    Raises
    ------
    ParameterError
        For a bad argument, named.
    """
    if "method" in initial:
        raise ParameterError("method", "simulate_batch runs the paper's forward Euler only; "
                                       "use flatnr.simulate for method='accurate'")
    if "barriers" in initial:
        raise ParameterError("barriers", "simulate_batch has no safety filter; use "
                                         "flatnr.simulate(..., barriers=) for each run")
    values = {"alpha": alpha, "T": T, **initial}
    empty = [name for name, value in values.items() if np.size(value) == 0]
    if empty:
        raise ParameterError(empty[0], "is empty; give at least one value (one per run)")
    for name, value in values.items():
        if np.ndim(value) > 1:
            raise ParameterError(name, "must be a number or a 1-D array (one value per run)")
    try:
        arrays = dict(zip(values, np.broadcast_arrays(*map(np.atleast_1d, values.values())),
                          strict=True))
    except ValueError:
        lengths = {name: np.size(value) for name, value in values.items() if np.ndim(value)}
        raise ParameterError(next(iter(lengths)), f"the arrays have different lengths "
                                                  f"{lengths}; give one value per run") from None
    model, reference, alpha, T, dt, t_final = arguments(
        model, reference, arrays.pop("alpha"), arrays.pop("T"), dt, t_final, controller)
    after = (t_final / 5 if t_final < 20.0 else 20.0) if after is None else \
        require_number("after", after, "the start of the max-error window", positive=False)
    if not 0 <= after <= t_final:
        raise ParameterError("after", f"must be in [0, t_final = {t_final:g}] s, got {after}")
    if chunk is not None:
        chunk_size(1, chunk)
    chain = model.chain
    runs = len(alpha)
    columns = [_values(value) for value in arrays.values()]
    z0, starts = np.empty((runs, len(chain.z))), {}
    for i in range(runs):
        run = tuple(column[i] for column in columns)
        if run not in starts:
            starts[run] = _initial_state(model, reference, dict(zip(arrays, run, strict=True)))
        z0[i] = starts[run]
    steps = _steps(t_final, dt, model.chain.m)
    t = np.arange(steps + 1) * dt
    r = kernels.reference_grid(reference, t)
    start = int(np.searchsorted(t, after))
    conditions = plants.conditions(model, dt, limits=limits, windup=windup, noise=noise,
                                   seed=seed, delay=delay, plant=plant)
    plants.check_delay(conditions, steps, delay, dt)
    for start_state in starts.values():
        plants.check_start(model, conditions, start_state)
    if isinstance(conditions.plant, plants.Plant):
        raise ParameterError("plant", "simulate_batch runs compiled plants only (a FlatModel); "
                                      "use flatnr.simulate for a flatnr.plants.Plant")
    seeds = None
    if conditions.active:
        if np.ndim(conditions.seed) and np.shape(conditions.seed) != (runs,):
            raise ParameterError("seed", f"give one seed or one per run ({runs}), got shape "
                                         f"{np.shape(conditions.seed)}")
        if np.ndim(conditions.seed):
            seeds = np.array([plants.check_seed(value) for value in
                              np.broadcast_to(conditions.seed, runs)], dtype=np.int64)
        else:
            source = np.random.SeedSequence(conditions.seed)
            seeds = source.generate_state(runs).astype(np.int64)
    if executor is not None:
        size = chunk_size(runs, chunk)
        pieces = [slice(first, first + size) for first in range(0, runs, size)]
        options = dict(limits=limits, windup=windup, noise=noise, delay=delay, plant=plant)
        results = run_chunks(executor, _chunk, model, reference,
                             [(alpha[piece], T[piece], None if seeds is None else seeds[piece],
                               {name: value[piece] for name, value in arrays.items()})
                              for piece in pieces],
                             dt, t_final, controller, after, options)
        final, worst, diverged, singular, failure = (
            np.concatenate(column) for column in zip(*(r[:-1] for r in results), strict=True))
        saturated = None if seeds is None else {
            name: np.concatenate([r[-1][name] for r in results]) for name in results[0][-1]}
        return BatchSummary(
            model=model, reference=reference, controller=controller, dt=dt, t_final=t_final,
            after=after, alpha=alpha, T=T, z0=z0,
            z_names=tuple(initial_keyword(c)[:-1] for c in chain.z), final_error=final,
            max_error=worst, diverged=diverged, singular=singular, failure_time=failure,
            saturated=saturated, seeds=seeds)
    if conditions.active:
        target = conditions.plant or model
        kernel = kernels.real(model, controller, target)
        counts = np.zeros((runs, len(conditions.low)), dtype=np.int64)
    else:
        kernel = kernels.kernel(model, controller)
    status, index = np.zeros(runs, dtype=np.int64), np.zeros(runs, dtype=np.int64)
    final, worst, last = np.empty(runs), np.empty(runs), np.empty((runs, len(chain.z)))
    horizons, block = np.unique(T, return_inverse=True)
    # A worker process of an executor runs its runs one after the other: the executor is
    # already parallel, and a forked worker must not touch the OpenMP threads of its parent.
    parallel = runs > SERIAL_RUNS and multiprocessing.parent_process() is None
    width = len(model.controllers.reference_symbols(controller))
    size = max(1, int(_BLOCK_BYTES // ((steps + 1) * width * 8)))
    for first in range(0, len(horizons), size):
        chosen = horizons[first:first + size]
        grids = kernels.reference_inputs(model, controller, reference, t[None, :],
                                         chosen[:, None])
        members = np.flatnonzero((block >= first) & (block < first + len(chosen)))
        outputs = (np.empty(len(members), dtype=np.int64), np.empty(len(members), dtype=np.int64),
                   np.empty(len(members)), np.empty(len(members)),
                   np.empty((len(members), len(chain.z))))
        if seeds is None:
            call = (z0[members], grids, block[members] - first, alpha[members],
                         T[members], dt, r, start, SINGULAR_TOLERANCE,
                         model.numeric.parameter_array, *outputs)
            if parallel:
                kernel.batch(*call)
            else:
                _serial(kernel.euler, *call)
        else:
            saturation = np.zeros((len(members), len(conditions.low)), dtype=np.int64)
            call = (z0[members], grids, block[members] - first, alpha[members],
                         T[members], dt, r, start, SINGULAR_TOLERANCE,
                         model.numeric.parameter_array, target.numeric.parameter_array,
                         conditions.low, conditions.high, conditions.windup,
                         conditions.sigma, seeds[members], conditions.delay, *outputs,
                         saturation)
            if parallel:
                kernel.batch_real(*call)
            else:
                _serial_real(kernel.real, *call)
            counts[members] = saturation
        for array, output in zip((status, index, final, worst, last), outputs, strict=True):
            array[members] = output
    diverged = status != 0
    final[diverged] = np.nan
    worst[diverged | (start > steps)] = np.nan
    return BatchSummary(
        model=model, reference=reference, controller=controller, dt=dt, t_final=t_final,
        after=after, alpha=alpha, T=T, z0=z0,
        z_names=tuple(initial_keyword(c)[:-1] for c in chain.z),
        final_error=final, max_error=worst, diverged=diverged, singular=status == _SINGULAR,
        failure_time=np.where(diverged, index * dt, np.nan),
        saturated=None if seeds is None else plants.saturated_seconds(conditions, counts, dt),
        seeds=seeds)
