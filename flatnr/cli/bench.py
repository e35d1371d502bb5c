"""``python -m flatnr bench``: the timings of :mod:`flatnr.paper.benchmark` and their
table."""

from pathlib import Path

from ..errors import ParameterError, require_count
from .errors import CommandLineError, parameter_message

HELP = "time the public calls against references"
DESCRIPTION = ("Time the public simulate, the command line and a new process's first call "
               "against a hand-written loop, python-control and plain Python (flatnr.bench).")


def add_arguments(parser):
    """Add the ``bench`` command's options to ``parser`` (an argparse parser)."""
    parser.add_argument("--output", type=Path, metavar="FILE",
                        help="where to write the JSON table (default out/bench/results.json)")
    parser.add_argument("--record", action="store_true",
                        help="write the recorded table the book shows, bench/results.json")
    parser.add_argument("--repeats", type=int, default=5,
                        help="repeats per median (default 5)")
    parser.add_argument("--batch-repeats", type=int, default=3,
                        help="repeats of the 1000-run batch (default 3)")


def main(arguments):
    """Run the ``bench`` command on parsed ``arguments``; return the exit status."""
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
        raise CommandLineError(parameter_message(error)) from None
    results = bench.run(repeats, batch_repeats)
    print(bench.table(results))
    print(f"\nwrote {bench.write(results, output)}")
    return 0
