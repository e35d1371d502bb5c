"""The command line, ``python -m flatnr simulate|figures|bench|cache|compare``
(``main``).

One module per command, each with ``HELP``, ``DESCRIPTION``, ``add_arguments(parser)`` and
``main(arguments)``: :mod:`~flatnr.cli.simulate` runs one closed loop of §V and summarises
it, optionally writing the samples as CSV and the trajectory as a figure;
:mod:`~flatnr.cli.figures` regenerates every paper figure; :mod:`~flatnr.cli.bench` runs
:func:`flatnr.paper.benchmark.run` and writes its table; :mod:`~flatnr.cli.cache` shows or clears
:mod:`flatnr.system.cache`; :mod:`~flatnr.cli.compare` runs NR against the baselines. Beside them,
the parts of ``simulate``: :mod:`~flatnr.cli.loading` (MODEL as ``FILE.py:NAME``),
:mod:`~flatnr.cli.initial` (the initial values), :mod:`~flatnr.cli.conditions` (limits,
noise, delay, barriers, the CommonRoad plant), :mod:`~flatnr.cli.csv_format`,
:mod:`~flatnr.cli.plots` and :mod:`~flatnr.cli.report`; and :mod:`~flatnr.cli.errors` (the
one error line).

Every command keeps one contract: status 0 and its result on stdout; a bad argument or a
failed run gives status 2, nothing on stdout and one line ``flatnr: error: ...`` on stderr
that names the argument. Numbers may be negative in any notation after a space
(``--px0 -1.2e1``). Options are not abbreviated; a repeated option takes its last value.
"""

import argparse
import re
import sys

from ..progress import progress_bar
from . import bench, cache, compare, figures, simulate
from .csv_format import columns, format_csv
from .errors import CommandLineError, one_line
from .loading import load_model
from .plots import drawn_samples, flat_output_path
from .report import summary
from .simulate import parse_reference, write_files

COMMANDS = {"simulate": simulate, "figures": figures, "bench": bench, "cache": cache,
            "compare": compare}
"""The commands and their modules, in the order of ``--help``."""
NUMBER = re.compile(r"^-(?:\d[\d_]*\.?[\d_]*|\.\d[\d_]*)(?:e[+-]?\d[\d_]*)?$"
                    r"|^-(?:inf|infinity|nan)$", re.IGNORECASE)
"""A negative number in any notation float() reads: a value, never an option."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors, negative numbers as values, no abbreviations."""

    def __init__(self, **kwargs):
        super().__init__(**({"allow_abbrev": False} | kwargs))
        self._negative_number_matcher = NUMBER

    def error(self, message):
        raise CommandLineError(message)


def _parser():
    """The parser of the whole command line: a subparser per command of COMMANDS."""
    parser = _Parser(
        prog="flatnr", description="Newton-Raphson tracking control of differentially flat "
                                   "vehicles: the simulations and figures of the paper.")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module in COMMANDS.items():
        command = commands.add_parser(name, help=module.HELP, description=module.DESCRIPTION)
        module.add_arguments(command)
        command.set_defaults(run=module.main)
    return parser


def main(argv=None):
    """Run the command line on ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        arguments = _parser().parse_args(argv)
        return arguments.run(arguments)
    except SystemExit as exit:
        return 0 if exit.code is None else exit.code
    except CommandLineError as error:
        print(f"flatnr: error: {one_line(str(error))}", file=sys.stderr)
        return 2


__all__ = ["CommandLineError", "columns", "drawn_samples", "flat_output_path", "format_csv",
           "load_model", "main", "parse_reference", "progress_bar", "summary", "write_files"]
