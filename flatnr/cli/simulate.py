"""``python -m flatnr simulate``: one closed loop of §V, summarised, optionally written as
CSV and drawn.

The paper's α, T, Euler step, horizon and starts by default. The model may also be a
researcher's own :class:`flatnr.FlatModel`, ``FILE.py:NAME`` or ``package.module:NAME``
(:func:`~flatnr.cli.loading.load_model`), and the reference comma-separated expressions in
``t`` (:func:`parse_reference`, read by :meth:`flatnr.Reference.from_text`).

The contract: status 0 and a summary on stdout on success; any bad argument or failed run
gives status 2, nothing on stdout, one line ``flatnr: error: ...`` on stderr that names the
argument, and writes nothing. The output paths are checked before the simulation; the files
are written all or none (:func:`flatnr.output.write_files`). A run with a non-finite number
among its results is a failed run.
"""

import argparse
import inspect
import json
import shlex
import time

import numpy as np

from .. import output
from ..errors import ParameterError, TrajectoryError
from ..paper.scenarios import MODELS, setting
from ..simulation.run import METHODS, _initial_state, simulate
from ..system.controllers import CONTROLLERS
from ..system.expressions import EXAMPLE, FUNCTIONS
from ..system.references import REFERENCES, Reference, get_reference
from . import conditions, initial, plots
from .csv_format import columns, format_csv
from .errors import CommandLineError, parameter_message
from .loading import load_model
from .report import summary, text

HELP = "run one closed loop of §V"
DESCRIPTION = "Run one closed loop of §V and summarise it."
_DEFAULTS = inspect.signature(simulate).parameters


def _paper(attribute):
    return ", ".join(f"{name} {getattr(setting(name), attribute):g}" for name in MODELS)


def _every(text):
    """``--every``: an integer >= 1."""
    try:
        every = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got "
                                                 f"{text!r}") from None
    if every < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return every


def add_arguments(parser):
    """Add the ``simulate`` command's arguments to ``parser`` (an argparse parser)."""
    parser.epilog = initial.initial_table()
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("model",
                        help=f"the model: {' or '.join(MODELS)} (the paper's vehicles), "
                             f"FILE.py:NAME (the flatnr.FlatModel called NAME in the Python "
                             f"file FILE.py) or package.module:NAME (the same in a module "
                             f"importable from PYTHONPATH)")
    parser.add_argument("reference",
                        help=f"the reference r(t): {' or '.join(REFERENCES)} (§V, with the "
                             f"paper's starts), or comma-separated expressions in t, one per "
                             f"component of the flat output, e.g. {EXAMPLE}: numbers, t, pi, "
                             f"E, + - * / ** and {', '.join(FUNCTIONS)}; such a reference has "
                             f"no start, give the flat output's initial values")
    parser.add_argument("--alpha", type=float,
                        help=f"speedup (default: the paper's, {_paper('alpha')}; required for "
                             f"any other model)")
    parser.add_argument("--T", type=float,
                        help=f"prediction horizon in s (default: the paper's, {_paper('T')}; "
                             f"required for any other model)")
    parser.add_argument("--dt", type=float, default=_DEFAULTS["dt"].default,
                        help="Euler step in s (default %(default)s)")
    parser.add_argument("--t-final", type=float, default=_DEFAULTS["t_final"].default,
                        help="horizon in s (default %(default)s)")
    parser.add_argument("--controller", choices=CONTROLLERS,
                        default=_DEFAULTS["controller"].default,
                        help="NR controller (default %(default)s)")
    parser.add_argument("--method", choices=METHODS, default=_DEFAULTS["method"].default,
                        help="integration scheme (default %(default)s)")
    initial.add_arguments(parser)
    conditions.add_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--csv", metavar="FILE", help="write one row per step (no default)")
    parser.add_argument("--every", type=_every, metavar="N",
                        help="with --csv: write every N-th sample only (default 1)")
    parser.add_argument("--plot", metavar="FILE",
                        help="save the trajectory figure; the format from the suffix, PNG "
                             "without one (no default)")


def parse_reference(text):
    """The reference of the command line's REFERENCE: a paper reference by name, or
    comma-separated expressions in ``t`` as a :class:`flatnr.Reference`
    (:meth:`~flatnr.Reference.from_text`, no start), named by the text.

    Raises
    ------
    CommandLineError
        Naming ``reference``, for anything else.
    """
    if text in REFERENCES:
        return text
    stripped = text.strip()
    if not stripped:
        raise CommandLineError(f"argument reference: give {' or '.join(REFERENCES)} or "
                               f"expressions in t, e.g. {EXAMPLE}, not an empty text")
    if stripped.isidentifier() and stripped not in {"t", "pi", "E"}:
        raise CommandLineError(f"argument reference: unknown reference {text!r}; use one of "
                               f"{', '.join(map(repr, REFERENCES))} or comma-separated "
                               f"expressions in t, e.g. {EXAMPLE}")
    try:
        return Reference.from_text(text)
    except ParameterError as error:
        raise CommandLineError(parameter_message(error, {"text": "reference"})) from None


def _outputs(arguments):
    """The checked output files of ``simulate``, ``{argument: path}``; CommandLineError
    when one is unusable or two are the same file."""
    if arguments.every is not None and arguments.csv is None:
        raise CommandLineError("argument --every: only with --csv (it thins the CSV rows)")
    try:
        paths = {f"--{name}": output.check_file(name, getattr(arguments, name))
                 for name in ("csv", "plot") if getattr(arguments, name) is not None}
    except ParameterError as error:
        raise CommandLineError(parameter_message(error)) from None
    if "--plot" in paths:
        plots.plot_format(arguments.plot)
    if len(set(paths.values())) < len(paths):
        raise CommandLineError(f"argument --plot: the same file as --csv ({arguments.plot!r}); "
                               f"give two different files")
    return paths


def write_files(files):
    """Write ``files`` ``{argument: (path, write)}``, ``write(stream)`` filling a binary
    stream, all or none (:func:`flatnr.output.write_files`). Raises CommandLineError
    naming the argument of the file that failed."""
    arguments = {path: argument for argument, (path, _) in files.items()}
    try:
        output.write_files(dict(files.values()))
    except output.OutputError as error:
        raise CommandLineError(f"argument {arguments[error.path]}: {error.strerror}") from None


def _first_non_finite(table):
    """``(name, index)`` of the first non-finite sample of ``table``, or None."""
    for name, values in table.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            return name, int(bad[0])
    return None


def _run_text(arguments, alpha, T, values, options):
    """The run as options, for the messages of a failed run."""
    numbers = {"--alpha": alpha, "--T": T, "--dt": arguments.dt, "--t-final": arguments.t_final}
    line = " ".join(f"{option} {value!r}" for option, value in numbers.items())
    line += "".join(f" --{key} {value!r}" if options[key] == f"--{key}" else
                    f" --initial {key}={value!r}" for key, value in values.items())
    return (f"simulate {shlex.quote(arguments.model)} {shlex.quote(arguments.reference)} "
            f"{line} --controller {arguments.controller} --method {arguments.method}"
            f"{conditions.text(arguments)}")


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


def main(arguments):
    """Run the ``simulate`` command on parsed ``arguments``; return the exit status.

    Raises
    ------
    flatnr.cli.CommandLineError
        For a bad argument or a failed run (the one error line).
    """
    paths = _outputs(arguments)
    model = load_model(arguments.model)
    reference = _reference(model, arguments)
    values, options = initial.initial_values(arguments)
    alpha, T = _numbers(model, arguments)
    real = conditions.keywords(arguments)
    options = initial.initial_options(model) | options | conditions.options(arguments)
    if arguments.plant is not None:
        try:
            z0 = _initial_state(model, get_reference(reference), values)
        except ParameterError as error:
            raise CommandLineError(parameter_message(error, options)) from None
        real["plant"] = conditions.commonroad_plant(model, z0)
    run = _run_text(arguments, alpha, T, values, options)
    start = time.perf_counter()
    try:
        with np.errstate(all="ignore"):
            result = simulate(model, reference, alpha, T, dt=arguments.dt,
                              t_final=arguments.t_final, controller=arguments.controller,
                              method=arguments.method, **real, **values)
    except ParameterError as error:
        raise CommandLineError(parameter_message(error, options)) from None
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
    if arguments.noise:
        document["noise_seed"] = result.seed
    writers = {}
    if "--csv" in paths:
        csv = format_csv(table, arguments.every or 1)
        writers["--csv"] = (paths["--csv"], lambda stream: stream.write(csv))
    if "--plot" in paths:
        format = plots.plot_format(arguments.plot)
        writers["--plot"] = (paths["--plot"],
                             lambda stream: plots.plot_run(result, stream, format))
    write_files(writers)
    print(json.dumps(document, indent=2, allow_nan=False) if arguments.json else text(document))
    return 0
