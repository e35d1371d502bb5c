"""The figure of a run (``simulate --plot``): the path of its flat output against the
reference's, drawn with a few thousand of its samples (:func:`drawn_samples`)."""

import dataclasses
from pathlib import Path

import numpy as np
import sympy as sp

from .errors import CommandLineError

DRAWN = 2000
"""Points per extent of the trajectory figure along each drawn path (a few per pixel)."""
NO_PLOT_FORMATS = {"pgf": "needs a LaTeX installation"}
"""matplotlib's file formats that ``--plot`` refuses, and why."""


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


def pyplot():
    """matplotlib.pyplot on the file-only "Agg" backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_format(name):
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


def check_plot(model):
    """CommandLineError unless the figure can draw ``model``'s flat output (planar)."""
    m = len(model.flat_output)
    if m != 2:
        raise CommandLineError(f"argument --plot: the figure draws a planar path; the "
                               f"{model.name}'s flat output has {m} component"
                               f"{'s' * (m != 1)}; leave out --plot (--csv has every sample)")


def plot_run(result, stream, format):
    """Draw the trajectory into ``stream``: a vehicle's with its heading
    (:func:`flatnr.plotting.plot_trajectory`), any other model's flat output path."""
    plt = pyplot()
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

