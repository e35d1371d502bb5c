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
from ..progress import ProgressBar, duration
from .errors import CommandLineError, parameter_message

HELP = "NR against the baseline controllers"
DESCRIPTION = study.DESCRIPTION
QUICK_TASKS = ("lane-change",)
"""The tasks of ``compare --quick``: the shortest (10 s)."""
QUICK_CONTROLLERS = ("nr", "pure-pursuit", "stanley", "lqr", "mpc")
"""The controllers of ``compare --quick``: all but the slowest, nmpc."""
STEP_US = {"nr": 10.0, "pure-pursuit": 410.0, "stanley": 600.0, "lqr": 2800.0,
           "mpc": 9800.0, "nmpc": 13400.0}
"""The mean compute per control step [µs] of each controller over the recorded comparison
(comparison/results.json, a 2-core Xeon), for the expected time of a comparison."""
LOOP_US = 100.0
"""The plant's fine steps and the loop per control step [µs], the same for every
controller (measured on the same machine)."""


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
    parser.add_argument("--controllers", metavar="LIST",
                        help=f"comma-separated controller names (default: "
                             f"{','.join(CONTROLLERS)})")
    parser.add_argument("--quick", action="store_true",
                        help=f"a quick look, in about 15 s on an idle machine: the tasks "
                             f"{', '.join(QUICK_TASKS)} and the controllers "
                             f"{', '.join(QUICK_CONTROLLERS)} (the full comparison takes "
                             f"about ten minutes)")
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


def expected_seconds(chosen, controllers):
    """The expected seconds of each run of :func:`flatnr.comparison.study.compare` on the tasks
    ``chosen`` (None: all) and ``controllers``, in its order: the control steps of the
    task times :data:`STEP_US` of the controller (an unknown one: the slowest) plus
    :data:`LOOP_US`."""
    names = list(tasks.tasks()) if chosen is None else chosen
    slowest = max(STEP_US.values())
    return [tasks.get_task(task).duration / study.CONTROL_PERIOD
            * (STEP_US.get(controller, slowest) + LOOP_US) * 1e-6
            for task in names for controller in controllers for _ in (False, True)]


def plan(chosen, controllers, expected):
    """What ``compare`` says before it starts: how many runs, of what, and how long."""
    count = len(tasks.tasks()) if chosen is None else len(chosen)
    quick = expected_seconds(list(QUICK_TASKS), list(QUICK_CONTROLLERS))
    return (f"compare: {len(expected)} runs ({count} task{'s' * (count != 1)} × "
            f"{len(controllers)} controller{'s' * (len(controllers) != 1)} × without and "
            f"with limits), expected about {duration(sum(expected))} on an idle 2-core "
            f"machine" + ("" if sum(expected) < 60 else
                          f"; --quick takes about {duration(sum(quick))}"))


def main(arguments):
    """Run the ``compare`` command on parsed ``arguments``; return the exit status.

    Raises
    ------
    flatnr.cli.CommandLineError
        For an unknown or unavailable task or controller name (the one error line).
    """
    try:
        if arguments.quick and (arguments.tasks is not None or arguments.controllers is not None
                                or arguments.record):
            raise ParameterError("quick", "is its own choice of tasks and controllers; give "
                                          "it without --tasks, --controllers and --record")
        chosen = (list(QUICK_TASKS) if arguments.quick else None if arguments.tasks is None
                  else _names(arguments.tasks, list(tasks.tasks()), "tasks"))
        controllers = (list(QUICK_CONTROLLERS) if arguments.quick else list(CONTROLLERS)
                       if arguments.controllers is None else
                       _names(arguments.controllers, list(baselines.BASELINES), "controllers"))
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

        expected = expected_seconds(chosen, controllers)
        if sys.stderr.isatty():
            print(plan(chosen, controllers, expected), file=sys.stderr)
        rows = study.compare(chosen, controllers, progress=ProgressBar(expected), keep=keep)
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


