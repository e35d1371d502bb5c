"""``python -m flatnr figures``: every paper figure as PNG and PDF
(:func:`flatnr.paper.figures.write_all`), with a progress bar and its time estimate on a
terminal."""

import sys

from .. import output
from ..errors import ParameterError, TrajectoryError
from ..progress import ProgressBar
from .errors import CommandLineError, parameter_message
from .plots import pyplot

HELP = "regenerate every paper figure"
DESCRIPTION = "Regenerate every paper figure as PNG and PDF."


def add_arguments(parser):
    """Add the ``figures`` command's arguments to ``parser`` (an argparse parser)."""
    parser.add_argument("outdir", help="output directory (created if missing)")
    parser.add_argument("--t-final", type=float,
                        help="shorter horizon in s for a quick look (default: the paper's)")


def main(arguments):
    """Run the ``figures`` command on parsed ``arguments``; return the exit status. The
    output directory is checked first; an error comes after the progress bar, on a line
    of its own."""
    try:
        outdir = output.check_directory("outdir", arguments.outdir)
    except ParameterError as error:
        raise CommandLineError(parameter_message(error)) from None
    pyplot()
    from ..paper import figures

    open_line, bar = [], ProgressBar()

    def progress(done, total, name):
        open_line[:] = [done < total]
        bar(done, total, name)

    try:
        try:
            written = figures.write_all(outdir, formats=("png", "pdf"), progress=progress,
                                        t_final=arguments.t_final)
        finally:
            if any(open_line):
                sys.stderr.write("\n")
    except ParameterError as error:
        raise CommandLineError(parameter_message(error)) from None
    except TrajectoryError as error:
        raise CommandLineError(f"{error}; the run: figures --t-final {arguments.t_final!r}"
                               ) from None
    except OSError as error:
        raise CommandLineError(f"argument outdir: cannot write {arguments.outdir!r}: "
                               f"{getattr(error, 'reason', None) or error.strerror or error}"
                               ) from None
    print(f"wrote {len(written)} files to {arguments.outdir}")
    return 0
