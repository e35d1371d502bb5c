"""``python -m flatnr compare``: the comparison of :mod:`flatnr.comparison` from the
command line."""

import json
import sys
from pathlib import Path

from .. import output as outputs
from ..comparison import baselines, study, tasks
from ..comparison.study import (
    CONTROLLERS,
    RECORDED,
    STORED_CONTROLLERS,
    json_value,
    table,
    trajectories_path,
    trajectory_key,
)
from ..errors import ParameterError
from ..progress import progress_bar
from .errors import CommandLineError, parameter_message

HELP = "NR against the baseline controllers"
DESCRIPTION = study.DESCRIPTION


def _names(text, known, what):
    names = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in known]
    if unknown or not names:
        raise ParameterError(what, f"unknown {what} {unknown or text!r}; use a comma-separated "
                                   f"list of {', '.join(known)}")
    return names


def add_arguments(parser):
    """Add the ``compare`` command's options to ``parser`` (an argparse parser)."""
    parser.add_argument("--tasks", metavar="LIST",
                        help="comma-separated task names (default: all: sine, spiral, "
                             "lane-change, stanley-course, figure-eight-slow, "
                             "figure-eight-fast)")
    parser.add_argument("--controllers", metavar="LIST", default=",".join(CONTROLLERS),
                        help="comma-separated controller names (default %(default)s)")
    parser.add_argument("--json", action="store_true",
                        help="print a JSON list of rows {task, controller, limits, rms_error, "
                             "max_error, step_us_mean, step_us_p99, ...}")
    parser.add_argument("--output", type=Path, metavar="FILE",
                        help="also write the rows, the machine and the date as JSON to FILE "
                             "(e.g. out/comparison/results.json), and the positions of the "
                             "mpc and nmpc runs next to it (FILE's stem + "
                             "-trajectories.npz)")
    parser.add_argument("--record", action="store_true",
                        help="write the recorded comparison the book shows, "
                             "comparison/results.json (and its trajectories)")


def main(arguments):
    """Run the ``compare`` command on parsed ``arguments``; return the exit status.

    Raises
    ------
    flatnr.cli.CommandLineError
        For an unknown or unavailable task or controller name (the one error line).
    """
    try:
        chosen = (None if arguments.tasks is None else
                 _names(arguments.tasks, list(tasks.tasks()), "tasks"))
        controllers = _names(arguments.controllers, list(baselines.BASELINES), "controllers")
        for name in controllers:
            try:
                baselines.get(name)
            except ParameterError as error:
                raise ParameterError("controllers", str(error).removeprefix(
                    f"{error.parameter}: ")) from None
        if arguments.record and arguments.output is not None:
            raise ParameterError("output", "not allowed with --record (which writes "
                                           "comparison/results.json); give one of them")
        if arguments.record and (chosen is not None or controllers != list(CONTROLLERS)):
            raise ParameterError("record", "writes the whole comparison the book shows; run it "
                                           "without --tasks and --controllers, or write a "
                                           "partial one with --output FILE")
        output = RECORDED if arguments.record else arguments.output
        if output is not None and (output.is_dir() or output.suffix != ".json"):
            raise ParameterError("output", f"{output} is not a .json file path; give one")
        if output is not None:
            outputs.check_directory("output", output.parent)
        runs = {}

        def keep(row, result):
            if output is not None and row["controller"] in STORED_CONTROLLERS:
                runs[trajectory_key(row["task"], row["controller"], row["limits"])] = result

        rows = study.compare(chosen, controllers, progress=progress_bar, keep=keep)
    except ParameterError as error:
        raise CommandLineError(parameter_message(error)) from None
    if output is not None:
        try:
            study.write(rows, runs, output)
        except OSError as error:
            reason = getattr(error, "reason", None) or error.strerror or error
            raise CommandLineError(f"argument {'--record' if arguments.record else '--output'}"
                                   f": cannot write {str(output)!r}: {reason}") from None
    if arguments.json:
        keys = ("task", "controller", "limits", "rms_error", "max_error", "step_us_mean",
                "step_us_p99")
        document = [{key: json_value(row[key]) for key in keys}
                    | {key: json_value(value) for key, value in row.items() if key not in keys}
                    for row in rows]
        print(json.dumps(document, indent=2, allow_nan=False))
    else:
        print(table(rows))
    if output is not None:
        print(f"wrote {output} and {trajectories_path(output)}", file=sys.stderr)
    sys.stdout.flush()
    return 0


