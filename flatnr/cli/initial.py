"""The initial values of ``simulate``: an option per initial value of the paper's models
(``--px0``), ``--initial NAME=VALUE`` for any model's, and the help that says which model
has which."""

import argparse
import functools

from ..paper.scenarios import MODELS, setting
from ..system.model import initial_keyword
from ..system.references import REFERENCES
from .errors import CommandLineError

INITIAL = tuple(dict.fromkeys(initial_keyword(c) for model in MODELS.values()
                              for c in model.chain.z))
"""The initial-value keywords of :func:`flatnr.simulate` over all models (px0 … a0)."""


def _initial_keys(model):
    return [initial_keyword(c) for c in model.chain.z]


@functools.cache
def _starts():
    """The paper start of every reference, ``{name: (x, y)}``."""
    return {name: make().start for name, make in REFERENCES.items()}


def _default(model, key):
    """The default of the initial value ``key`` of ``model``, as help text."""
    component = model.chain.z[_initial_keys(model).index(key)]
    defaults = setting(model).initial
    if component in defaults:
        return f"{float(defaults[component]):g}"
    flat = list(model.flat_output)
    if component in flat:
        index = flat.index(component)
        return ", ".join(f"{name} {start[index]:g}" for name, start in _starts().items()
                         if start is not None) + " (the reference's start)"
    return "none"


def _initial_help(key):
    """``--key``'s help: which models have it and its default there."""
    owners = {name: model for name, model in MODELS.items() if key in _initial_keys(model)}
    where = "every model" if len(owners) == len(MODELS) else " and ".join(owners) + " only"
    defaults = {name: _default(model, key) for name, model in owners.items()}
    if len(set(defaults.values())) == 1:
        default = next(iter(defaults.values()))
    else:
        default = "; ".join(f"{name}: {text}" for name, text in defaults.items())
    return f"initial {key[:-1]}, {where}; default: {default}"


def initial_table():
    """The epilog of ``simulate --help``: the initial values each model has."""
    width = max(map(len, MODELS))
    rows = [f"  {name:<{width}}  " + " ".join(f"--{key}" for key in _initial_keys(model))
            for name, model in MODELS.items()]
    return "\n".join(["initial values per model (any other is refused):", *rows, "",
                      "examples (out/ must exist):",
                      "  python -m flatnr simulate bicycle sine --csv out/run.csv "
                      "--plot out/run.png",
                      "  python -m flatnr simulate mymodel.py:model \"20*cos(t/4), "
                      "20*sin(t/4)\" --alpha 10 --T 0.5 \\",
                      "      --initial px0=20 --initial py0=0 --initial vx0=0 "
                      "--initial vy0=5"])



def initial_item(text):
    """``--initial NAME=VALUE``: ``(NAME, VALUE)`` with VALUE a float."""
    name, equals, value = text.partition("=")
    name = name.strip()
    try:
        number = float(value)
    except ValueError:
        number = None
    if not (equals and name and number is not None):
        raise argparse.ArgumentTypeError(f"give NAME=VALUE, e.g. theta0=1.57, got {text!r}")
    return name, number


def add_arguments(parser):
    """Add an option per initial value of the paper's models and ``--initial``."""
    for key in INITIAL:
        parser.add_argument(f"--{key}", type=float, metavar="X", help=_initial_help(key))
    parser.add_argument("--initial", type=initial_item, action="append", default=[],
                        metavar="NAME=VALUE",
                        help="an initial value of any model by its keyword of flatnr.simulate "
                             "(a component of z without \"_\", then 0: theta0=1.57); "
                             "repeatable")


def initial_values(arguments):
    """The initial values given, ``{keyword: value}``, and the option that gave each,
    ``{keyword: "--px0" or "--initial px0"}``; CommandLineError for one given twice."""
    initial = {key: getattr(arguments, key) for key in INITIAL
               if getattr(arguments, key) is not None}
    options = {key: f"--{key}" for key in initial}
    for key, value in arguments.initial:
        if options.get(key) == f"--{key}":
            raise CommandLineError(f"argument --initial: {key} is given as --{key} as well; "
                                   f"give it once")
        initial[key], options[key] = value, f"--initial {key}"
    return initial, options


def initial_options(model):
    """The option of each initial value of ``model``: ``--px0`` where there is one,
    else ``--initial x10``; none when its chain cannot be derived."""
    try:
        keys = _initial_keys(model)
    except Exception:
        return {}
    return {key: f"--{key}" if key in INITIAL else f"--initial {key}" for key in keys}


