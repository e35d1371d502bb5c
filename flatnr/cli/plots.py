"""The figure of a run (``simulate --plot``): its flat output against the reference (a
path when planar, else against time) beside the tracking error over time, drawn with a few
thousand of its samples (:func:`drawn_samples`)."""

import dataclasses
from pathlib import Path

import numpy as np
import sympy as sp

from .errors import CommandLineError

DRAWN = 2000
"""Points per extent of the trajectory figure along each drawn path (a few per pixel)."""
NO_PLOT_FORMATS = {"pgf": "needs a LaTeX installation"}
"""matplotlib's file formats that ``--plot`` refuses, and why."""


def _curves(result):
    """The curves the figure draws, each ``(points (N, 2), extent)``: the flat output's
    and the reference's path when planar, else each component and its reference against
    time; and the tracking error against time on a log scale."""
    with np.errstate(all="ignore"):
        y, r, t = flat_output_path(result), result.r, result.t
        curves = []
        if y.shape[1] == 2:
            span = float(np.ptp(np.concatenate([y, r]), axis=0).max())
            curves += [(y, span), (r, span)]
        else:
            duration = max(float(np.ptp(t)), np.finfo(float).tiny)
            for i in range(y.shape[1]):
                height = float(np.ptp(np.concatenate([y[:, i], r[:, i]])))
                scale = max(height, np.finfo(float).tiny) / duration
                curves += [(np.column_stack([t * scale, path]), height) for path in
                           (y[:, i], r[:, i])]
        logarithm = np.log10(np.maximum(result.error, np.finfo(float).tiny))
        height = float(np.ptp(logarithm))
        scale = max(height, np.finfo(float).tiny) / max(float(np.ptp(t)), np.finfo(float).tiny)
        curves.append((np.column_stack([t * scale, logarithm]), height))
    return curves


def drawn_samples(result):
    """The indices of the samples of ``result`` that its figure draws.

    The first and the last sample, every whole second (the heading arrows), and along
    each drawn curve (the vehicle's and the reference's path, or each component against
    time; the tracking error against time) one sample per 1/:data:`DRAWN` of the curve's
    extent (at most 4·DRAWN per curve): the rest lie within that distance of the drawn
    polyline, below a pixel.
    """
    from ..plotting import whole_seconds

    keep = np.zeros(len(result.t), dtype=bool)
    keep[[0, -1]] = True
    keep[whole_seconds(result.t)] = True
    with np.errstate(all="ignore"):
        for path, span in _curves(result):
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


def _draw_barriers(ax, barriers):
    """The boundaries h(y) = 0 of the planar barriers of a run: a disc's circle, a
    half-plane's line (dashed, grey)."""
    from matplotlib.patches import Circle

    from .. import plotting
    from ..conditions.barriers import Disc, HalfPlane

    style = {"color": plotting.GUIDE, "ls": "--", "lw": 1.0}
    labelled = {"label": "barrier $h(y) = 0$"}
    for barrier in barriers:
        if isinstance(barrier, Disc):
            ax.add_patch(Circle(barrier.centre, barrier.radius, fill=False, **style, **labelled))
        elif isinstance(barrier, HalfPlane):
            normal = np.asarray(barrier.normal)
            point = -barrier.offset * normal / normal.dot(normal)
            ax.axline(point, point + [-normal[1], normal[0]], **style, **labelled)
        else:
            continue
        labelled = {}


def _flat_output_panel(ax, result, drawn, title):
    """The flat output against the reference: a vehicle's path with its heading
    (:func:`flatnr.plotting.plot_trajectory`), a planar output's path, else each component
    y_i(t) against r_i(t)."""
    from .. import plotting

    output = result.model.flat_output
    unit = result.model.output_units or ("",) * len(output)
    if len(output) == 2:
        _draw_barriers(ax, result.barriers)
    if {"px", "py", "theta"} <= set(result.z_names) and len(output) == 2:
        plotting.plot_trajectory(ax, drawn, vehicle=result.model.name, title=title)
        return
    path = flat_output_path(drawn)
    if len(output) == 2:
        names = ", ".join(f"${sp.latex(c)}$" for c in output)
        plotting.plot_reference(ax, drawn.r[:, 0], drawn.r[:, 1], label="reference $r(t)$")
        plotting.plot_system(ax, path[:, 0], path[:, 1], label=f"{result.model.name} ({names})")
        ax.plot(path[0, 0], path[0, 1], "o", color=plotting.START, ms=6, zorder=5,
                label="start")
        ax.set_aspect("equal", adjustable="datalim")
        for axis, component, declared in ((ax.xaxis, output[0], unit[0]),
                                          (ax.yaxis, output[1], unit[1])):
            axis.set_label_text(f"${sp.latex(component)}$" + (f" [{declared}]" * bool(declared)))
    else:
        colors = plotting.sequence_colors(len(output))
        for i, (component, color) in enumerate(zip(output, colors, strict=True)):
            ax.plot(drawn.t, path[:, i], color=color, label=f"${sp.latex(component)}$")
            ax.plot(drawn.t, drawn.r[:, i], color=color, ls="--", lw=1.0,
                    label=f"$r_{{{i + 1}}}(t)$")
        ax.set_xlabel("time $t$ [s]")
        units = set(unit) - {""}
        ax.set_ylabel("flat output $y(t)$, reference $r(t)$"
                      + (f" [{units.pop()}]" if len(units) == 1 else ""))
    ax.set_title(title)


def plot_run(result, stream, format):
    """Draw ``result`` into ``stream`` in ``format``: beside each other, the flat output
    against the reference (``_flat_output_panel``) and the tracking error over time
    (log scale where it is positive)."""
    plt = pyplot()
    from .. import plotting

    fig, (left, right) = plotting.figure(1, 2, figsize=(11.0, 4.8), layout="constrained")
    title = (f"{result.model.name}, {result.reference.name}: α = {result.alpha:g}, "
             f"T = {result.T:g} s")
    drawn = _drawn(result)
    try:
        _flat_output_panel(left, result, drawn, title)
        left.legend(loc="best", fontsize=8.5)
        right.plot(drawn.t, drawn.error, color=plotting.SYSTEM)
        if (drawn.error > 0).any():
            right.set_yscale("log")
        unit = result.model.error_unit
        right.set_xlabel("time $t$ [s]")
        right.set_ylabel(r"tracking error $\|r(t) - y(t)\|$" + (f" [{unit}]" if unit else ""))
        right.set_title("tracking error")
        fig.savefig(stream, format=format)
    finally:
        plt.close(fig)
