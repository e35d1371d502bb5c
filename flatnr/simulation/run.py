"""Closed-loop simulation of a flat model under an NR controller (§V).

:func:`simulate` runs one closed loop by forward Euler in the compiled core of
:mod:`flatnr.simulation.kernels` (the paper's scheme) or by DOP853 (``method="accurate"``), and
returns a :class:`Simulation`. Its derived quantities (inputs, Ψ, the prediction,
the reference and the tracking error) are computed when first read.
"""

import difflib
import inspect
import math
import os
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..conditions import plants
from ..errors import ParameterError, TrajectoryError, require_number
from ..system import catalogue
from ..system.model import FlatModel
from ..system.names import canonical_initial, initial_keyword
from ..system.references import Reference, get_reference
from . import kernels

METHODS = ("euler", "accurate")
SINGULAR_TOLERANCE = 1e-9
"""A state with a singular factor below this in magnitude is on the singular set."""
MEMORY_FRACTION = 0.5
"""At most this fraction of the available memory goes to the samples of one run."""
ACCURATE_STEPS = 1_000_000
"""The most DOP853 steps :func:`simulate` lets ``method="accurate"`` take."""
_FINITE, _NON_FINITE, _SINGULAR = 0, 2, 3
"""The statuses of :mod:`flatnr.simulation.kernels`'s loop."""


def _state_text(model, z):
    return ", ".join(f"{initial_keyword(c)[:-1]} = {value:.6g}"
                     for c, value in zip(model.chain.z, z, strict=True))


def _non_finite(model, controller, z, r_ahead, alpha, T, dt):
    """The first non-finite component of the Euler step from ``z``, and its value."""
    with np.errstate(all="ignore"):
        try:
            rates = model.numeric.closed_loop(controller)(*z, *r_ahead, alpha, T)
        except (ArithmeticError, ValueError):
            rates = [math.nan] * len(z)
        step = [value + dt * rate for value, rate in zip(z, rates, strict=True)]
    for c, value in zip(model.chain.z, step, strict=True):
        if not math.isfinite(value):
            return initial_keyword(c)[:-1], value
    return None, math.nan


def _fail(model, controller, reference, n, last, status, alpha, T, dt):
    """TrajectoryError for a kernel status at step ``n`` (``last`` = z_(n-1))."""
    time = n * dt
    if status == _SINGULAR:
        what = ("reached the singular set "
                + " or ".join(f"{factor} = 0" for factor in model.chain.singular_factors)
                + f" of det(∂g/∂u_d) at t = {time:.6g} s")
    else:
        ahead = model.controllers.reference_order(controller) is None
        try:
            r_ahead = model.numeric.reference_reader(controller, reference)((n - 1) * dt, T)
            bad_reference = not all(math.isfinite(value) for value in r_ahead)
        except (ArithmeticError, ValueError):
            bad_reference = True
        if bad_reference:
            when, what = ((n - 1) * dt + T, "r(t+T)") if ahead else ((n - 1) * dt,
                                                                    "its derivatives")
            raise TrajectoryError(f"the reference {reference.name!r} is not finite (or not "
                                  f"defined) at t = {when:.6g} s, where the loop "
                                  f"needs {what}; check its expressions", time - dt,
                                  np.asarray(last))
        name, value = _non_finite(model, controller, last, r_ahead, alpha, T, dt)
        what = (f"diverged: {name} became {value} at t = {time:.6g} s" if name else
                f"diverged (non-finite state) at t = {time:.6g} s")
    raise TrajectoryError(f"the closed loop {what}; the last finite state, at t = "
                          f"{time - dt:.6g} s: {_state_text(model, last)}", time,
                          np.asarray(last))


def _check_finite(name, values, t):
    """``values`` (len(t), …) if all finite, else TrajectoryError naming ``name`` and when."""
    bad = ~np.isfinite(values)
    if bad.any():
        n = int(np.argmax(bad.reshape(len(t), -1).any(axis=1)))
        raise TrajectoryError(f"{name} is not finite at t = {t[n]:.6g} s "
                              f"({values[n].tolist()})", float(t[n]), np.asarray(values[n]))
    return values


@dataclass(frozen=True)
class Simulation:
    """A closed-loop run of :func:`simulate`: samples at the times ``t``.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Sample times [s], ``n dt``.
    z : numpy.ndarray, shape (N, len(z_names))
        Closed-loop state (model state, then extended inputs).
    inputs : numpy.ndarray, shape (N, len(input_names))
        The model inputs u.
    w : numpy.ndarray, shape (N, len(w_names))
        The flat state Ψ(z).
    r : numpy.ndarray, shape (N, m)
        The reference r(t).
    prediction : numpy.ndarray, shape (N, m)
        ŷ(t+T) = g(z); :attr:`prediction_error` is r(t+T) - ŷ(t+T).
    error : numpy.ndarray, shape (N,)
        The tracking error ‖r(t) - y(t)‖ [m for the vehicles].
    singular_crossings : tuple of float
        Times at which the singular product of ∂g/∂u_d changed sign between two
        samples (the Euler map steps across the singular set in the paper's transients).
    applied : numpy.ndarray, shape (N, len(input_names)), or None
        Under real conditions, the inputs the plant received (clipped, delayed); then
        also ``inputs``. None for the paper's loop.
    saturated : dict of str to float
        Time [s] spent saturated per limited name: steps at which the input or state was
        at or beyond a bound (clipped, or held exactly at it, as a clamped integrator is),
        times dt.
    seed : int or None
        The seed of the measurement noise.
    plant_state : numpy.ndarray or None
        The state of a :class:`flatnr.conditions.plants.Plant` (z then holds what it showed the
        controller, without noise, and the controller's integrators).
    barriers : tuple of flatnr.barriers.Barrier
        The safety filter's constraints (empty without one); :attr:`barrier` holds h(t).

    Derived arrays are computed when first read; a non-finite value in one raises
    :class:`flatnr.TrajectoryError`.
    """

    model: FlatModel
    reference: Reference
    controller: str
    method: str
    alpha: float
    T: float
    dt: float
    t: np.ndarray
    z: np.ndarray
    singular_crossings: tuple
    applied: np.ndarray = None
    saturated: dict = field(default_factory=dict)
    seed: int = None
    plant_state: np.ndarray = None
    barriers: tuple = ()

    def __repr__(self):
        """One line: the run's model, reference, controller, α, T, dt, horizon, samples and
        its final and maximum tracking error (in the flat output's declared unit)."""
        unit = f" {self.model.error_unit}" if self.model.error_unit else ""
        try:
            error = self.error
            errors = f"final error {error[-1]:.3g}{unit}, max error {error.max():.3g}{unit}"
        except TrajectoryError:
            errors = "the tracking error is not finite"
        return (f"<Simulation {self.model.name} tracking {self.reference.name}: "
                f"{self.controller} controller, alpha={self.alpha:g}, T={self.T:g}, "
                f"dt={self.dt:g}, t_final={self.t[-1]:g}, {len(self.t)} samples, {errors}>")

    @cached_property
    def barrier(self):
        """h(y(t)) of each barrier, shape (N, len(barriers)): >= 0 where it holds."""
        from ..conditions import barriers

        return barriers.values(self, self.barriers)

    @property
    def z_names(self):
        """Names of the components of z (the initial-value keywords without the 0)."""
        return tuple(initial_keyword(c)[:-1] for c in self.model.chain.z)

    @property
    def input_names(self):
        """Names of the model inputs."""
        return tuple(u.name for u in self.model.inputs)

    @property
    def w_names(self):
        """Names of the components of w = (ỹ, ν)."""
        return tuple(s.name for s in self.model.chain.w)

    def state(self, name):
        """The samples of the closed-loop state component ``name``."""
        return self.z[:, self._index(self.z_names, name, "state")]

    def input(self, name):
        """The samples of the model input ``name``."""
        return self.inputs[:, self._index(self.input_names, name, "input")]

    @staticmethod
    def _index(names, name, what):
        if name not in names:
            raise ParameterError("name", f"{name!r} is not a{'n' * (what == 'input')} {what}; "
                                         f"use one of {', '.join(names)}")
        return names.index(name)

    @cached_property
    def reference_ahead(self):
        """r(t+T) at the samples, shape (N, m): what the controller aims at."""
        return kernels.reference_grid(self.reference, self.t + self.T)

    @cached_property
    def reference_inputs(self):
        """The reference as the controller reads it at the samples: :attr:`reference_ahead`
        for a law of the reference ahead, r(t) … r^(q)(t) (shape (N, (q + 1) m),
        :func:`flatnr.simulation.kernels.reference_inputs`) for "flat-ff"."""
        if self.model.controllers.reference_order(self.controller) is None:
            return self.reference_ahead
        return kernels.reference_inputs(self.model, self.controller, self.reference, self.t,
                                        self.T)

    @cached_property
    def controls(self):
        """u̇_d of the controller at the samples, shape (N, m)."""
        values = self.model.numeric.controls(self.controller, self.z.T, self.reference_inputs.T,
                                             self.alpha, self.T).T
        return _check_finite("the controls u̇_d", values, self.t)

    @cached_property
    def inputs(self):
        if self.applied is not None:
            return self.applied
        values = self.model.numeric.inputs(self.z.T, self.controls.T).T
        return _check_finite("the inputs", values, self.t)

    @cached_property
    def w(self):
        return _check_finite("Ψ(z)", self.model.numeric.psi(self.z.T).T, self.t)

    @cached_property
    def r(self):
        return _check_finite("the reference", kernels.reference_grid(self.reference, self.t),
                             self.t)

    @cached_property
    def prediction(self):
        values = self.model.numeric.predictor(self.z.T, self.T).T
        return _check_finite("the prediction ŷ(t+T)", values, self.t)

    @cached_property
    def error(self):
        chain = self.model.chain
        position = self.z[:, [chain.z.index(c) for c in self.model.flat_output]] \
            if all(c in chain.z for c in self.model.flat_output) else self.w[:, :chain.m]
        difference = self.r - position
        distance = np.abs(difference[:, 0]) if difference.shape[1] == 1 else \
            np.hypot.reduce(difference, axis=1)
        return _check_finite("the tracking error", distance, self.t)

    @property
    def prediction_error(self):
        """e = r(t+T) - ŷ(t+T) at the samples, shape (N, m): the error the NR law acts on
        (§III-B's V = ½‖e‖²)."""
        return self.reference_ahead - self.prediction


def _initial_state(model, reference, initial):
    """z0 from the keywords ``initial``, the paper's defaults and the reference's start."""
    chain = model.chain
    initial = canonical_initial(chain.z, initial)
    allowed = [initial_keyword(c) for c in chain.z]
    unknown = sorted(set(initial) - set(allowed))
    if unknown:
        keywords = [name for name in inspect.signature(simulate).parameters if name != "initial"]
        close = difflib.get_close_matches(str(unknown[0]), keywords, n=1)
        hint = f" (or did you mean the keyword {close[0]}=?)" if close else ""
        raise ParameterError(unknown[0], f"not an initial state of the {model.name}; "
                                         f"use {', '.join(allowed)}{hint}")
    setting = catalogue.setting(model)
    defaults = {} if setting is None else setting.initial
    flat = list(model.flat_output)
    values = {}
    for c, key in zip(chain.z, allowed, strict=True):
        if key in initial:
            values[c] = require_number(key, initial[key], "give a finite initial value",
                                       positive=False)
        elif c in defaults:
            values[c] = float(defaults[c])
        elif c in flat and reference.start is not None:
            values[c] = reference.start[flat.index(c)]
        elif c in flat:
            keys = ", ".join(initial_keyword(f) for f in flat if f in chain.z)
            raise ParameterError(key, f"the reference {reference.name!r} has no start; give "
                                      f"{keys}, or build the reference with start=(…)")
        else:
            raise ParameterError(key, f"the {model.name} has no default for {c}; give {key}")
    z0 = tuple(values[c] for c in chain.z)
    if not abs(model.numeric.singular_product()(*z0)) >= SINGULAR_TOLERANCE:
        factors = [f for f in chain.singular_factors
                   if abs(float(f.subs(values).subs(model.parameter_values))) < SINGULAR_TOLERANCE]
        keys = ", ".join(sorted({initial_keyword(c) for f in factors for c in f.free_symbols
                                 if c in values}))
        raise ParameterError(keys or "initial", f"the initial state is on the singular set "
                             f"{' or '.join(f'{f} = 0' for f in factors)} of det(∂g/∂u_d); "
                             f"choose {keys} away from it")
    return z0


def available_memory():
    """The memory [bytes] one call may fill: :data:`MEMORY_FRACTION` of what is free."""
    try:
        available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        available = 8 * 2**30
    return MEMORY_FRACTION * available


def _steps(t_final, dt, width):
    """The number of steps; ParameterError when there is none or the samples would not fit."""
    steps = round(t_final / dt)
    if steps < 1:
        raise ParameterError("t_final", f"t_final = {t_final:g} s is shorter than one step "
                                        f"dt = {dt:g} s; give t_final >= dt")
    needed = (steps + 1) * (width + 1) * 8.0
    if needed > available_memory():
        raise ParameterError("t_final, dt", f"t_final / dt = {steps:.3g} steps would need "
                                            f"{needed / 2**30:.3g} GiB of memory for the "
                                            f"samples (at most "
                                            f"{available_memory() / 2**30:.3g} GiB "
                                            f"here); increase dt or reduce t_final")
    return steps


def _values(value):
    """A number or an array as a list of Python values (for the messages of require_number)."""
    if isinstance(value, np.ndarray):
        return [value.item()] if value.ndim == 0 else value.tolist()
    return [value]


def arguments(model, reference, alpha, T, dt, t_final, controller):
    """The model and reference objects and the checked numbers (ParameterError if bad)."""
    model = catalogue.get_model(model)
    reference = get_reference(reference)
    found = catalogue.setting(model)
    hint = "" if found is None else f"; the paper takes {{}} = {{}} for the {model.name}"
    alpha = [require_number("alpha", value, "the speedup must be positive"
                            + hint.format("alpha", getattr(found, "alpha", None)))
             for value in _values(alpha)]
    T = [require_number("T", value, "the prediction horizon must be positive"
                        + hint.format("T", getattr(found, "T", None)))
         for value in _values(T)]
    dt = require_number("dt", dt, "the Euler step must be positive; the paper takes 0.001")
    t_final = require_number("t_final", t_final, "the horizon must be positive")
    if dt >= min(T):
        raise ParameterError("dt", f"dt = {dt} must be smaller than the prediction horizon "
                                   f"T = {min(T)}; reduce dt")
    model.controllers.check(controller)
    if reference.m != model.chain.m:
        raise ParameterError("reference", f"has {reference.m} components, the {model.name}'s "
                                          f"flat output has {model.chain.m}")
    return model, reference, np.array(alpha), np.array(T), dt, t_final


def _euler(model, controller, reference, z0, alpha, T, dt, steps):
    """Forward Euler z_(n+1) = z_n + dt F(z_n, r(t_n + T)) in the compiled core (r(t_n) …
    r^(q)(t_n) for a law of the reference's derivatives)."""
    samples, last = np.empty((steps + 1, len(z0))), np.empty(len(z0))
    crossings = np.empty(steps, dtype=np.int64)
    empty = np.empty((0, model.chain.m))
    if reference.expressions is None:
        r_ahead = kernels.reference_inputs(model, controller, reference,
                                           np.arange(steps + 1) * dt, T)
        status, index, found, _, _ = kernels.kernel(model, controller).euler(
            np.array(z0), r_ahead, empty, 0, alpha, T, dt, SINGULAR_TOLERANCE,
            model.numeric.parameter_array, samples, crossings, last)
    else:
        status, index, found, _, _ = kernels.fused(model, controller, reference).euler(
            np.array(z0), steps, empty, 0, alpha, T, dt, SINGULAR_TOLERANCE,
            model.numeric.parameter_array, samples, crossings, last)
    if status:
        _fail(model, controller, reference, index, last, status, alpha, T, dt)
    return samples, tuple(int(n) * dt for n in crossings[:found])


class _TooStiff(Exception):
    pass


def _accurate(model, controller, reference, z0, alpha, T, dt, steps):
    """DOP853 with tight tolerances on the same closed loop, sampled on the Euler grid."""
    k = model.chain.k
    gain = alpha * math.factorial(k + 1) / T ** (k + 1)
    fastest = max(abs(np.roots([1.0] + [gain * T**i / math.factorial(i)
                                        for i in range(k + 1, -1, -1)])))
    estimate = fastest * steps * dt / 3.0
    if estimate > ACCURATE_STEPS:
        raise ParameterError("alpha", f"method='accurate' would take about {estimate:.2g} "
                                      f"DOP853 steps: the linear chain's fastest mode "
                                      f"(roots of P_alpha, §III-A) decays at {fastest:.3g} 1/s, "
                                      f"over t_final = {steps * dt:g} s, and at most "
                                      f"{ACCURATE_STEPS:.0e} are allowed; reduce alpha or "
                                      f"t_final, or use method='euler' with dt < "
                                      f"{2 / fastest:.2g} s")
    import scipy.integrate

    times = np.arange(steps + 1) * dt
    field = model.numeric.closed_loop(controller)
    read = model.numeric.reference_reader(controller, reference)
    budget = [12 * ACCURATE_STEPS]

    def rate(time, state):
        budget[0] -= 1
        if budget[0] < 0:
            raise _TooStiff(time)
        return field(*state, *read(time, T), alpha, T)

    try:
        solution = scipy.integrate.solve_ivp(rate, (0.0, times[-1]), z0, method="DOP853",
                                             t_eval=times, rtol=1e-11, atol=1e-11)
    except _TooStiff as stiff:
        raise TrajectoryError(f"method='accurate' stopped at t = {stiff.args[0]:.6g} s after "
                              f"{12 * ACCURATE_STEPS:.0e} evaluations: the closed loop is too "
                              f"stiff for DOP853; reduce alpha, or use method='euler'",
                              stiff.args[0], np.asarray(z0)) from None
    except (ArithmeticError, ValueError):
        raise TrajectoryError(f"the closed loop diverged (an evaluation failed); start: "
                              f"{_state_text(model, z0)}", math.nan, np.asarray(z0)) from None
    if solution.status != 0:
        raise TrajectoryError(f"the closed loop could not be integrated beyond "
                              f"t = {solution.t[-1]:.6g} s ({solution.message}); last state: "
                              f"{_state_text(model, solution.y[:, -1])}",
                              float(solution.t[-1]), solution.y[:, -1])
    samples = solution.y.T
    _check_finite("the state z", samples, times)
    singular = model.numeric.singular_product()
    products = np.array([singular(*state) for state in samples])
    on = np.flatnonzero(~(np.abs(products) >= SINGULAR_TOLERANCE))
    if on.size:
        _fail(model, controller, reference, int(on[0]), samples[max(on[0] - 1, 0)], _SINGULAR,
              alpha, T, dt)
    crossings = times[1:][np.diff(np.sign(products)) != 0]
    return samples, tuple(float(time) for time in crossings)


def _real(model, controller, reference, z0, alpha, T, dt, steps, conditions):
    """The loop of :mod:`flatnr.conditions.plants` in the compiled core, or in Python for a
    Plant."""
    r_ahead = kernels.reference_inputs(model, controller, reference, np.arange(steps + 1) * dt, T)
    seed = conditions.seed
    if seed is None:
        seed = int(np.random.default_rng().integers(plants.SEED_LIMIT)) if conditions.noisy \
            else 0
    if isinstance(conditions.plant, plants.Plant):
        status, index, samples, applied, states, counts, crossings = plants.python_loop(
            model, controller, conditions, np.array(z0), r_ahead, alpha, T, dt, seed)
        if status:
            _fail(model, controller, reference, index, samples[-1], status, alpha, T, dt)
        return samples, crossings, dict(applied=applied, plant_state=states, seed=seed,
                                        saturated=plants.saturated_seconds(conditions,
                                                                           counts, dt))
    plant = conditions.plant or model
    samples, last = np.empty((steps + 1, len(z0))), np.empty(len(z0))
    applied = np.empty((steps + 1, len(model.inputs)))
    crossings, counts = np.empty(steps, dtype=np.int64), np.zeros(len(conditions.low), np.int64)
    status, index, found, _, _ = kernels.real(model, controller, plant).real(
        np.array(z0), r_ahead, np.empty((0, model.chain.m)), 0, alpha, T, dt,
        SINGULAR_TOLERANCE, model.numeric.parameter_array, plant.numeric.parameter_array,
        conditions.low, conditions.high, conditions.windup, conditions.sigma, seed,
        conditions.delay, samples, applied, counts, crossings, last)
    if status:
        _fail(model, controller, reference, index, last, status, alpha, T, dt)
    return samples, crossings[:found], dict(
        applied=applied, seed=seed if conditions.noisy else None,
        saturated=plants.saturated_seconds(conditions, counts, dt))


def simulate(model, reference, alpha, T, *, dt=1e-3, t_final=100.0, controller="flat",
             method="euler", limits=None, windup="none", noise=None, seed=None, delay=0.0,
             plant=None, barriers=None, **initial):
    """Simulate ``model`` tracking ``reference`` under an NR ``controller`` (§V).

    Parameters
    ----------
    model : FlatModel or str
        The model, or the name of one of the paper's ("unicycle", "bicycle").
    reference : Reference or str
        r(t) for the flat output, or "sine" / "spiral" (§V).
    alpha : float
        The speedup α > 0 (the paper's: :data:`flatnr.paper.scenarios.SETTINGS`).
    T : float
        The prediction horizon [s], > dt.
    dt : float
        The Euler step and sample interval [s] (the paper's 1e-3).
    t_final : float
        The horizon of the run [s], >= dt.
    controller : str
        One of :data:`flatnr.system.controllers.CONTROLLERS`, or a law the model was given by
        :meth:`flatnr.FlatModel.with_controller`; "flat-ff" reads the reference's derivatives
        r … r^(k+2) at t (``reference.derivatives``) instead of r(t+T).
    method : str
        "euler" (the paper's forward Euler, compiled) or "accurate" (DOP853, rtol 1e-11).
    limits : dict, optional
        ``{name: (low, high)}`` (None for no bound) on inputs (``"a"``, ``"omega_delta"``)
        and model states (``"v"``, ``"delta"``), applied in the plant: it receives the
        clipped input, a limited state is clipped after each step (:mod:`flatnr.conditions.plants`).
    windup : str
        The controller's integrators (the extended inputs in z) under limits: "none",
        "clamp" or "reinit", defined in :mod:`flatnr.conditions.plants`.
    noise : dict, optional
        ``{state: sigma}``: Gaussian noise on the model states the controller measures
        (the plant keeps the true state).
    seed : int, optional
        The noise's seed in [0, 2**32) (numba's generator in the compiled core, bit for bit
        reproducible); drawn at random when not given (then ``Simulation.seed``).
    delay : float
        Actuation delay [s], rounded to the nearest whole number of steps dt: the plant
        receives the input computed that long before (the first input until then).
    plant : FlatModel or flatnr.plants.Plant, optional
        What the controller drives: a FlatModel with the model's states and inputs (e.g.
        ``flatnr.bicycle.model.with_parameters(l=2.4)``; compiled), or a Plant with any
        f(t, x, u) and maps (a Python loop, slow but the same scheme).
    barriers : flatnr.barriers.Barrier or sequence of them, optional
        The HOCBF safety filter on the flat output (:mod:`flatnr.conditions.barriers`); the start
        must satisfy every h(y(0)) >= 0.
    **initial : float
        Initial values by the name of a component of z without "_" and with suffix 0
        (``px0, py0, theta0, v0, delta0, a0``); defaults: the reference's start for the
        flat output and the paper's setting (θ0 = π/2, v0 = 1, δ0 = 0, a0 = 0).

    Without any of the real conditions the run is the paper's loop (§V); with them,
    :mod:`flatnr.conditions.plants`'s, in the compiled core
    (:func:`flatnr.simulation.kernels.real`), by
    forward Euler only.

    Returns
    -------
    Simulation

    Raises
    ------
    ParameterError
        For a bad argument (named), including a run with no step, samples that would not
        fit in memory, and an accurate run that would take too many steps.
    TrajectoryError
        When the loop diverges (the first non-finite quantity and its time are named) or
        reaches the singular set.
    """
    if np.ndim(alpha) or np.ndim(T):
        raise ParameterError("alpha" if np.ndim(alpha) else "T",
                             "must be a number; use simulate_batch for many values")
    if barriers is not None:
        from ..conditions import barriers as safety

        barriers = safety.checked(barriers)
        model = safety.filtered_model(catalogue.get_model(model), barriers, controller)
        controller = safety.filtered_name(controller)
    model, reference, (alpha,), (T,), dt, t_final = arguments(model, reference, alpha, T, dt,
                                                              t_final, controller)
    alpha, T = float(alpha), float(T)
    if method not in METHODS:
        raise ParameterError("method", f"unknown method {method!r}; use one of "
                                       f"{', '.join(METHODS)}")
    conditions = plants.conditions(model, dt, limits=limits, windup=windup, noise=noise,
                                   seed=seed, delay=delay, plant=plant)
    if np.ndim(conditions.seed):
        raise ParameterError("seed", "must be one whole number for one run")
    if conditions.active and method != "euler":
        raise ParameterError("method", "real conditions run by forward Euler only; use "
                                       "method='euler'")
    z0 = _initial_state(model, reference, initial)
    steps = _steps(t_final, dt, len(z0))
    plants.check_delay(conditions, steps, delay, dt)
    plants.check_start(model, conditions, z0)
    if barriers is not None:
        safety.check_start(model, barriers, z0)
    extra = {}
    if conditions.active:
        z, crossings, extra = _real(model, controller, reference, z0, alpha, T, dt, steps,
                                    conditions)
        crossings = tuple(int(n) * dt for n in crossings)
    else:
        run = _euler if method == "euler" else _accurate
        z, crossings = run(model, controller, reference, z0, alpha, T, dt, steps)
    return Simulation(model=model, reference=reference, controller=controller, method=method,
                      alpha=alpha, T=T, dt=dt, t=np.arange(steps + 1) * dt, z=z,
                      singular_crossings=crossings, barriers=tuple(barriers or ()), **extra)
