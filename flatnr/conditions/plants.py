"""Real conditions between an NR controller and the plant it drives (:func:`flatnr.simulate`).

The paper's loop (§V) integrates the controller's own model with exact state feedback.
Here the controller and the plant are apart: :class:`Conditions` holds what lies between
them (input and state limits, the anti-windup of the controller's integrators, Gaussian
measurement noise, an actuation delay) and the plant, which is the controller's model, a
:class:`flatnr.FlatModel` with other parameters or another declaration of the same states
and inputs (both run in the compiled core, :func:`flatnr.simulation.kernels.real`), or a
:class:`Plant`: any ``f(t, x, u)`` with maps from its state to the controller's and from
the controller's inputs to its own, run by :func:`python_loop` (plain Python: slow, and
exactly the compiled loop's scheme).

The scheme per Euler step n (t_n = n dt), for the closed-loop state z = (x, e) of the
controller's model (model state x, the dynamically extended inputs e: the controller's
integrators, the bicycle's ``a``, the unicycle's ``v``):

1. the controller sees m_n = x_n + noise (σ N(0, 1) per named component, drawn anew each
   step) and its own e_n, and computes u̇_d = K(m_n, e_n, r(t_n + T)) and the inputs u_n
   (extended ones are e_n, the others are recovered from u̇_d);
2. the plant receives v_n = clip(u_(n - D)) with D = round(delay / dt) steps (u_0 while
   n < D), clipped into the input limits, and steps x_(n+1) = x_n + dt f(x_n, v_n), then
   clipped into the state limits;
3. the integrators step, e_(n+1) = e_n + dt ė(m_n, e_n, u̇_d), then by ``windup``:
   "none" keeps them (they integrate the unsaturated control); "clamp" clips them into
   the limits of their input (conditional integration: held inside the limits); "reinit"
   re-initialises them from what the plant received, e_(n+1) = v_n + dt ė (the
   controller's flat state restarts each step from the measured state and the applied
   input: it leaves the limits by at most one step dt ė, which the plant clips; with a
   delay it forgets the inputs still in the buffer).

No maintained library runs an NR controller under these conditions in a compiled loop;
this module and :func:`flatnr.simulation.kernels.real` are written by hand.
"""

import inspect
import math
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ..errors import ParameterError, is_real, require_number
from ..system.model import FlatModel
from ..system.names import find, initial_keyword

WINDUP = ("none", "clamp", "reinit")
"""The anti-windup rules of the controller's integrators (see the module docstring)."""
SEED_LIMIT = 2**32
"""Seeds are whole numbers in [0, SEED_LIMIT) (numba's generator takes 32 bits)."""
CALLS = {"dynamics": "f(t, x, u)", "measure": "measure(x)", "actuate": "actuate(u)"}
"""How :func:`python_loop` calls the functions of a :class:`Plant`."""


@dataclass(frozen=True)
class Plant:
    """A plant given by its vector field, for :func:`flatnr.simulate`'s ``plant=``.

    Parameters
    ----------
    dynamics : callable
        ``f(t, x, u) -> dx/dt``: time [s], the plant state (array, shape (n,)) and its
        input (shape (p,)), returning shape (n,).
    x0 : array_like, shape (n,)
        The plant's initial state.
    measure : callable, optional
        ``measure(x) -> x_c``: the controller's model state (shape (len(model.states),))
        the plant state shows; default: x itself.
    actuate : callable, optional
        ``actuate(u) -> u_p``: the plant's input for the controller's inputs u (shape
        (len(model.inputs),)); default: u itself.
    name : str
        For messages.

    The loop runs in Python, one call of each per step.
    """

    dynamics: object
    x0: object
    measure: object = None
    actuate: object = None
    name: str = "plant"

    def __post_init__(self):
        for name in ("dynamics", "measure", "actuate"):
            value = getattr(self, name)
            if value is not None and not callable(value):
                raise ParameterError(name, f"give a function, got {value!r}")
        if self.dynamics is None:
            raise ParameterError("dynamics", "give f(t, x, u) -> dx/dt")
        for name, call in CALLS.items():
            function = getattr(self, name)
            try:
                if function is not None:
                    inspect.signature(function).bind(*range(call.count(",") + 1))
            except ValueError:
                continue
            except TypeError:
                raise ParameterError(name, f"is called as {call}; give a function of those "
                                           f"arguments") from None
        try:
            x0 = np.atleast_1d(np.asarray(self.x0, dtype=float))
        except (TypeError, ValueError, OverflowError):
            x0 = np.full((1, 1), math.nan)
        if x0.ndim != 1 or not np.all(np.isfinite(x0)):
            raise ParameterError("x0", f"give a finite 1-D initial state, got {self.x0!r}")
        object.__setattr__(self, "x0", x0)


@dataclass(frozen=True)
class Conditions:
    """The checked real conditions of one call (built by :func:`conditions`).

    ``low``/``high``: limits of the inputs, then of the model states (±inf where none);
    ``sigma``: noise per model state; ``delay``: in steps; ``windup``: index in
    :data:`WINDUP`; ``limited``: ``{name: index into low}``; ``plant``: None (the
    controller's model), a FlatModel or a :class:`Plant`.
    """

    low: np.ndarray
    high: np.ndarray
    windup: int = 0
    sigma: np.ndarray = None
    seed: object = None
    delay: int = 0
    plant: object = None
    limited: dict = field(default_factory=dict)

    @property
    def active(self):
        """Whether anything differs from the paper's loop."""
        return bool(self.limited or self.windup or np.any(self.sigma > 0) or self.delay
                    or self.plant is not None)

    @property
    def noisy(self):
        return bool(np.any(self.sigma > 0))


def _pair(name, value):
    if not (isinstance(value, tuple | list) and len(value) == 2):
        raise ParameterError("limits", f"give (low, high) for {name!r}, got {value!r}")
    low, high = (-math.inf if value[0] is None else value[0],
                 math.inf if value[1] is None else value[1])
    not_numbers = f"the limits of {name!r} must be numbers (or None for no bound), got {value!r}"
    for bound in (low, high):
        if not is_real(bound):
            raise ParameterError("limits", not_numbers)
        try:
            number = float(bound)
        except OverflowError:
            raise ParameterError("limits", f"the limits of {name!r} are beyond the float range, "
                                           f"got {value!r}; give None for no bound") from None
        if math.isnan(number):
            raise ParameterError("limits", not_numbers)
    if not low < high:
        raise ParameterError("limits", f"the limits of {name!r} need low < high, got "
                                       f"{value!r}")
    return float(low), float(high)


def check_seed(seed):
    """``seed`` as an int in [0, 2**32), or ParameterError naming ``seed``."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) \
            or not 0 <= seed < SEED_LIMIT:
        raise ParameterError("seed", f"give a whole number in [0, 2**32), got {seed!r}")
    return int(seed)


def _check_plant(model, plant):
    if plant is None or isinstance(plant, Plant):
        return plant
    if not isinstance(plant, FlatModel):
        raise ParameterError("plant", f"give a FlatModel with the {model.name}'s states or a "
                                      f"flatnr.plants.Plant, got {plant!r}")
    for what in ("states", "inputs"):
        ours, theirs = ([s.name for s in getattr(m, what)] for m in (model, plant))
        if ours != theirs:
            raise ParameterError("plant", f"the plant's {what} {theirs} are not the "
                                          f"{model.name}'s {ours}; wrap it in "
                                          f"flatnr.plants.Plant with measure= and actuate=")
    if plant.declaration_key == model.declaration_key and \
            np.array_equal(plant.numeric.parameter_array, model.numeric.parameter_array):
        return None
    return plant


def conditions(model, dt, *, limits=None, windup="none", noise=None, seed=None, delay=0.0,
               plant=None):
    """The :class:`Conditions` of :func:`flatnr.simulate`'s keywords, checked.

    Raises
    ------
    ParameterError
        For an unknown name, limits that are not ``(low, high)`` with low < high, a
        negative or non-finite sigma or delay, a bad seed or windup, or a plant whose
        states or inputs differ from the model's.
    """
    inputs = [u.name for u in model.inputs]
    states = [initial_keyword(c)[:-1] for c in model.states]
    count = len(inputs) + len(states)
    low, high, limited = np.full(count, -math.inf), np.full(count, math.inf), {}
    if limits is not None and not isinstance(limits, dict):
        raise ParameterError("limits", f"give a dict {{name: (low, high)}}, got {limits!r}")
    for key, value in (limits or {}).items():
        component = find(key, (*model.inputs, *model.states), "limits",
                         f"an input or a state of the {model.name}")
        name = key.name if isinstance(key, sp.Symbol) else key
        if component in model.inputs:
            index = model.inputs.index(component)
        else:
            index = len(inputs) + model.states.index(component)
        if index in limited.values():
            raise ParameterError("limits", f"{name!r} is limited twice")
        low[index], high[index] = _pair(name, value)
        limited[name] = index
    if windup not in WINDUP:
        raise ParameterError("windup", f"unknown rule {windup!r}; use one of "
                                       f"{', '.join(WINDUP)}")
    sigma = np.zeros(len(states))
    if noise is not None and not isinstance(noise, dict):
        raise ParameterError("noise", f"give a dict {{state: sigma}}, got {noise!r}")
    for key, value in (noise or {}).items():
        index = model.states.index(find(key, model.states, "noise",
                                        f"a measured state of the {model.name}"))
        name = key.name if isinstance(key, sp.Symbol) else key
        sigma[index] = require_number(name, value, "give a standard deviation >= 0",
                                      positive=False)
        if sigma[index] < 0:
            raise ParameterError("noise", f"the sigma of {name!r} must be >= 0, got {value!r}")
    delay = require_number("delay", delay, "give the actuation delay in seconds, >= 0",
                           positive=False)
    if delay < 0:
        raise ParameterError("delay", f"must be >= 0, got {delay!r}")
    plant = _check_plant(model, plant)
    if isinstance(plant, Plant) and any(index >= len(inputs) for index in limited.values()):
        raise ParameterError("limits", "a flatnr.plants.Plant has its own state; limit only "
                                       "inputs (or bound the state in its dynamics)")
    if seed is not None:
        seed = seed if np.ndim(seed) else check_seed(seed)
    return Conditions(low=low, high=high, windup=WINDUP.index(windup), sigma=sigma, seed=seed,
                      delay=round(delay / dt), plant=plant, limited=limited)


def check_start(model, conditions, z0):
    """ParameterError naming the initial value of a limited state that starts outside its
    limits (the plant could never have been there; :func:`flatnr.conditions.barriers.check_start`
    refuses
    a start outside a barrier's safe set the same way)."""
    offset = len(model.inputs)
    for name, index in conditions.limited.items():
        if index < offset:
            continue
        state = model.states[index - offset]
        value = z0[model.chain.z.index(state)]
        low, high = conditions.low[index], conditions.high[index]
        if not low <= value <= high:
            raise ParameterError(initial_keyword(state), f"starts at {value:g}, outside the "
                                 f"limits [{low:g}, {high:g}] of {name!r}; start inside them "
                                 f"or widen the limits")


def check_delay(conditions, steps, delay, dt):
    """ParameterError naming ``delay`` when the plant would never receive a computed input
    (a delay of ``steps`` steps or more, the whole run) or when a delay > 0 rounds to no
    step at all (less than half a step ``dt``)."""
    if delay and not conditions.delay:
        raise ParameterError("delay", f"delay = {delay:g} s is less than half an Euler step "
                                      f"dt = {dt:g} s and would round to no delay; give 0 or "
                                      f"a delay >= dt / 2")
    if conditions.delay >= steps:
        raise ParameterError("delay", f"delay = {delay:g} s is not shorter than the run "
                                      f"(t_final = {steps * dt:g} s): the plant would never "
                                      f"receive a computed input; give delay < t_final")


def saturated_seconds(conditions, counts, dt):
    """``{limited name: time [s] saturated}`` from the step counts of the loop: the steps
    at which the value was at or beyond a bound (clipped, or held at it as a clamped
    integrator is), times ``dt``."""
    return {name: counts[..., index] * dt for name, index in conditions.limited.items()}


def _called(plant, name, function, time, *arguments):
    """``function(*arguments)`` of ``plant`` as a 1-D float array; ParameterError naming
    ``name`` when it raises or returns anything else (the message says when, ``time``)."""
    try:
        value = np.asarray(function(*arguments), dtype=float)
    except Exception as error:
        first_line = str(error).partition("\n")[0]
        raise ParameterError(name, f"{CALLS[name]} of {plant.name!r} raised "
                                   f"{type(error).__name__}: {first_line} at t = {time:g} s; "
                                   f"fix the function") from error
    if value.ndim != 1:
        raise ParameterError(name, f"{CALLS[name]} of {plant.name!r} must return a 1-D array, "
                                   f"got {value.tolist()!r} at t = {time:g} s")
    return value


def python_loop(model, controller, conditions, z0, r_ahead, alpha, T, dt, seed):
    """The loop of the module docstring on a :class:`Plant`, in plain Python.

    Returns ``(status, n, samples, applied, plant_state, counts, crossings)``: status 0,
    2 (non-finite) or 3 (singular set) at step n; ``samples`` the controller's z (the
    measured model state without noise, and its integrators; the last is z_(n-1) on
    failure), ``applied`` the inputs the plant received, ``plant_state`` its state,
    ``counts`` the steps at or beyond a bound, ``crossings`` the steps at which the singular product
    changed sign. The noise is numpy's ``default_rng(seed)``, one draw per noisy
    component per step (not the compiled core's numba stream).
    """
    plant = conditions.plant
    parts, p = model.numeric.parts(controller), tuple(model.numeric.parameter_array)
    measure = plant.measure or (lambda x: x)
    actuate = plant.actuate or (lambda u: u)
    rows, steps = len(model.states), r_ahead.shape[0] - 1
    rng = np.random.default_rng(seed)
    noisy = np.flatnonzero(conditions.sigma > 0)
    x, e = plant.x0.copy(), list(z0[rows:])
    low, high = conditions.low, conditions.high
    samples, applied = np.empty((steps + 1, len(z0))), np.empty((steps + 1, len(model.inputs)))
    states, counts, history = np.empty((steps + 1, len(x))), np.zeros(len(low), np.int64), []
    extension = [model.inputs.index(c) if c in model.inputs else None
                 for c in model.chain.z[rows:]]
    previous, crossings = parts["singular"](*z0, *p), []
    for n in range(steps + 1):
        true = _called(plant, "measure", measure, n * dt, x)
        if len(true) != rows:
            raise ParameterError("measure", f"must return the {model.name}'s {rows} states, "
                                            f"got {len(true)} values")
        seen = list(true)
        for i in noisy:
            seen[i] += conditions.sigma[i] * rng.standard_normal()
        with np.errstate(all="ignore"):
            controls = parts["controls"](*seen, *e, *r_ahead[n], alpha, T, *p)
            history.append(parts["inputs"](*seen, *e, *controls, *p))
        if not all(map(math.isfinite, history[-1])):
            if n == 0:
                raise ParameterError("x0", f"the controller's inputs are not finite at the "
                                           f"plant's start x0 = {plant.x0.tolist()}; start "
                                           f"where the controller is defined")
            return 2, n, samples[:n], applied[:n], states[:n], counts, crossings
        received = list(history[max(n - conditions.delay, 0)])
        for k, value in enumerate(received):
            counts[k] += n < steps and not low[k] < value < high[k]
            received[k] = min(max(value, low[k]), high[k])
        samples[n], applied[n], states[n] = (*true, *e), received, x
        if n == steps:
            break
        rates = parts["extension"](*seen, *e, *controls, *p)
        with np.errstate(all="ignore"):
            actuated = _called(plant, "actuate", actuate, n * dt, np.array(received))
            rate = _called(plant, "dynamics", plant.dynamics, n * dt, n * dt, x, actuated)
            if rate.shape != x.shape:
                raise ParameterError("dynamics", f"f(t, x, u) must return dx/dt of the "
                                                 f"plant's shape {x.shape}, got {rate.tolist()}")
            x = x + dt * rate
        for j, k in enumerate(extension):
            value = e[j] + dt * rates[j]
            if k is not None and conditions.windup == 1:
                value = min(max(value, low[k]), high[k])
            elif k is not None and conditions.windup == 2:
                value = received[k] + dt * rates[j]
            e[j] = value
        following = [*_called(plant, "measure", measure, (n + 1) * dt, x), *e]
        if not (np.all(np.isfinite(x)) and all(map(math.isfinite, following))):
            return 2, n + 1, samples[:n + 1], applied[:n + 1], states[:n + 1], counts, crossings
        product = parts["singular"](*following, *p)
        if not abs(product) >= 1e-9:
            return 3, n + 1, samples[:n + 1], applied[:n + 1], states[:n + 1], counts, crossings
        if product * previous < 0:
            crossings.append(n + 1)
        previous = product
    return 0, steps, samples, applied, states, counts, crossings
