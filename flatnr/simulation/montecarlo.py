"""Monte-Carlo studies of one closed loop: drawn parameters and initial states, on any executor.

:func:`flatnr.monte_carlo` draws the parameters of the model (controller and plant together), of
the plant alone (the controller keeps the nominal model: a model mismatch) and the initial
states. It draws every variation up front from ``numpy.random.default_rng(seed)``,
runs :func:`flatnr.simulate` once per draw (serially, or in chunks on any
``concurrent.futures.Executor``) and returns a tidy ``pandas.DataFrame``: one
row per run with the drawn values and the tracking metrics of §V (final error, maximum and
RMS error after a window, whether the run stopped). :func:`run_chunks` is the part that
sends chunks of runs to an executor; :func:`flatnr.simulate_batch` uses it too.

A :class:`flatnr.FlatModel` and a :class:`flatnr.Reference` hold lambdified and compiled
functions that the standard pickle cannot send to another process; :func:`run_chunks`
sends their declarations instead (sympy objects, which pickle) and rebuilds them in the
worker, where the generated code is found again in the cache (``FLATNR_CACHE``, inherited
by the worker processes). That rebuilding is written here by hand: no maintained library
ships it. On a cluster the documented engine is dask.distributed:
``distributed.Client(...).get_executor()``.
"""

import inspect
import math
import pickle

import numpy as np

from ..conditions.plants import SEED_LIMIT
from ..errors import ParameterError, TrajectoryError, require_count, require_number
from ..system.model import FlatModel, _parameter_value
from ..system.names import canonical_initial, initial_keyword
from ..system.references import Reference
from .run import _initial_state, arguments, available_memory, simulate

CHUNKS = 16
"""Without ``chunk``, the runs are split into about this many chunks."""
METRICS = ("final_error", "max_error", "rms_error", "diverged", "failure_time", "failure")
"""The columns of :func:`flatnr.monte_carlo`'s table after the drawn values."""
RUN_BYTES = 4096
"""A generous bound on the memory [bytes] of one run's draws, work item and table row."""
PLANT_PREFIX = "plant_"
"""The columns of the plant's drawn parameters are this prefix and the parameter's name."""
_REBUILT = {}
"""Models and references rebuilt in this (worker) process, by their pickled declaration."""


def _model_declaration(model):
    return pickle.dumps((model.name, model.states, model.inputs, tuple(model.dynamics),
                         tuple(model.flat_output), model.parametrisation, model.parameters,
                         model.own_controllers))


def _reference_declaration(reference):
    if reference.expressions is None:
        return None
    return pickle.dumps((list(reference.expressions), reference.name, reference.start))


def _rebuilt(declaration, build):
    if declaration not in _REBUILT:
        if len(_REBUILT) >= 8:
            _REBUILT.pop(next(iter(_REBUILT)))
        _REBUILT[declaration] = build(pickle.loads(declaration))  # noqa: S301 (ours)
    return _REBUILT[declaration]


def _build_model(declaration):
    name, states, inputs, dynamics, flat_output, parametrisation, parameters, own = declaration
    model = FlatModel(name, states=states, inputs=inputs, dynamics=dynamics,
                      flat_output=flat_output, parametrisation=parametrisation,
                      parameters=parameters)
    model.own_controllers = dict(own)
    return model


def _build_reference(declaration):
    expressions, name, start = declaration
    return Reference.from_expressions(expressions, name=name, start=start)


def _remote(task):
    """A chunk in a worker: ``("done", result)``, or ``("refused", parameter, message)`` for a
    ParameterError (whose two-argument constructor the pickle of exceptions cannot rebuild)."""
    function, model, reference, reference_declaration, chunk, extra = task
    model = _rebuilt(model, _build_model)
    if reference_declaration is not None:
        reference = _rebuilt(reference_declaration, _build_reference)
    try:
        return "done", function(model, reference, chunk, *extra)
    except ParameterError as error:
        return "refused", error.parameter, str(error)[len(error.parameter) + 2:]


def chunk_size(runs, chunk):
    """The checked chunk size: ``chunk``, or ``ceil(runs / CHUNKS)`` when it is None."""
    if chunk is None:
        return max(1, math.ceil(runs / CHUNKS))
    return require_count("chunk", chunk, "the number of runs sent to a worker at once")


def run_chunks(executor, function, model, reference, chunks, *extra):
    """``[function(model, reference, chunk, *extra) for chunk in chunks]``, on ``executor``.

    Parameters
    ----------
    executor : concurrent.futures.Executor or None
        None runs the chunks here, in order; otherwise ``executor.map`` runs them (a
        ``ProcessPoolExecutor``, or ``distributed.Client(...).get_executor()`` on a cluster).
    function : callable
        A module-level function (the workers import it by name).
    model : FlatModel
        Sent as its declaration and rebuilt in the worker (generated code from the cache).
    reference : Reference
        Sent as its sympy expressions; a reference from a callable is sent as it is, which
        needs an executor that serialises closures (dask's does, the standard pickle does
        not).
    chunks : sequence
        The picklable pieces of work.

    Returns
    -------
    list
        The results, in the order of ``chunks``.

    Raises
    ------
    ParameterError
        When ``executor`` has no ``map``, or a chunk raised one (re-raised here).
    """
    if executor is None:
        return [function(model, reference, chunk, *extra) for chunk in chunks]
    if isinstance(executor, type) or not callable(getattr(executor, "map", None)):
        raise ParameterError("executor", f"give a concurrent.futures.Executor (e.g. "
                                         f"ProcessPoolExecutor(2) or a dask Client's "
                                         f"get_executor()), got {executor!r}")
    declaration = _reference_declaration(reference)
    tasks = [(function, _model_declaration(model), None if declaration else reference,
              declaration, chunk, extra) for chunk in chunks]
    results = []
    for outcome in executor.map(_remote, tasks):
        if outcome[0] == "refused":
            raise ParameterError(outcome[1], outcome[2])
        results.append(outcome[1])
    return results


def _bounds(name, spread, nominal, relative):
    """``(low, high)`` from a spread: ± ``spread`` (a fraction of ``nominal`` when
    ``relative``) or an explicit pair."""
    if isinstance(spread, tuple | list):
        if len(spread) != 2:
            raise ParameterError(name, f"give a spread or a pair (low, high), got {spread!r}")
        low, high = (require_number(name, value, "give finite bounds (low, high)",
                                    positive=False) for value in spread)
        if low > high:
            raise ParameterError(name, f"low = {low} is above high = {high}; give (low, high)")
        if not math.isfinite(high - low):
            raise ParameterError(name, f"the range ({low:g}, {high:g}) is wider than the float "
                                       f"range; give narrower bounds")
        return low, high
    width = require_number(name, spread, "give a spread >= 0 or a pair (low, high)",
                           positive=False)
    if width < 0 or (relative and width >= 1):
        allowed = "in [0, 1) (a fraction of the nominal value)" if relative else ">= 0"
        raise ParameterError(name, f"the spread must be {allowed}, got {spread!r}")
    if nominal is None:
        raise ParameterError(name, "has no nominal value to spread around; give a pair "
                                   "(low, high)")
    half = abs(nominal) * width if relative else width
    if not math.isfinite(2 * half):
        raise ParameterError(name, f"the spread {spread!r} is wider than the float range; give "
                                   f"a smaller one")
    return nominal - half, nominal + half


def _spreads(name, given):
    if given is None:
        return {}
    if not isinstance(given, dict):
        raise ParameterError(name, f"give a dict {{name: spread or (low, high)}}, got {given!r}")
    return dict(sorted(given.items()))


def _parameter_bounds(model, parameters, prefix=""):
    """The checked ``{prefix + name: (low, high)}`` of drawn parameters of ``model``."""
    symbols = {symbol.name: symbol for symbol in model.parameters}
    bounds = {}
    for name, spread in parameters.items():
        if name not in symbols:
            raise ParameterError(name, f"not a parameter of the {model.name}; use "
                                       f"{sorted(symbols) or 'none: it has no parameters'}")
        bounds[prefix + name] = _bounds(name, spread, model.parameter_values[symbols[name]],
                                        True)
        for value in bounds[prefix + name]:
            _parameter_value(symbols[name], value)
    return bounds


def _draw_bounds(model, reference, parameters, initial, options):
    """The checked ``{column: (low, high)}`` of the parameters, then the initial values."""
    bounds = _parameter_bounds(model, parameters)
    keywords = [initial_keyword(c) for c in model.chain.z]
    for name in initial:
        if name not in keywords:
            raise ParameterError(name, f"not an initial state of the {model.name}; use "
                                       f"{', '.join(keywords)}")
        if name in options:
            raise ParameterError(name, "is both drawn (initial=) and fixed (a keyword); give "
                                       "it once")
    pairs = {name: spread for name, spread in initial.items()
             if isinstance(spread, tuple | list)}
    nominal = None
    flat = {initial_keyword(c) for c in model.flat_output if c in model.chain.z}
    relative = sorted(name for name in initial if name in flat and name not in pairs)
    if reference.start is None and relative:
        raise ParameterError(relative[0], f"a spread ±{initial[relative[0]]} needs a nominal "
                                          f"start, and the reference {reference.name!r} has "
                                          f"none; give {relative[0]} as (low, high), or build "
                                          f"the reference with start=(…)")
    if len(pairs) < len(initial):
        fixed = {name: value for name, value in options.items() if name in keywords}
        starts = {name: _bounds(name, spread, None, False)[0] for name, spread in pairs.items()}
        nominal = dict(zip(keywords, _initial_state(model, reference, fixed | starts),
                           strict=True))
    for name, spread in initial.items():
        bounds[name] = _bounds(name, spread, None if nominal is None else nominal[name], False)
    return bounds


def _metrics(simulation, after):
    """Final, maximum and RMS tracking error over [``after``, t_final] of a finished run (the
    RMS scaled by the maximum, so that it does not overflow where the maximum does not)."""
    error = simulation.error
    late = error[int(np.searchsorted(simulation.t, after)):]
    largest = float(late.max())
    if not largest > 0:
        return float(error[-1]), largest, largest
    return float(error[-1]), largest, largest * float(np.sqrt(np.mean((late / largest) ** 2)))


def _run_chunk(model, reference, chunk, alpha, T, dt, t_final, controller, after, options):
    """The rows ``(run, *metrics)`` of the runs ``(run, parameters, initial, plant, seed)``
    (``plant``: the drawn parameters of the plant alone)."""
    variants, plants, rows = {}, {}, []
    for run, parameters, initial, plant, seed in chunk:
        key, plant_key = tuple(parameters.items()), tuple(plant.items())
        try:
            if key not in variants:
                variants = {key: model.with_parameters(**parameters) if parameters else model}
            if plant and plant_key not in plants:
                plants = {plant_key: model.with_parameters(**plant)}
            extra = {} if seed is None else {"seed": seed}
            if plant:
                extra["plant"] = plants[plant_key]
            simulation = simulate(variants[key], reference, alpha, T, dt=dt, t_final=t_final,
                                  controller=controller, **options, **initial, **extra)
            rows.append((run, *_metrics(simulation, after), False, math.nan, ""))
        except TrajectoryError as error:
            rows.append((run, math.nan, math.nan, math.nan, True, float(error.time),
                         str(error)))
        except ParameterError as error:
            drawn = ", ".join([f"{name} = {value!r}" for name, value in
                               (parameters | initial).items()]
                              + [f"plant {name} = {value!r}" for name, value in plant.items()])
            raise ParameterError(error.parameter, f"run {run}{f' (drawn {drawn})' * bool(drawn)}"
                                 f": {str(error)[len(error.parameter) + 2:]}") from None
    return rows


def monte_carlo(model, reference, *, alpha, T, runs, seed, parameters=None, initial=None,
                plant_parameters=None, dt=1e-3, t_final=100.0, controller="flat", after=None,
                executor=None, chunk=None, **options):
    """A Monte-Carlo study of one closed loop: ``runs`` draws of parameters and initial states.

    Parameters
    ----------
    model, reference, alpha, T, dt, t_final, controller
        As in :func:`flatnr.simulate` (α > 0, T [s], dt [s], t_final [s]).
    runs : int
        The number of runs, >= 1.
    seed : int
        The seed of ``numpy.random.default_rng``, >= 0.
    parameters : dict, optional
        ``{name: spread}``: each run's value of the parameter ``name`` is uniform in
        ``nominal × (1 ± spread)`` (``{"l": 0.2}``: the wheelbase ±20 %, spread in [0, 1)),
        or ``{name: (low, high)}`` in those bounds. Each drawn value is a model of its own
        (:meth:`flatnr.FlatModel.with_parameters`); the parameter values are run-time
        arguments of the compiled code, so a draw compiles nothing new. The runs are sorted
        by their values before they are chunked, so that equal values share one model.
    initial : dict, optional
        ``{keyword: spread}``: each run's initial value (a keyword of :func:`flatnr.simulate`,
        ``px0`` …) is uniform in ``nominal ± spread`` (absolute, in the state's unit), the
        nominal being what :func:`flatnr.simulate` would start from; or
        ``{keyword: (low, high)}``, which a component of the flat output needs when the
        reference has no start (an expression reference built without ``start=``). The keys
        follow :mod:`flatnr.system.names` (``px0`` or ``p_x0``).
    plant_parameters : dict, optional
        ``{name: spread}`` or ``{name: (low, high)}`` as ``parameters``, drawn for the plant
        alone: the controller keeps ``model`` (its nominal values, or the run's draw of
        ``parameters``) and drives ``model.with_parameters(**draw)`` (the ``plant=`` of
        :func:`flatnr.simulate`, in the compiled core): a model mismatch. Its columns are
        ``plant_`` + name; not together with ``plant=``.
    after : float, optional
        Start of the window of the maximum and RMS errors [s], in [0, t_final]; default
        t_final / 5 (20 s of the paper's 100 s).
    executor : concurrent.futures.Executor, optional
        None runs serially here; otherwise the runs are sent in chunks through
        ``executor.map``: a ``concurrent.futures.ProcessPoolExecutor()`` (any start method:
        a worker runs its runs one after another, so a forked worker never touches the
        OpenMP threads of its parent), a ``ThreadPoolExecutor``, or on a cluster
        dask.distributed,
        ``distributed.Client(...).get_executor()``, whose workers need ``FLATNR_CACHE``.
    chunk : int, optional
        Runs per chunk (default: the runs in about ``CHUNKS`` chunks).
    **options
        Passed to every :func:`flatnr.simulate` call: fixed initial values (``v0=2.0``),
        ``method``, and the rest of its keywords. With ``noise`` among them each run gets
        its own ``seed``, drawn below.

    Every value is drawn before any run, so the table does not depend on the executor or
    the chunk size. ``rng = numpy.random.default_rng(seed)`` draws, in this order: for each
    varied parameter in the alphabetical order of its name, then for each varied initial
    value in the alphabetical order of its keyword, then for each plant parameter in the
    alphabetical order of its name, ``rng.uniform(low, high, runs)`` (a zero spread draws
    too, and gives the nominal value exactly; a plant at the controller's values is the
    controller's model, :func:`flatnr.simulate` without ``plant=``); then, with ``noise``,
    ``rng.integers(flatnr.plants.SEED_LIMIT, size=runs)``, the runs' noise seeds
    (:func:`flatnr.simulate` takes seeds below 2**32).

    Returns
    -------
    pandas.DataFrame
        One row per run (index ``run``, 0 … runs - 1): a column per varied parameter and
        initial value (its draw), one per plant parameter (``plant_l`` …),
        ``noise_seed`` with ``noise``, then ``final_error``
        (‖r - y‖ at t_final), ``max_error`` and ``rms_error`` (over [after, t_final])
        [m for the vehicles], ``diverged`` (the run stopped with a
        :class:`flatnr.TrajectoryError`; its errors are then NaN), ``failure_time`` [s]
        (NaN otherwise) and ``failure`` (the error's message, or "").

    Raises
    ------
    ParameterError
        For a bad argument, named; for a drawn value that the model or
        :func:`flatnr.simulate` refuses, naming the run and its draw.
    """
    import pandas

    if np.ndim(alpha) or np.ndim(T):
        raise ParameterError("alpha" if np.ndim(alpha) else "T",
                             "must be a number; the draws vary parameters and initial states")
    model, reference, (alpha,), (T,), dt, t_final = arguments(model, reference, alpha, T, dt,
                                                              t_final, controller)
    runs = require_count("runs", runs, "the number of draws")
    if runs * RUN_BYTES > available_memory():
        raise ParameterError("runs", f"{runs:.3g} runs would need {runs * RUN_BYTES / 2**30:.3g} "
                                     f"GiB for their draws and rows (at most "
                                     f"{available_memory() / 2**30:.3g} GiB here); give fewer "
                                     f"runs, or split the study")
    seed = require_count("seed", seed, "the seed of numpy.random.default_rng", minimum=0)
    after = t_final / 5 if after is None else require_number(
        "after", after, "the start of the error window [s]", positive=False)
    if not 0 <= after <= t_final:
        raise ParameterError("after", f"must be in [0, t_final = {t_final:g}] s, got {after}")
    size = chunk_size(runs, chunk)
    parameters = _spreads("parameters", parameters)
    initial = canonical_initial(model.chain.z, _spreads("initial", initial))
    options = canonical_initial(model.chain.z, options)
    plant_parameters = _spreads("plant_parameters", plant_parameters)
    if plant_parameters and "plant" in options:
        raise ParameterError("plant_parameters", "draws the parameters of a plant of the "
                                                 "model's own declaration; give it or plant=, "
                                                 "not both")
    keywords = {initial_keyword(c) for c in model.chain.z}
    allowed = set(inspect.signature(simulate).parameters) - set(
        inspect.signature(monte_carlo).parameters) - {"initial"}
    for name in options:
        if name not in keywords | allowed:
            raise ParameterError(name, f"neither a keyword of flatnr.simulate nor an initial "
                                       f"state of the {model.name}; use "
                                       f"{', '.join(sorted(allowed) + sorted(keywords))}")
    bounds = _draw_bounds(model, reference, parameters, initial, options)
    bounds |= _parameter_bounds(model, plant_parameters, PLANT_PREFIX)
    rng = np.random.default_rng(seed)
    columns = {name: rng.uniform(low, high, runs) for name, (low, high) in bounds.items()}
    seeds = rng.integers(SEED_LIMIT, size=runs) if "noise" in options else None
    work = [(run, {name: float(columns[name][run]) for name in parameters},
             {name: float(columns[name][run]) for name in initial},
             {name: float(columns[PLANT_PREFIX + name][run]) for name in plant_parameters},
             None if seeds is None else int(seeds[run])) for run in range(runs)]
    work.sort(key=lambda item: (tuple(item[1].values()), tuple(item[3].values())))
    chunks = [work[first:first + size] for first in range(0, runs, size)]
    results = run_chunks(executor, _run_chunk, model, reference, chunks, float(alpha),
                         float(T), dt, t_final, controller, after, options)
    rows = sorted(row for rows in results for row in rows)
    table = pandas.DataFrame(columns, index=pandas.RangeIndex(runs, name="run"))
    if seeds is not None:
        table["noise_seed"] = seeds
    for i, name in enumerate(METRICS, start=1):
        values = [row[i] for row in rows]
        table[name] = values if name == "failure" else np.array(values)
    return table
