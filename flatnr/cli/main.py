"""The command line, ``python -m flatnr simulate|figures|bench|cache``.

``simulate`` runs one closed loop of §V (the paper's α, T, Euler step, horizon and
starts by default) and prints a summary, optionally writes the samples as CSV and
the trajectory as a figure. Its model may also be a researcher's own
:class:`flatnr.FlatModel`, ``FILE.py:NAME`` or ``package.module:NAME``
(:func:`load_model`), and its reference comma-separated expressions in ``t``
(:func:`parse_reference`); ``figures`` regenerates every paper figure; ``bench``
runs :func:`flatnr.bench.run` and writes its table; ``cache`` shows or clears
:mod:`flatnr.cache`.

The contract of ``simulate``: status 0 and a summary on stdout on success; any bad
argument or failed run gives status 2, nothing on stdout, one line
``flatnr: error: ...`` on stderr that names the argument, and writes nothing. The
output paths are checked before the simulation; every file is written to a temporary
file beside it, and all are renamed into place only once all are written. A run with
a non-finite number among its results is a failed run. ``figures`` checks its output
directory first and reports errors the same way (after its progress bar, on a line of
their own). Numbers may be negative in any notation after a space (``--px0 -1.2e1``).
Options are not abbreviated; a repeated option takes its last value.

The CSV cells are formatted by hand, vectorised (:func:`format_csv`), as no library
at hand does: numpy and the standard library format one float at a time, two to three
times slower for the 1.1 million cells of a §V run. Each cell is the correctly rounded
17-significant-digit decimal of the sample without trailing zeros (``1.5e+00``,
``-3.0000000000000001e-03``), so that reading it back gives the same float.

An expression reference is read by sympy's ``parse_expr`` only after a whitelist of
Python's own syntax tree has passed it (:func:`parse_reference`): numbers, ``t``, ``pi``,
``E``, arithmetic and calls of :data:`FUNCTIONS`, nothing else, as ``parse_expr`` alone
evaluates any Python. The whitelist is written here by hand: sympy's parser has none.
"""

import argparse
import ast
import dataclasses
import functools
import importlib
import importlib.util
import inspect
import json
import math
import os
import re
import shlex
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import sympy as sp
from sympy.parsing.sympy_parser import auto_number, parse_expr

from ..errors import ParameterError, TrajectoryError, require_count
from ..paper.scenarios import MODELS, setting
from ..simulation.run import METHODS, simulate
from ..symbols import t
from ..system.controllers import CONTROLLERS
from ..system.model import FlatModel, initial_keyword
from ..system.references import REFERENCES, Reference

AFTER = 20.0
"""Start of the window of the maximum error (s): §V's transients are over by then."""
REFERENCE_COLUMNS = ("rx", "ry")
"""CSV names of the components of a planar reference r(t) (r1, r2, … otherwise)."""
FUNCTIONS = {name: getattr(sp, name) for name in (
    "sin", "cos", "tan", "cot", "sec", "csc", "asin", "acos", "atan", "atan2", "sinh", "cosh",
    "tanh", "asinh", "acosh", "atanh", "exp", "log", "sqrt", "Abs")}
"""The functions an expression reference may call (sympy's, by their sympy names)."""
CONSTANTS = {"pi": sp.pi, "E": sp.E}
"""The named constants an expression reference may use, besides numbers and ``t``."""
_FLOATS = {name: getattr(math, name, None) for name in FUNCTIONS} | {
    "cot": lambda x: 1 / math.tan(x), "sec": lambda x: 1 / math.cos(x),
    "csc": lambda x: 1 / math.sin(x), "Abs": abs, "pi": math.pi, "E": math.e}
"""The float counterparts of FUNCTIONS and CONSTANTS, for the size check of constants."""
MAX_POWER = 1000
"""The largest magnitude of a constant exponent in an expression reference (sympy would
otherwise expand an exact power such as (2*t)**(10**9) digit by digit)."""
MAX_CONSTANT = 1e300
"""The largest magnitude of a constant part of an expression reference."""
MAX_REFERENCE_LENGTH = 10_000
"""The longest expression reference, in characters."""
INITIAL = tuple(dict.fromkeys(initial_keyword(c) for model in MODELS.values()
                              for c in model.chain.z))
"""The initial-value keywords of :func:`flatnr.simulate` over all models (px0 … a0)."""
POSITIONALS = ("model", "reference", "outdir")
"""Parameters that are positional arguments on the command line."""
NUMBER = re.compile(r"^-(?:\d[\d_]*\.?[\d_]*|\.\d[\d_]*)(?:e[+-]?\d[\d_]*)?$"
                    r"|^-(?:inf|infinity|nan)$", re.IGNORECASE)
"""A negative number in any notation float() reads: a value, never an option."""
DRAWN = 2000
"""Points per extent of the trajectory figure along each drawn path (a few per pixel)."""
NO_PLOT_FORMATS = {"pgf": "needs a LaTeX installation"}
"""matplotlib's file formats that ``--plot`` refuses, and why."""
LINE_BREAKS = "\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029"
"""The characters that str.splitlines breaks at: escaped in an error line."""
CHUNK = 4096
"""Rows that :func:`format_csv` formats at a time (its arrays stay in the cache)."""
_DEFAULTS = inspect.signature(simulate).parameters
_EXTENDED = np.finfo(np.longdouble).nmant >= 63
"""Whether long double has the 64-bit significand that :func:`format_csv`'s vectorised
path needs (x86-64 Linux); otherwise the cells are Python's repr, one at a time."""


class CommandLineError(Exception):
    """A bad command line or a failed run: the text of the one error line."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors, negative numbers as values, no abbreviations."""

    def __init__(self, **kwargs):
        super().__init__(**({"allow_abbrev": False} | kwargs))
        self._negative_number_matcher = NUMBER

    def error(self, message):
        raise CommandLineError(message)


def _argument(parameter, options=None):
    """The command-line name of a parameter of the library: ``t_final`` → ``--t-final``,
    or the one ``options`` gives (``{"px0": "--initial px0"}``)."""
    names = [name.strip() for name in str(parameter).split(",")]
    return "/".join((options or {}).get(name) or
                    (name if name in POSITIONALS else "--" + name.replace("_", "-"))
                    for name in names)


def _parameter_message(error, options=None):
    """A ParameterError as ``argument --name: what is wrong``."""
    text = str(error)
    prefix = f"{error.parameter}: "
    return f"argument {_argument(error.parameter, options)}: " + text.removeprefix(prefix)


def _paper(attribute):
    return ", ".join(f"{name} {getattr(setting(name), attribute):g}" for name in MODELS)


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


def _initial_table():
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


def _every(text):
    """``--every``: an integer >= 1."""
    try:
        every = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if every < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return every


def _model_choices():
    return ", ".join(map(repr, MODELS)) + ", FILE.py:NAME or package.module:NAME"


def _import_file(text, source):
    """The module of the Python file ``source``, imported under a name of its own; its
    folder is on sys.path only while it runs (for its own imports), no bytecode is written."""
    path = Path(source)
    if not path.is_file():
        raise CommandLineError(f"argument model: no Python file {source!r} (from {text!r}); "
                               f"give FILE.py:NAME with the path of an existing file")
    name = "flatnr_model_" + re.sub(r"\W", "_", path.stem)
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None:
        raise CommandLineError(f"argument model: cannot import {source!r}; give the path of "
                               f"a Python file ending in .py")
    module = importlib.util.module_from_spec(spec)
    folder = str(path.resolve().parent)
    sys.path.insert(0, folder)
    sys.modules[name] = module
    bytecode, sys.dont_write_bytecode = sys.dont_write_bytecode, True
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    finally:
        sys.dont_write_bytecode = bytecode
        sys.path.remove(folder)
    return module


def _import_module(text, source):
    """The module ``source`` (dotted, importable from sys.path)."""
    if not all(part.isidentifier() for part in source.split(".")):
        raise CommandLineError(f"argument model: {text!r} is not FILE.py:NAME nor "
                               f"package.module:NAME; use one of {_model_choices()}")
    try:
        return importlib.import_module(source)
    except ModuleNotFoundError as error:
        if error.name is None or not (source == error.name
                                      or source.startswith(error.name + ".")):
            raise
        raise CommandLineError(f"argument model: no module named {error.name!r} (from "
                               f"{text!r}); put its folder on PYTHONPATH, or give "
                               f"FILE.py:NAME") from None


def load_model(text):
    """The model of the command line's MODEL: a paper model by name, or the
    :class:`flatnr.FlatModel` named NAME in ``FILE.py:NAME`` (a path; the file is
    imported as a module of its own, see :func:`_import_file`) or in
    ``package.module:NAME`` (imported from sys.path).

    Raises
    ------
    CommandLineError
        Naming ``model``: an unknown name, a missing file or module, an import that
        failed, no NAME in the module, or a NAME that is not a FlatModel.
    """
    if text in MODELS:
        return MODELS[text]
    source, colon, name = text.rpartition(":")
    if not (colon and source and name):
        raise CommandLineError(f"argument model: unknown model {text!r}; use one of "
                               f"{_model_choices()}")
    try:
        module = (_import_file(text, source) if source.endswith(".py") or "/" in source
                  else _import_module(text, source))
    except CommandLineError:
        raise
    except (Exception, SystemExit) as error:
        raise CommandLineError(f"argument model: importing {source!r} failed "
                               f"({type(error).__name__}: {error}); fix the module") from None
    if not hasattr(module, name):
        found = sorted(key for key, value in vars(module).items()
                       if isinstance(value, FlatModel))
        raise CommandLineError(f"argument model: {source!r} has no {name!r}; "
                               + (f"its FlatModels: {', '.join(found)}" if found else
                                  "it defines no flatnr.FlatModel"))
    model = getattr(module, name)
    if not isinstance(model, FlatModel):
        raise CommandLineError(f"argument model: {name!r} in {source!r} is a "
                               f"{type(model).__name__}, not a flatnr.FlatModel; name the "
                               f"model declared with flatnr.FlatModel(...)")
    return model


def _refuse(message):
    raise CommandLineError(f"argument reference: {message}")


def _constant(node):
    """The float value of the syntax tree ``node`` when it has no ``t``, else None (also
    when floats cannot tell: a domain error); CommandLineError for a number too large."""
    try:
        if isinstance(node, ast.Constant):
            value = float(node.value)
        elif isinstance(node, ast.Name):
            return _FLOATS[node.id] if node.id in CONSTANTS else None
        elif isinstance(node, ast.UnaryOp):
            value = _constant(node.operand)
            return None if value is None else -value if isinstance(node.op, ast.USub) else value
        elif isinstance(node, ast.BinOp):
            left, right = _constant(node.left), _constant(node.right)
            if isinstance(node.op, ast.Pow) and right is not None and abs(right) > MAX_POWER:
                _refuse(f"the exponent {ast.unparse(node.right)} is too large (at most "
                        f"{MAX_POWER} in magnitude)")
            if left is None or right is None:
                return None
            operation = {ast.Add: float.__add__, ast.Sub: float.__sub__,
                         ast.Mult: float.__mul__, ast.Div: float.__truediv__,
                         ast.Pow: math.pow}[type(node.op)]
            value = operation(left, right)
        else:
            arguments = [_constant(argument) for argument in node.args]
            if any(argument is None for argument in arguments):
                return None
            value = _FLOATS[node.func.id](*arguments)
    except OverflowError:
        value = math.inf
    except (ValueError, ZeroDivisionError, TypeError):
        return None
    if not abs(value) <= MAX_CONSTANT:
        _refuse(f"the number {ast.unparse(node)} is too large (at most {MAX_CONSTANT:g} "
                f"in magnitude)")
    return value


def _check_syntax(node):
    """Refuse any syntax but numbers, t, pi, E, + - * / ** and calls of FUNCTIONS."""
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, int | float):
            _refuse(f"{ast.unparse(node)} is not a real number; use numbers, t, pi, E and "
                    f"the functions {', '.join(FUNCTIONS)}")
    elif isinstance(node, ast.Name):
        if node.id in FUNCTIONS:
            _refuse(f"{node.id} is a function; call it, {node.id}(...)")
        if node.id != "t" and node.id not in CONSTANTS:
            _refuse(f"unknown name {node.id!r}; the expressions may use only t, pi, E and "
                    f"the functions {', '.join(FUNCTIONS)}")
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.UAdd | ast.USub):
        _check_syntax(node.operand)
    elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.BitXor):
        _refuse("^ is not a power here; write ** (t**2)")
    elif isinstance(node, ast.BinOp) and isinstance(
            node.op, ast.Add | ast.Sub | ast.Mult | ast.Div | ast.Pow):
        _check_syntax(node.left)
        _check_syntax(node.right)
    elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
          and node.func.id in FUNCTIONS and not node.keywords
          and not any(isinstance(argument, ast.Starred) for argument in node.args)):
        for argument in node.args:
            _check_syntax(argument)
    else:
        _refuse(f"{ast.unparse(node)[:40]!r} is not allowed; use numbers, t, pi, E, "
                f"+ - * / ** and the functions {', '.join(FUNCTIONS)}")


def parse_reference(text):
    """The reference of the command line's REFERENCE: a paper reference by name, or
    comma-separated expressions in ``t`` as a :class:`flatnr.Reference`
    (:meth:`~flatnr.Reference.from_expressions`, no start), named by the text.

    The text is Python syntax restricted to numbers, ``t``, ``pi``, ``E``, ``+ - * /
    **`` and calls of :data:`FUNCTIONS` (checked on its syntax tree), with constants
    of at most :data:`MAX_CONSTANT` and constant exponents of at most :data:`MAX_POWER`
    in magnitude; only then is it read by ``parse_expr`` with a namespace of just these
    names and no builtins.

    Raises
    ------
    CommandLineError
        Naming ``reference``, for anything else.
    """
    if text in REFERENCES:
        return text
    if not text.strip():
        _refuse(f"give {' or '.join(REFERENCES)} or expressions in t, e.g. "
                f"\"20*cos(t/4), 20*sin(t/4)\", not an empty text")
    if text.strip().isidentifier() and text.strip() not in {"t", *CONSTANTS}:
        _refuse(f"unknown reference {text!r}; use one of {', '.join(map(repr, REFERENCES))} "
                f"or comma-separated expressions in t, e.g. \"20*cos(t/4), 20*sin(t/4)\"")
    if len(text) > MAX_REFERENCE_LENGTH:
        _refuse(f"{len(text)} characters is too long (at most {MAX_REFERENCE_LENGTH})")
    try:
        tree = ast.parse(text.strip(), mode="eval").body
        parts = tree.elts if isinstance(tree, ast.Tuple) else [tree]
        for part in parts:
            _check_syntax(part)
            _constant(part)
        expressions = parse_expr(text.strip(), local_dict={"t": t},
                                 global_dict={"__builtins__": {}, "Integer": sp.Integer,
                                              "Float": sp.Float} | FUNCTIONS | CONSTANTS,
                                 transformations=(auto_number,))
    except SyntaxError as error:
        _refuse(f"{text!r} is not an expression ({error.msg}); give {' or '.join(REFERENCES)} "
                f"or comma-separated expressions in t, e.g. \"20*cos(t/4), 20*sin(t/4)\"")
    except (RecursionError, MemoryError):
        _refuse("the expressions are nested too deeply; simplify them")
    except (TypeError, ValueError, ArithmeticError) as error:
        _refuse(f"{text!r} cannot be read ({type(error).__name__}: {error}); check the "
                f"functions' arguments")
    expressions = list(expressions) if isinstance(expressions, tuple) else [expressions]
    for expression in expressions:
        if expression.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
            _refuse(f"{expression} is not finite; check the expressions")
    try:
        return Reference.from_expressions(expressions, name=text.strip())
    except ParameterError as error:
        _refuse(str(error).removeprefix(f"{error.parameter}: "))


def _initial_item(text):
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


def _parser():
    parser = _Parser(
        prog="flatnr", description="Newton-Raphson tracking control of differentially flat "
                                   "vehicles: the simulations and figures of the paper.")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = commands.add_parser("simulate", help="run one closed loop of §V",
                              description="Run one closed loop of §V and summarise it.",
                              epilog=_initial_table(),
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    run.set_defaults(run=_simulate)
    run.add_argument("model",
                     help=f"the model: {' or '.join(MODELS)} (the paper's vehicles), "
                          f"FILE.py:NAME (the flatnr.FlatModel called NAME in the Python "
                          f"file FILE.py) or package.module:NAME (the same in a module "
                          f"importable from PYTHONPATH)")
    run.add_argument("reference",
                     help=f"the reference r(t): {' or '.join(REFERENCES)} (§V, with the "
                          f"paper's starts), or comma-separated expressions in t, one per "
                          f"component of the flat output, e.g. \"20*cos(t/4), "
                          f"20*sin(t/4)\": numbers, t, pi, E, + - * / ** and "
                          f"{', '.join(FUNCTIONS)}; such a reference has no start, give the "
                          f"flat output's initial values")
    run.add_argument("--alpha", type=float,
                     help=f"speedup (default: the paper's, {_paper('alpha')}; required for "
                          f"any other model)")
    run.add_argument("--T", type=float,
                     help=f"prediction horizon in s (default: the paper's, {_paper('T')}; "
                          f"required for any other model)")
    run.add_argument("--dt", type=float, default=_DEFAULTS["dt"].default,
                     help="Euler step in s (default %(default)s)")
    run.add_argument("--t-final", type=float, default=_DEFAULTS["t_final"].default,
                     help="horizon in s (default %(default)s)")
    run.add_argument("--controller", choices=CONTROLLERS,
                     default=_DEFAULTS["controller"].default,
                     help="NR controller (default %(default)s)")
    run.add_argument("--method", choices=METHODS, default=_DEFAULTS["method"].default,
                     help="integration scheme (default %(default)s)")
    for key in INITIAL:
        run.add_argument(f"--{key}", type=float, metavar="X", help=_initial_help(key))
    run.add_argument("--initial", type=_initial_item, action="append", default=[],
                     metavar="NAME=VALUE",
                     help="an initial value of any model by its keyword of flatnr.simulate "
                          "(a component of z without \"_\", then 0: theta0=1.57); repeatable")
    run.add_argument("--json", action="store_true", help="print the summary as JSON")
    run.add_argument("--csv", metavar="FILE", help="write one row per step (no default)")
    run.add_argument("--every", type=_every, metavar="N",
                     help="with --csv: write every N-th sample only (default 1)")
    run.add_argument("--plot", metavar="FILE",
                     help="save the trajectory figure; the format from the suffix, PNG "
                          "without one (no default)")

    figures = commands.add_parser("figures", help="regenerate every paper figure",
                                  description="Regenerate every paper figure as PNG and PDF.")
    figures.set_defaults(run=_figures)
    figures.add_argument("outdir", help="output directory (created if missing)")
    figures.add_argument("--t-final", type=float,
                         help="shorter horizon in s for a quick look (default: the paper's)")

    bench = commands.add_parser("bench", help="time the public calls against references",
                                description="Time the public simulate, the command line and "
                                            "a new process's first call against a hand-written "
                                            "loop, python-control and plain Python "
                                            "(flatnr.bench).")
    bench.set_defaults(run=_bench)
    bench.add_argument("--output", type=Path, metavar="FILE",
                       help="where to write the JSON table (default out/bench/results.json)")
    bench.add_argument("--record", action="store_true",
                       help="write the recorded table the book shows, bench/results.json")
    bench.add_argument("--repeats", type=int, default=5, help="repeats per median (default 5)")
    bench.add_argument("--batch-repeats", type=int, default=3,
                       help="repeats of the 1000-run batch (default 3)")

    store = commands.add_parser("cache", help="show or clear the cache of generated code",
                                description="Show where flatnr keeps generated code and "
                                            "derivations (FLATNR_CACHE), and how much, or "
                                            "clear it.")
    store.set_defaults(run=_cache)
    store.add_argument("--clear", action="store_true", help="remove everything in the cache")

    from ..comparison import study as comparison
    from . import compare
    compared = commands.add_parser("compare", help="NR against the baseline controllers",
                                   description=comparison.DESCRIPTION)
    compare.add_arguments(compared)
    compared.set_defaults(run=compare.main)
    return parser


def summary(result, t_final, wall_time):
    """The summary of a :class:`flatnr.Simulation` (the ``--json`` document)."""
    window = result.t >= AFTER
    return {
        "model": result.model.name,
        "reference": result.reference.name,
        "parameters": {
            "alpha": result.alpha, "T": result.T, "dt": result.dt, "t_final": t_final,
            "controller": result.controller, "method": result.method,
            "initial_state": dict(zip(result.z_names, result.z[0].tolist(), strict=True)),
        },
        "final_error": float(result.error[-1]),
        "max_error_after_20s": float(result.error[window].max()) if window.any() else None,
        "wall_time_s": wall_time,
    }


def _text(document):
    """The human summary of :func:`summary`."""
    p = document["parameters"]
    late = document["max_error_after_20s"]
    return "\n".join([
        f"{document['model']} tracking "
        + (f"the {document['reference']}" if document["reference"] in REFERENCES else
           f"r(t) = ({document['reference']})")
        + f": alpha = {p['alpha']:g}, "
        f"T = {p['T']:g}, dt = {p['dt']:g}, t_final = {p['t_final']:g} s, "
        f"{p['controller']} controller, {p['method']}",
        "start: " + ", ".join(f"{name} = {value:g}" for name, value in p["initial_state"].items()),
        f"final error {document['final_error']:.3g} m, max error after {AFTER:g} s "
        + (f"n/a (t_final < {AFTER:g} s)" if late is None else f"{late:.3g} m"),
        f"wall time {document['wall_time_s']:.3g} s",
    ])


def columns(result):
    """The CSV columns of a simulation, ``{name: samples}``: t, the states, the inputs
    that are not states (an input of z, e.g. the unicycle's v, appears once), r (rx, ry
    when planar, else r1, r2, …), error; a name already taken gets the prefix ``input_``,
    ``reference_`` or ``tracking_``."""
    table = {"t": result.t} | dict(zip(result.z_names, result.z.T, strict=True))
    inputs = [(name, values) for name, values in zip(result.input_names, result.inputs.T,
                                                      strict=True) if name not in table]
    m = result.r.shape[1]
    names = REFERENCE_COLUMNS if m == 2 else tuple(f"r{i}" for i in range(1, m + 1))
    for role, items in (("input", inputs), ("reference", zip(names, result.r.T, strict=True)),
                        ("tracking", [("error", result.error)])):
        for name, values in items:
            table[f"{role}_{name}" if name in table else name] = values
    return table


def _words(texts):
    """Each text (at most 4 ASCII characters) as one little-endian uint32, NUL-padded."""
    return np.frombuffer(b"".join(text.encode().ljust(4, b"\0") for text in texts), dtype="<u4")


@functools.cache
def _tables():
    """The lookup tables of :func:`_cells`: 10^n in long double for n = -400 … 400; the
    4-digit groups 0000 … 9999 in full and without trailing zeros; "e±XX[X]" in two words."""
    powers = np.array([f"1e{n}" for n in range(-400, 401)], dtype=np.longdouble)
    exponents = [f"e{k:+03d}" for k in range(-400, 401)]
    return (powers, _words(f"{g:04d}" for g in range(10000)),
            _words(f"{g:04d}".rstrip("0") for g in range(10000)),
            _words(e[:4] for e in exponents), _words(e[4:] for e in exponents))


def _cells(values, separators):
    """The finite float64 ``values`` (1-D) as text, each cell followed by its separator.

    Each value x is D·10^(k-16) with D the 17-digit integer nearest to |x|·10^(16-k),
    10^k <= |x| < 10^(k+1), computed in long double (64-bit significand): its relative
    error is at most 2^-63, so |D - |x|·10^(16-k)| <= 0.511 while half the gap from x to
    its neighbouring floats is at least 0.555 units of D (|x| >= 10^k, ulp >= |x|·2^-53),
    hence the decimal reads back as x. Cells are laid out in 7 words with NUL padding:
    sign, leading digit, "."; four groups of 4 digits; the exponent; the separator.
    """
    powers, full, stripped, exponent_head, exponent_tail = _tables()
    magnitude = np.abs(values)
    zero = magnitude == 0
    magnitude[zero] = 1.0
    k = np.floor(np.log10(magnitude)).astype(np.int64)
    big = magnitude.astype(np.longdouble)
    digits = np.rint(big * powers.take(416 - k))
    for wrong, shift in ((digits >= 1e17, 1), (digits < 1e16, -1)):
        index = np.flatnonzero(wrong)
        k[index] += shift
        digits[index] = np.rint(big[index] * powers.take(416 - k[index]))
    digits = digits.astype(np.uint64)
    digits[zero] = 0
    high = (digits // np.uint64(10**8)).astype(np.int64)
    low = (digits - high.astype(np.uint64) * np.uint64(10**8)).astype(np.int64)
    lead, high = np.divmod(high, 10**8)
    groups = (high // 10**4, high % 10**4, low // 10**4, low % 10**4)
    last = np.full(len(values), -1)
    for i, group in enumerate(groups):
        last[group != 0] = i
    words = np.empty((7, len(values)), dtype="<u4")
    words[0] = (np.signbit(values) * ord("-") | (lead + ord("0")) << 8
                | (last >= 0) * (ord(".") << 16))
    for i, group in enumerate(groups):
        words[1 + i] = np.where(last > i, full.take(group), stripped.take(group))
    words[5] = np.where(zero, 0, exponent_head.take(k + 400))
    words[6] = np.where(zero, 0, exponent_tail.take(k + 400)) | separators.astype("<u4") << 8
    return np.ascontiguousarray(words.T).tobytes().replace(b"\0", b"")


def format_csv(table, every=1):
    """The CSV text of ``table`` ``{name: samples}`` (finite floats): a header line, then
    every ``every``-th row, each float as a decimal that reads back as the same float."""
    data = np.column_stack([np.asarray(values, dtype=float) for values in table.values()])
    data = data[::every]
    header = (",".join(table) + "\n").encode()
    if not _EXTENDED:
        return header + "".join(",".join(map(repr, row)) + "\n" for row in data.tolist()).encode()
    separators = np.full((CHUNK, data.shape[1]), ord(","), dtype=np.uint8)
    separators[:, -1] = ord("\n")
    return header + b"".join(
        _cells(data[first:first + CHUNK].ravel(), separators[:len(data) - first].ravel())
        for first in range(0, len(data), CHUNK))


def drawn_samples(result):
    """The indices of the samples of ``result`` that its trajectory figure draws.

    The first and the last sample, every whole second (the heading arrows), and along
    the vehicle's and the reference's path one sample per 1/:data:`DRAWN` of the
    figure's extent (at most 4·DRAWN per path): the rest lie within that distance of
    the drawn polyline, below a pixel.
    """
    from ..plotting import whole_seconds

    keep = np.zeros(len(result.t), dtype=bool)
    keep[[0, -1]] = True
    keep[whole_seconds(result.t)] = True
    paths = [flat_output_path(result), result.r]
    with np.errstate(all="ignore"):
        span = float(np.ptp(np.concatenate(paths), axis=0).max())
        for path in paths:
            length = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
            step = max(span / DRAWN, length[-1] / (4 * DRAWN), np.finfo(float).tiny)
            cell = np.floor(length / step)
            keep[1:] |= cell[1:] != cell[:-1]
    return np.flatnonzero(keep)


def flat_output_path(result):
    """The flat output y(t) of ``result``, shape (N, m): its columns of z, or of Ψ(z)
    when the flat output is not a component of z."""
    chain = result.model.chain
    if all(c in chain.z for c in result.model.flat_output):
        return result.z[:, [chain.z.index(c) for c in result.model.flat_output]]
    return result.w[:, :chain.m]


def _drawn(result):
    """``result`` with only its :func:`drawn_samples` (every per-sample array cut)."""
    index = drawn_samples(result)
    count = len(result.t)
    cut = {field.name: getattr(result, field.name)[index] for field in dataclasses.fields(result)
           if isinstance(getattr(result, field.name), np.ndarray)
           and len(getattr(result, field.name)) == count}
    return dataclasses.replace(result, **cut)


def _pyplot():
    """matplotlib.pyplot on the file-only "Agg" backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _plot_format(name):
    """The figure format of the file ``name`` from its suffix (PNG without one);
    CommandLineError for a format matplotlib cannot write here."""
    from matplotlib.backend_bases import FigureCanvasBase

    suffix = Path(name).suffix.lower().removeprefix(".")
    if not suffix:
        return "png"
    formats = sorted(set(FigureCanvasBase.get_supported_filetypes()) - set(NO_PLOT_FORMATS))
    if suffix in NO_PLOT_FORMATS:
        raise CommandLineError(f"argument --plot: the format {suffix} {NO_PLOT_FORMATS[suffix]}; "
                               f"use one of {', '.join(formats)}")
    if suffix not in formats:
        raise CommandLineError(f"argument --plot: unknown figure format {suffix!r} (from the "
                               f"file name {name!r}); use one of {', '.join(formats)}")
    return suffix


def _check_plot(model):
    """CommandLineError unless the figure can draw ``model``'s flat output (planar)."""
    m = len(model.flat_output)
    if m != 2:
        raise CommandLineError(f"argument --plot: the figure draws a planar path; the "
                               f"{model.name}'s flat output has {m} component"
                               f"{'s' * (m != 1)}; leave out --plot (--csv has every sample)")


def _plot(result, stream, format):
    """Draw the trajectory into ``stream``: a vehicle's with its heading
    (:func:`flatnr.plotting.plot_trajectory`), any other model's flat output path."""
    plt = _pyplot()
    from .. import plotting

    fig, ax = plotting.figure(figsize=(6.0, 5.5))
    title = (f"{result.model.name}, {result.reference.name}: α = {result.alpha:g}, "
             f"T = {result.T:g} s")
    drawn = _drawn(result)
    try:
        if {"px", "py", "theta"} <= set(result.z_names):
            plotting.plot_trajectory(ax, drawn, vehicle=result.model.name, title=title)
        else:
            path = flat_output_path(drawn)
            names = ", ".join(f"${sp.latex(c)}$" for c in result.model.flat_output)
            plotting.plot_reference(ax, drawn.r[:, 0], drawn.r[:, 1], label="reference $r(t)$")
            plotting.plot_system(ax, path[:, 0], path[:, 1],
                                 label=f"{result.model.name} ({names})")
            ax.plot(path[0, 0], path[0, 1], "o", color=plotting.START, ms=6, zorder=5,
                    label="start")
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel(f"${sp.latex(result.model.flat_output[0])}$")
            ax.set_ylabel(f"${sp.latex(result.model.flat_output[1])}$")
            ax.set_title(title)
        ax.legend(loc="best", fontsize=8.5)
        fig.savefig(stream, format=format)
    finally:
        plt.close(fig)


def _output(argument, text):
    """The checked output path of ``argument`` (``--csv FILE``): CommandLineError unless
    its directory exists and is writable and it is not a directory nor a special file (a
    name too long for the file system fails the first look-up)."""
    if not text:
        raise CommandLineError(f"argument {argument}: give a file name, not an empty one")
    try:
        path = Path(os.path.realpath(text))
        parent = path.parent
        if path.is_dir():
            raise CommandLineError(f"argument {argument}: {text!r} is a directory; give a "
                                   f"file name")
        if path.exists() and not path.is_file():
            raise CommandLineError(f"argument {argument}: {text!r} exists and is not a regular "
                                   f"file; give a file name")
        if not parent.is_dir():
            raise CommandLineError(f"argument {argument}: cannot write {text!r}: the directory "
                                   f"{str(parent)!r} does not exist; create it first")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise CommandLineError(f"argument {argument}: cannot write {text!r}: the directory "
                                   f"{str(parent)!r} is not writable")
    except (OSError, ValueError) as error:
        raise CommandLineError(f"argument {argument}: cannot write {text!r}: "
                               f"{getattr(error, 'strerror', None) or error}") from None
    return path


def _outputs(arguments):
    """The checked output files of ``simulate``, ``{argument: path}``; CommandLineError
    when one is unusable or two are the same file."""
    if arguments.every is not None and arguments.csv is None:
        raise CommandLineError("argument --every: only with --csv (it thins the CSV rows)")
    paths = {argument: _output(argument, text)
             for argument, text in (("--csv", arguments.csv), ("--plot", arguments.plot))
             if text is not None}
    if "--plot" in paths:
        _plot_format(arguments.plot)
    if len(set(paths.values())) < len(paths):
        raise CommandLineError(f"argument --plot: the same file as --csv ({arguments.plot!r}); "
                               f"give two different files")
    return paths


def _remove(paths):
    for path in paths:
        try:
            os.unlink(path)
        except OSError:
            pass


def write_files(files):
    """Write ``files`` ``{argument: (path, write)}``, ``write(stream)`` filling a binary
    stream, all or none: each to a temporary file in the path's directory, then, when
    all are written, each renamed onto its path (a failed rename removes the files
    already renamed). The files get the mode of a new file (0666 less the umask).
    Raises CommandLineError naming the argument of the file that failed."""
    umask = os.umask(0)
    os.umask(umask)
    temporaries, renamed = {}, []
    argument = None
    try:
        for argument in files:
            path, write = files[argument]
            handle, temporaries[argument] = tempfile.mkstemp(dir=path.parent, prefix=".flatnr-",
                                                             suffix=".tmp")
            with os.fdopen(handle, "wb") as stream:
                write(stream)
            os.chmod(temporaries[argument], 0o666 & ~umask)
        for argument in files:
            os.replace(temporaries[argument], files[argument][0])
            renamed.append(files[argument][0])
            del temporaries[argument]
    except BaseException as error:
        _remove([*temporaries.values(), *renamed])
        if not isinstance(error, Exception):
            raise
        reason = (error.strerror or str(error) if isinstance(error, OSError)
                  else f"{type(error).__name__}: {error}")
        raise CommandLineError(f"argument {argument}: cannot write "
                               f"{str(files[argument][0])!r}: {reason}") from None


def _first_non_finite(table):
    """``(name, index)`` of the first non-finite sample of ``table``, or None."""
    for name, values in table.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            return name, int(bad[0])
    return None


def _run_text(arguments, alpha, T, initial, options):
    """The run as options, for the messages of a failed run."""
    numbers = {"--alpha": alpha, "--T": T, "--dt": arguments.dt, "--t-final": arguments.t_final}
    text = " ".join(f"{option} {value!r}" for option, value in numbers.items())
    text += "".join(f" --{key} {value!r}" if options[key] == f"--{key}" else
                    f" --initial {key}={value!r}" for key, value in initial.items())
    return (f"simulate {shlex.quote(arguments.model)} {shlex.quote(arguments.reference)} "
            f"{text} --controller {arguments.controller} --method {arguments.method}")


def _initial_values(arguments):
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


def _initial_options(model):
    """The option of each initial value of ``model``: ``--px0`` where there is one,
    else ``--initial x10``; none when its chain cannot be derived."""
    try:
        keys = _initial_keys(model)
    except Exception:
        return {}
    return {key: f"--{key}" if key in INITIAL else f"--initial {key}" for key in keys}


def _numbers(model, arguments):
    """α and T: the options, else the paper's; CommandLineError naming the one missing
    for a model the paper has no setting for."""
    paper = setting(model)
    for option, value in (("--alpha", arguments.alpha), ("--T", arguments.T)):
        if value is None and paper is None:
            raise CommandLineError(f"argument {option}: required for the {model.name}, as "
                                   f"the paper has no setting for it; give {option} X")
    return (paper.alpha if arguments.alpha is None else arguments.alpha,
            paper.T if arguments.T is None else arguments.T)


def _reference(model, arguments):
    """The checked reference of the run: a name, or a Reference with one expression per
    component of the model's flat output (CommandLineError otherwise)."""
    reference = parse_reference(arguments.reference)
    m = len(model.flat_output)
    if isinstance(reference, Reference) and reference.m != m:
        raise CommandLineError(f"argument reference: {reference.m} expression"
                               f"{'s' * (reference.m != 1)} for the {model.name}'s flat output "
                               f"of {m} components ({', '.join(map(str, model.flat_output))}); "
                               f"give {m}, separated by commas")
    return reference


def _simulate(arguments):
    paths = _outputs(arguments)
    model = load_model(arguments.model)
    reference = _reference(model, arguments)
    initial, options = _initial_values(arguments)
    alpha, T = _numbers(model, arguments)
    if "--plot" in paths:
        _check_plot(model)
    run = _run_text(arguments, alpha, T, initial, options)
    start = time.perf_counter()
    try:
        with np.errstate(all="ignore"):
            result = simulate(model, reference, alpha, T, dt=arguments.dt,
                              t_final=arguments.t_final, controller=arguments.controller,
                              method=arguments.method, **initial)
    except ParameterError as error:
        raise CommandLineError(_parameter_message(error, _initial_options(model) | options)
                               ) from None
    except TrajectoryError as error:
        raise CommandLineError(f"{error}; the run: {run}") from None
    except MemoryError:
        raise CommandLineError(f"argument --t-final/--dt: the run needs more memory than there "
                               f"is for t_final / dt = {arguments.t_final / arguments.dt:.3g} "
                               f"steps; shorten --t-final or enlarge --dt") from None
    except Exception as error:
        raise CommandLineError(f"the run failed ({type(error).__name__}: {error}); the run: "
                               f"{run}") from None
    wall_time = time.perf_counter() - start
    try:
        with np.errstate(all="ignore"):
            table = columns(result)
    except TrajectoryError as error:
        raise CommandLineError(f"{error}; the run: {run}") from None
    bad = _first_non_finite(table)
    if bad is not None:
        name, index = bad
        raise CommandLineError(f"the run's {name} is {table[name][index]} at t = "
                               f"{result.t[index]:.6g} s, not a finite number (the numbers "
                               f"overflowed); the run: {run}")
    document = summary(result, arguments.t_final, wall_time)
    writers = {}
    if "--csv" in paths:
        text = format_csv(table, arguments.every or 1)
        writers["--csv"] = (paths["--csv"], lambda stream: stream.write(text))
    if "--plot" in paths:
        format = _plot_format(arguments.plot)
        writers["--plot"] = (paths["--plot"], lambda stream: _plot(result, stream, format))
    write_files(writers)
    print(json.dumps(document, indent=2, allow_nan=False) if arguments.json else _text(document))
    return 0


def progress_bar(done, total, name, width=30):
    """Draw ``[####....] done/total name`` over the previous one on stderr (a terminal
    only: a file or pipe gets just the result or the one error line)."""
    if not sys.stderr.isatty():
        return
    filled = round(width * done / total)
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {name:<60}"
                     + ("\n" if done == total else ""))
    sys.stderr.flush()


def _output_directory(text):
    """The checked ``figures`` output directory: CommandLineError unless it is a
    directory or can be made one (its nearest existing ancestor is a writable directory)."""
    if not text:
        raise CommandLineError("argument outdir: give a directory, not an empty name")
    try:
        path = Path(os.path.realpath(text))
        existing = next(p for p in (path, *path.parents) if p.exists())
        if not existing.is_dir():
            raise CommandLineError(f"argument outdir: {str(existing)!r} is not a directory")
        if not os.access(existing, os.W_OK | os.X_OK):
            raise CommandLineError(f"argument outdir: the directory {str(existing)!r} is not "
                                   f"writable")
    except (OSError, ValueError) as error:
        raise CommandLineError(f"argument outdir: cannot write {text!r}: "
                               f"{getattr(error, 'strerror', None) or error}") from None
    return path


def _figures(arguments):
    outdir = _output_directory(arguments.outdir)
    _pyplot()
    from ..paper import figures

    open_line = []

    def progress(done, total, name):
        open_line[:] = [done < total]
        progress_bar(done, total, name)

    try:
        try:
            written = figures.write_all(outdir, formats=("png", "pdf"), progress=progress,
                                        t_final=arguments.t_final)
        finally:
            if any(open_line):
                sys.stderr.write("\n")
    except ParameterError as error:
        raise CommandLineError(_parameter_message(error)) from None
    except TrajectoryError as error:
        raise CommandLineError(f"{error}; the run: figures --t-final {arguments.t_final!r}"
                               ) from None
    except OSError as error:
        raise CommandLineError(f"argument outdir: cannot write {arguments.outdir!r}: "
                               f"{error.strerror or error}") from None
    print(f"wrote {len(written)} files to {arguments.outdir}")
    return 0


def _one_line(text):
    """``text`` with its line breaks escaped (``\\n``), so that it stays one line."""
    return "".join(c.encode("unicode_escape").decode() if c in LINE_BREAKS else c for c in text)


def _bench(arguments):
    from ..paper import benchmark as bench

    try:
        if arguments.record and arguments.output is not None:
            raise ParameterError("output", "not allowed with --record (which writes "
                                           "bench/results.json); give one of them")
        output = bench.check_output(bench.RECORDED if arguments.record else
                                    arguments.output or bench.OUTPUT)
        repeats = require_count("repeats", arguments.repeats, "repeats per median")
        batch_repeats = require_count("batch_repeats", arguments.batch_repeats,
                                      "repeats of the batch")
    except ParameterError as error:
        raise CommandLineError(_parameter_message(error)) from None
    results = bench.run(repeats, batch_repeats)
    print(bench.table(results))
    print(f"\nwrote {bench.write(results, output)}")
    return 0


def _cache(arguments):
    from ..system import cache

    try:
        if arguments.clear:
            print(f"removed {cache.clear()} files from {cache.directory()}")
            return 0
        entries, size = cache.usage()
        limit = cache.size_limit()
    except OSError as error:
        raise CommandLineError(str(error)) from None
    print(f"{cache.directory()}: {entries} files, {size / 2**20:.1f} MiB "
          f"(bound {limit / 2**20:.0f} MiB, FLATNR_CACHE_SIZE)")
    return 0


def main(argv=None):
    """Run the command line on ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        arguments = _parser().parse_args(argv)
        return arguments.run(arguments)
    except SystemExit as exit:
        return 0 if exit.code is None else exit.code
    except CommandLineError as error:
        print(f"flatnr: error: {_one_line(str(error))}", file=sys.stderr)
        return 2
