"""What every baseline shares: its constructor's checks, its interface and the documentation
of its common parameters (:class:`Baseline`).

Every baseline commands the dynamic bicycle's inputs (a, ω_δ) (§IV-B) from its state
(p_x, p_y, θ, v, δ); the same wrong argument gets the same :class:`flatnr.ParameterError`
from each of them.
"""

import inspect

from ...errors import ParameterError, require_number

STATES = ("p_x", "p_y", "theta", "v", "delta")
"""The plant state the baselines read: rear-axle position [m], heading [rad], speed [m/s],
steering angle [rad]."""
INPUTS = ("a", "omega_delta")
"""The plant inputs they command: acceleration [m/s²], steering rate [rad/s]."""
LIMIT_NAMES = ("a", "omega_delta", "delta")
"""The keys of a ``limits`` dictionary."""


def check_model(model):
    """``model`` if it has the bicycle's states and inputs, else ParameterError."""
    from ...system.model import FlatModel

    if not isinstance(model, FlatModel):
        raise ParameterError("model", f"give a flatnr.FlatModel with the bicycle's states, got "
                                      f"{model!r}")
    states = tuple(s.name for s in model.states)
    inputs = tuple(u.name for u in model.inputs)
    if states != STATES or inputs != INPUTS:
        raise ParameterError("model", f"give a model with states {STATES} and inputs "
                                      f"{INPUTS} (flatnr.bicycle.model), got {states} and "
                                      f"{inputs}")
    return model


def check_limits(limits):
    """``limits`` as ``{name: (low, high)}`` of floats (names of :data:`LIMIT_NAMES`, any
    subset), or None.

    Raises
    ------
    ParameterError
        For an unknown name or a pair that is not two finite numbers with low < high.
    """
    if limits is None:
        return None
    if not isinstance(limits, dict):
        raise ParameterError("limits", f"give a dict {{name: (low, high)}} with names of "
                                       f"{LIMIT_NAMES}, or None; got {limits!r}")
    checked = {}
    for name, pair in limits.items():
        if name not in LIMIT_NAMES:
            raise ParameterError("limits", f"unknown limit {name!r}; use {LIMIT_NAMES}")
        try:
            low, high = pair
        except (TypeError, ValueError):
            raise ParameterError("limits", f"limits[{name!r}] must be a pair (low, high), got "
                                           f"{pair!r}") from None
        low = require_number(f"limits[{name!r}]", low, "give finite bounds", positive=False)
        high = require_number(f"limits[{name!r}]", high, "give finite bounds", positive=False)
        if not low < high:
            raise ParameterError("limits", f"limits[{name!r}] needs low < high, got "
                                           f"({low}, {high})")
        checked[name] = (float(low), float(high))
    return checked


def check_reference(reference, m):
    """``reference`` if it is a :class:`flatnr.Reference` of ``m`` components, else
    ParameterError naming ``reference``."""
    from ...system.references import Reference

    if not isinstance(reference, Reference) or reference.m != m:
        raise ParameterError("reference", f"give a flatnr.Reference with {m} components (the "
                                          f"flat output), e.g. flatnr.get_reference('sine'), "
                                          f"got {reference!r}")
    return reference


def gain(name, value, unit):
    """``value`` as a float >= 0; ParameterError naming ``name`` otherwise."""
    number = require_number(name, value, f"give a gain >= 0 [{unit}]", positive=False)
    if number < 0:
        raise ParameterError(name, f"must be >= 0, got {value!r} (a gain in {unit})")
    return number


def check_period(dt):
    """The control period ``dt`` [s], checked."""
    return require_number("dt", dt, "give the control period in s (> 0)")


class Baseline:
    """A tracker of the comparison: ``reset(state, t)`` before a run, then ``step(state, t)``
    every control period gives the command (a [m/s²], ω_δ [rad/s]).

    Parameters
    ----------
    model : FlatModel
        The bicycle (``flatnr.bicycle.model``, any wheelbase).
    reference : Reference
        r(t) for the rear axle [m].
    dt : float
        The control period [s] (zero-order hold).
    limits : dict or None
        ``{"a": (low, high) [m/s²], "omega_delta": … [rad/s], "delta": … [rad]}``, any
        subset: the commands (and, where a baseline predicts them, its states) are kept
        inside them.
    **gains
        The class's keyword gains (:attr:`DEFAULTS`, the defaults for those not given).

    Raises
    ------
    ParameterError
        For a model without the bicycle's states and inputs, a bad reference, dt or limits,
        or a gain the class has not got or a bad value of one.
    """

    name = None
    """The controller's name in :data:`flatnr.comparison.baselines.BASELINES`."""
    DEFAULTS = {}
    """Each keyword gain of the class and its default (a subclass's add to its base's); the
    class's signature shows them, ``setup()`` reads them from ``self.gains``."""

    def __init_subclass__(cls, **options):
        super().__init_subclass__(**options)
        defaults = {}
        for base in cls.__mro__:
            for gain, value in vars(base).get("DEFAULTS", {}).items():
                defaults.setdefault(gain, value)
        cls.DEFAULTS = defaults
        common = list(inspect.signature(Baseline.__init__).parameters.values())[1:-1]
        cls.__signature__ = inspect.Signature(common + [
            inspect.Parameter(gain, inspect.Parameter.KEYWORD_ONLY, default=value)
            for gain, value in defaults.items()])

    def __init__(self, model, reference, *, dt=0.02, limits=None, **gains):
        unknown = [gain for gain in gains if gain not in self.DEFAULTS]
        if unknown:
            raise ParameterError(unknown[0], f"{type(self).__name__} has no gain {unknown[0]!r}; "
                                             f"use {', '.join(self.DEFAULTS) or 'none'}")
        self.model = check_model(model)
        self.dt = check_period(dt)
        self.reference = check_reference(reference, model.chain.m)
        self.limits = self.check_limits(limits)
        self.gains = self.DEFAULTS | gains
        self.setup()

    def setup(self):
        """Check the gains (``self.gains``) and build what the steps need (nothing here)."""

    def check_limits(self, limits):
        """``limits`` checked (:func:`check_limits`); a baseline that bounds more than the
        inputs and δ overrides it."""
        return check_limits(limits)

    def reset(self, state, t=0.0):
        """Forget what the previous run left (nothing here) before a run from ``state`` at
        ``t``."""

    def step(self, state, t):
        """(a [m/s²], ω_δ [rad/s]) at the plant ``state`` (p_x, p_y, θ, v, δ) and time ``t``,
        shape (2,)."""
        raise NotImplementedError(f"{type(self).__name__} has no step")
