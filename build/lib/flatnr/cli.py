"""The command line, ``python -m flatnr simulate|figures|bench`` (issue 3).

``simulate`` runs one closed loop of §V (the paper's α, T, Euler step, horizon and
starts by default) and prints a summary, optionally writes the samples as CSV and
the trajectory as a figure; ``figures`` regenerates every paper figure; ``bench``
is :func:`flatnr.bench.main`. A bad argument exits with status 2 and one line on
stderr.
"""

import argparse
import inspect
import json
import sys
import time
from pathlib import Path

import numpy as np

from .flat import CONTROLLERS
from .references import REFERENCES
from .simulate import METHODS, MODELS, TrajectoryError, initial_keyword, simulate

AFTER = 20.0
"""Start of the window of the maximum error (s): §V's transients are over by then."""
REFERENCE_COLUMNS = ("rx", "ry")
"""CSV names of the components of the (planar) reference r(t)."""
INITIAL = tuple(dict.fromkeys(initial_keyword(c) for model in MODELS.values() for c in model.z))
"""The initial-value keywords of :func:`flatnr.simulate` over all models (px0 … a0)."""
USER_ERRORS = (ValueError, TrajectoryError, OSError, MemoryError)
"""Errors reported as ``flatnr: error: <message>`` with status 2 (ParameterError is a
ValueError)."""
_DEFAULTS = inspect.signature(simulate).parameters


def _paper(attribute):
    return ", ".join(f"{name} {getattr(model, attribute):g}" for name, model in MODELS.items())


def _parser():
    parser = argparse.ArgumentParser(
        prog="flatnr", description="Newton-Raphson tracking control of differentially flat "
                                   "vehicles: the simulations and figures of the paper.")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = commands.add_parser("simulate", help="run one closed loop of §V",
                              description="Run one closed loop of §V and summarise it.")
    run.set_defaults(run=_simulate)
    run.add_argument("model", choices=MODELS, help="the vehicle")
    run.add_argument("reference", choices=REFERENCES, help="the reference r(t)")
    run.add_argument("--alpha", type=float,
                     help=f"speedup (default: the paper's, {_paper('paper_alpha')})")
    run.add_argument("--T", type=float,
                     help=f"prediction horizon in s (default: the paper's, {_paper('paper_T')})")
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
        run.add_argument(f"--{key}", type=float,
                         help="initial value (default: the reference's start, the model's)")
    run.add_argument("--json", action="store_true", help="print the summary as JSON")
    run.add_argument("--csv", type=Path, metavar="FILE", help="write one row per step")
    run.add_argument("--plot", type=Path, metavar="FILE", help="save the trajectory figure")

    figures = commands.add_parser("figures", help="regenerate every paper figure",
                                  description="Regenerate every paper figure as PNG and PDF.")
    figures.set_defaults(run=_figures)
    figures.add_argument("outdir", type=Path, help="output directory")
    figures.add_argument("--t-final", type=float,
                         help="shorter horizon in s for a quick look (default: the paper's)")

    commands.add_parser("bench", add_help=False, help="benchmarks (flatnr bench --help)")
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
        f"{document['model']} tracking the {document['reference']}: alpha = {p['alpha']:g}, "
        f"T = {p['T']:g}, dt = {p['dt']:g}, t_final = {p['t_final']:g} s, "
        f"{p['controller']} controller, {p['method']}",
        "start: " + ", ".join(f"{name} = {value:g}" for name, value in p["initial_state"].items()),
        f"final error {document['final_error']:.3g} m, max error after {AFTER:g} s "
        + (f"n/a (t_final < {AFTER:g} s)" if late is None else f"{late:.3g} m"),
        f"wall time {document['wall_time_s']:.3g} s",
    ])


def columns(result):
    """The CSV columns of a simulation, ``{name: samples}``: t, the states, the inputs
    that are not states (an input of z, e.g. the unicycle's v, appears once), r, error."""
    table = {"t": result.t} | dict(zip(result.z_names, result.z.T, strict=True))
    table |= {name: values for name, values in zip(result.input_names, result.inputs.T,
                                                   strict=True) if name not in table}
    return table | dict(zip(REFERENCE_COLUMNS, result.r.T, strict=True)) | {"error": result.error}


def _pyplot():
    """matplotlib.pyplot on the file-only "Agg" backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _plot(result, path):
    """Save the trajectory (:func:`flatnr.plotting.plot_trajectory`)."""
    plt = _pyplot()
    from . import plotting

    fig, ax = plotting.figure(figsize=(6.0, 5.5))
    plotting.plot_trajectory(ax, result, vehicle=result.model.name,
                             title=f"{result.model.name}, {result.reference.name}: "
                                   f"α = {result.alpha:g}, T = {result.T:g} s")
    ax.legend(loc="best", fontsize=8.5)
    fig.savefig(path)
    plt.close(fig)


def _simulate(arguments):
    model = MODELS[arguments.model]
    initial = {key: getattr(arguments, key) for key in INITIAL
               if getattr(arguments, key) is not None}
    start = time.perf_counter()
    result = simulate(model, arguments.reference,
                      model.paper_alpha if arguments.alpha is None else arguments.alpha,
                      model.paper_T if arguments.T is None else arguments.T,
                      dt=arguments.dt, t_final=arguments.t_final,
                      controller=arguments.controller, method=arguments.method, **initial)
    document = summary(result, arguments.t_final, time.perf_counter() - start)
    if arguments.csv:
        table = columns(result)
        np.savetxt(arguments.csv, np.column_stack(list(table.values())), fmt="%.17g",
                   delimiter=",", header=",".join(table), comments="")
    if arguments.plot:
        _plot(result, arguments.plot)
    print(json.dumps(document, indent=2) if arguments.json else _text(document))
    return 0


def progress_bar(done, total, name, width=30):
    """Draw ``[####....] done/total name`` over the previous one on stderr."""
    filled = round(width * done / total)
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {name:<60}"
                     + ("\n" if done == total else ""))
    sys.stderr.flush()


def _figures(arguments):
    _pyplot()
    from . import figures

    written = figures.write_all(arguments.outdir, formats=("png", "pdf"), progress=progress_bar,
                                t_final=arguments.t_final)
    print(f"wrote {len(written)} files to {arguments.outdir}")
    return 0


def main(argv=None):
    """Run the command line on ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    parser = _parser()
    try:
        arguments, extra = parser.parse_known_args(argv)
        if arguments.command == "bench":
            from . import bench

            return bench.main(extra)
        if extra:
            parser.error(f"unrecognized arguments: {' '.join(extra)}")
        return arguments.run(arguments)
    except SystemExit as exit:
        return exit.code
    except USER_ERRORS as error:
        print(f"flatnr: error: {error}", file=sys.stderr)
        return 2
