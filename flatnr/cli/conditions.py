"""The real conditions of ``simulate`` (:mod:`flatnr.conditions`) as options: limits,
anti-windup, measurement noise and its seed, actuation delay, a disc or half-plane barrier,
and CommonRoad's single-track plant.

Each option maps to a keyword of :func:`flatnr.simulate`: ``--limit NAME=LOW:HIGH``
(repeatable; an empty bound is none) to ``limits={NAME: (LOW, HIGH)}``, ``--windup`` to
``windup``, ``--noise NAME=SIGMA`` (repeatable) to ``noise={NAME: SIGMA}``, ``--seed`` to
``seed``, ``--delay`` to ``delay``, ``--disc X,Y,R`` and ``--half-plane NX,NY,OFFSET``
(repeatable) to ``barriers`` (:class:`~flatnr.conditions.barriers.Disc`,
:class:`~flatnr.conditions.barriers.HalfPlane`), ``--plant commonroad`` to a
:class:`~flatnr.conditions.plants.Plant` of :mod:`flatnr.models.commonroad`.
"""

import argparse
import math

from ..conditions import barriers, plants
from ..errors import ParameterError
from .errors import CommandLineError, parameter_message

PLANTS = ("commonroad",)
"""The plants ``--plant`` names."""
COMMONROAD_STATES = ("p_x", "p_y", "theta", "v", "delta")
"""The controller model's states CommonRoad's plant needs (the bicycle's)."""
COMMONROAD_INPUTS = ("a", "omega_delta")
"""The controller model's inputs CommonRoad's plant needs (the bicycle's)."""
OPTIONS = {"limits": "--limit", "windup": "--windup", "noise": "--noise", "seed": "--seed",
           "delay": "--delay", "plant": "--plant"}
"""The option of each keyword of flatnr.simulate, for its errors."""


def _number(text, what):
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} {text!r} is not a number") from None


def limit_item(text):
    """``--limit NAME=LOW:HIGH``: ``(NAME, (LOW, HIGH))``, an empty bound None."""
    name, equals, bounds = text.partition("=")
    low, colon, high = bounds.partition(":")
    if not (equals and colon and name.strip()):
        raise argparse.ArgumentTypeError(f"give NAME=LOW:HIGH, e.g. a=-1:1 or v=:15 (an empty "
                                         f"bound is none), got {text!r}")
    pair = tuple(None if not bound.strip() else _number(bound, "the bound")
                 for bound in (low, high))
    if any(bound is not None and math.isnan(bound) for bound in pair):
        raise argparse.ArgumentTypeError(f"a bound must be a number, not nan, got {text!r}")
    return name.strip(), pair


def noise_item(text):
    """``--noise NAME=SIGMA``: ``(NAME, SIGMA)``, SIGMA a finite number >= 0."""
    name, equals, value = text.partition("=")
    sigma = _number(value, "the standard deviation") if equals else None
    if not (name.strip() and sigma is not None):
        raise argparse.ArgumentTypeError(f"give NAME=SIGMA, e.g. px=0.01, got {text!r}")
    if not (math.isfinite(sigma) and sigma >= 0):
        raise argparse.ArgumentTypeError(f"the standard deviation must be a finite number "
                                         f">= 0, got {text!r}")
    return name.strip(), sigma


def _numbers(count, example):
    def parse(text):
        values = [part.strip() for part in text.split(",")]
        if len(values) < count:
            raise argparse.ArgumentTypeError(f"give {count} or more comma-separated numbers, "
                                             f"e.g. {example}, got {text!r}")
        numbers = [_number(value, "the number") for value in values]
        if not all(math.isfinite(number) for number in numbers):
            raise argparse.ArgumentTypeError(f"give finite numbers, got {text!r}")
        return text, numbers
    return parse


def add_arguments(parser):
    """Add the real-condition options to ``parser`` (the ``simulate`` parser)."""
    group = parser.add_argument_group(
        "real conditions", "limits, noise, delay, a barrier or another plant: flatnr.simulate's\n"
                           "limits=, windup=, noise=, seed=, delay=, barriers=, plant= (by\n"
                           "forward Euler only)")
    group.add_argument("--limit", type=limit_item, action="append", default=[],
                       metavar="NAME=LOW:HIGH",
                       help="clip an input or a state in the plant, e.g. a=-1:1 or v=:15 (an "
                            "empty bound is none); a state or input by its name, with or "
                            "without underscores (p_x or px); a state must start inside; "
                            "repeatable")
    group.add_argument("--windup", choices=plants.WINDUP, default="none",
                       help="the controller's integrators under --limit (default %(default)s)")
    group.add_argument("--noise", type=noise_item, action="append", default=[],
                       metavar="NAME=SIGMA",
                       help="Gaussian noise of standard deviation SIGMA on a measured state, "
                            "e.g. px=0.01; repeatable")
    group.add_argument("--seed", type=int,
                       help="the seed of --noise, a whole number in [0, 2**32) (default: "
                            "drawn, then printed)")
    group.add_argument("--delay", type=float, default=0.0, metavar="SECONDS",
                       help="actuation delay in s, rounded to whole steps --dt (default 0)")
    group.add_argument("--disc", type=_numbers(2, "10,0,2"), action="append", default=[],
                       metavar="X,Y,R",
                       help="keep the flat output outside the disc of centre (X, Y) and "
                            "radius R (a control barrier function; one coordinate per "
                            "component of the flat output); repeatable")
    group.add_argument("--half-plane", type=_numbers(2, "0,1,5"), action="append", default=[],
                       metavar="NX,NY,OFFSET",
                       help="keep the flat output y in NX*y1 + NY*y2 + OFFSET >= 0; repeatable")
    group.add_argument("--plant", choices=PLANTS,
                       help="drive another plant: commonroad is CommonRoad's single-track "
                            "model with tyre forces, BMW 320i (for the bicycle; a Python "
                            "loop, slower)")


def _dictionary(items, option):
    keyed = {}
    for name, value in items:
        if name in keyed:
            raise CommandLineError(f"argument {option}: {name!r} is given twice; give it once")
        keyed[name] = value
    return keyed


def _barriers(arguments):
    made = []
    for option, items, make in (("--disc", arguments.disc, barriers.Disc),
                                ("--half-plane", arguments.half_plane, barriers.HalfPlane)):
        for _, numbers in items:
            try:
                made.append(make(numbers[:-1], numbers[-1]))
            except ParameterError as error:
                raise CommandLineError(parameter_message(error, {error.parameter: option})
                                       ) from None
    return tuple(made) or None


def keywords(arguments):
    """The real-condition keywords of flatnr.simulate the options give (only those given),
    checked for what the options alone can tell."""
    if arguments.seed is not None and not arguments.noise:
        raise CommandLineError("argument --seed: only with --noise (it seeds the measurement "
                               "noise)")
    if arguments.windup != "none" and not arguments.limit:
        raise CommandLineError("argument --windup: only with --limit (it acts on the "
                               "controller's integrators at a limit)")
    delay = arguments.delay
    if delay > 0 and math.isfinite(delay) and arguments.dt > 0 \
            and 0 < arguments.t_final < math.inf:
        if delay >= arguments.t_final:
            raise CommandLineError(f"argument --delay: {delay:g} s is not shorter than the run "
                                   f"(--t-final {arguments.t_final:g}); give a shorter delay")
        if not math.isfinite(delay / arguments.dt):
            raise CommandLineError(f"argument --delay: {delay:g} s is too many steps of --dt "
                                   f"{arguments.dt:g}; give a shorter delay or a larger step")
    given = {"limits": _dictionary(arguments.limit, "--limit") or None,
             "windup": arguments.windup, "noise": _dictionary(arguments.noise, "--noise") or None,
             "seed": arguments.seed, "delay": arguments.delay, "barriers": _barriers(arguments)}
    defaults = {"windup": "none", "delay": 0.0}
    return {key: value for key, value in given.items()
            if value is not None and value != defaults.get(key)}


def options(arguments):
    """``{keyword: option}`` for the errors of flatnr.simulate, the barrier's by the option
    that gave it."""
    given = [option for option, items in (("--disc", arguments.disc),
                                          ("--half-plane", arguments.half_plane)) if items]
    return OPTIONS | {"barriers": "/".join(given) or "--disc"}


def text(arguments):
    """The real-condition options of a run as they were given, for its messages."""
    words = [f"--limit {name}={'' if low is None else low!r}:{'' if high is None else high!r}"
             for name, (low, high) in arguments.limit]
    words += [f"--noise {name}={sigma!r}" for name, sigma in arguments.noise]
    words += [f"--{option} {value!r}" for option, value in (("seed", arguments.seed),
                                                            ("delay", arguments.delay))
              if value]
    words += [f"--windup {arguments.windup}"] * (arguments.windup != "none")
    words += [f"--disc {given}" for given, _ in arguments.disc]
    words += [f"--half-plane {given}" for given, _ in arguments.half_plane]
    words += [f"--plant {arguments.plant}"] * (arguments.plant is not None)
    return "".join(f" {word}" for word in words)


def commonroad_plant(model, z0):
    """CommonRoad's single-track plant (BMW 320i) started at the controller's start z0;
    CommandLineError naming ``--plant`` for a model that is not a bicycle."""
    from ..models import commonroad

    states = tuple(s.name for s in model.states)
    inputs = tuple(u.name for u in model.inputs)
    if (states, inputs) != (COMMONROAD_STATES, COMMONROAD_INPUTS):
        raise CommandLineError(f"argument --plant: commonroad drives the bicycle's states "
                               f"{', '.join(COMMONROAD_STATES)} with its inputs "
                               f"{', '.join(COMMONROAD_INPUTS)}; the {model.name} has "
                               f"{', '.join(states)} and {', '.join(inputs)}: use the bicycle")
    try:
        x0 = commonroad.initial_state(*z0[:len(states)])
    except ParameterError as error:
        raise CommandLineError(parameter_message(error, {error.parameter: "--plant"})) from None
    return plants.Plant(commonroad.dynamics, x0, measure=commonroad.measure,
                        actuate=commonroad.actuate, name="CommonRoad ST, BMW 320i")
