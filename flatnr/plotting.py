"""The house style of the book's figures: one style, fixed colours, fixed labels.

In the spirit of Labbe's ``kf_book/book_plots.py``: call :func:`set_style` once (the
helpers call it for you), then draw with the helpers so that every figure of the
book uses the same colours and legend labels:

* the reference ``r(t)`` is always red (:data:`REFERENCE`), drawn first and wide;
* the system (plant, vehicle) output ``y(t)`` is always blue (:data:`SYSTEM`);
* the NR prediction ``ŷ(t+T)`` is always orange (:data:`PREDICTION`), dashed;
* a family of curves indexed by the speedup α uses :func:`alpha_colors`, any other
  ordered family (chain order k, horizon T) :func:`sequence_colors`.

Complex-plane figures (roots, root loci) use :func:`s_plane`, which draws the
imaginary axis and shades the closed right half-plane, and mark poles with ``×``
and zeros with ``○`` as in python-control.
"""

import math

import matplotlib as mpl
import matplotlib.pyplot as plt
import numpy as np

REFERENCE = "#d62728"
"""Colour of every reference signal r(t): red."""
SYSTEM = "#1f77b4"
"""Colour of every system / vehicle output y(t): blue."""
PREDICTION = "#ff7f0e"
"""Colour of the NR prediction ŷ(t+T): orange."""
GUIDE = "0.45"
"""Colour of guide lines: axes of the s-plane, thresholds, fitted rates."""
UNSTABLE = "#fbe3e3"
"""Fill of the closed right half-plane in s-plane figures."""

STYLE = {
    "figure.figsize": (7.0, 4.0),
    "figure.dpi": 100,
    "savefig.dpi": 150,
    "savefig.bbox": "tight",
    "font.size": 11,
    "axes.titlesize": 12,
    "axes.labelsize": 11,
    "legend.fontsize": 9.5,
    "legend.framealpha": 0.9,
    "axes.grid": True,
    "grid.alpha": 0.35,
    "grid.linestyle": ":",
    "axes.spines.top": False,
    "axes.spines.right": False,
    "lines.linewidth": 1.6,
    "lines.markersize": 7,
    "figure.constrained_layout.use": True,
}
"""The rcParams of the book (applied by :func:`set_style`)."""


def set_style():
    """Apply :data:`STYLE` to matplotlib's rcParams (idempotent)."""
    mpl.rcParams.update(STYLE)


def figure(nrows=1, ncols=1, **kwargs):
    """``plt.subplots`` in the house style; ``kwargs`` go to ``plt.subplots``."""
    set_style()
    return plt.subplots(nrows, ncols, **kwargs)


def sequence_colors(n):
    """``n`` colours for an ordered family of curves (dark to light viridis)."""
    return [mpl.colormaps["viridis"](x) for x in np.linspace(0.0, 0.85, n)]


def alpha_colors(n):
    """``n`` colours for a family of curves ordered by growing α (dark to light)."""
    return sequence_colors(n)


def plot_reference(ax, x, y, label="reference $r$", **kwargs):
    """The reference: red, wide, drawn beneath the system so both stay visible."""
    style = {"color": REFERENCE, "lw": 3.0, "alpha": 0.55, "zorder": 2, "label": label}
    return ax.plot(x, y, **(style | kwargs))


def plot_system(ax, x, y, label="output $y$", **kwargs):
    """The system (plant, vehicle) output: blue."""
    style = {"color": SYSTEM, "lw": 1.6, "zorder": 3, "label": label}
    return ax.plot(x, y, **(style | kwargs))


def plot_prediction(ax, x, y, label=r"prediction $\hat y$", **kwargs):
    """The NR prediction ŷ: orange, dashed."""
    style = {"color": PREDICTION, "lw": 1.4, "ls": "--", "zorder": 3, "label": label}
    return ax.plot(x, y, **(style | kwargs))


def s_plane(ax, xlabel=r"$\mathrm{Re}\, s$", ylabel=r"$\mathrm{Im}\, s$"):
    """Prepare ``ax`` as a complex plane: imaginary axis, shaded closed RHP, labels.

    Call it after the data are drawn, so that the shading spans the final limits.
    """
    xmin, xmax = ax.get_xlim()
    ymin, ymax = ax.get_ylim()
    xmax = max(xmax, 0.05 * (xmax - xmin))
    ax.axvspan(0.0, xmax, color=UNSTABLE, zorder=0, lw=0)
    ax.axvline(0.0, color=GUIDE, lw=0.9, zorder=1)
    ax.axhline(0.0, color=GUIDE, lw=0.6, zorder=1)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    return ax


def plot_roots(ax, roots, label=None, marker="x", **kwargs):
    """Roots as markers in the complex plane (× for poles by default)."""
    roots = np.asarray(roots, dtype=complex)
    style = {"marker": marker, "ls": "none", "ms": 8, "mew": 1.8, "zorder": 4, "label": label}
    return ax.plot(roots.real, roots.imag, **(style | kwargs))


def plot_root_locus(ax, loci, poles=None, zeros=None, color=SYSTEM, label=None, **kwargs):
    """Branches of a root locus: ``loci[i, j]`` is root ``j`` at gain ``i``.

    ``loci`` is ``PoleZeroData.loci`` of ``control.root_locus_map`` (or any array of
    the same layout); open-loop ``poles`` are marked ×, ``zeros`` ○.
    """
    loci = np.asarray(loci, dtype=complex)
    lines = []
    for j in range(loci.shape[1]):
        lines += ax.plot(loci[:, j].real, loci[:, j].imag, color=color, zorder=3,
                         label=label if j == 0 else None, **kwargs)
    if poles is not None:
        plot_roots(ax, poles, marker="x", color="k", label="open-loop poles")
    if zeros is not None and len(zeros):
        plot_roots(ax, zeros, marker="o", color="k", mfc="none", label="open-loop zeros")
    return lines


def plot_rate(ax, x, y, label, **kwargs):
    """A fitted or reference rate (power law) as a thin grey guide line."""
    style = {"color": GUIDE, "lw": 1.2, "ls": "--", "zorder": 2, "label": label}
    return ax.plot(x, y, **(style | kwargs))


# --- vehicle figures (§V) --------------------------------------------------------------

HEADING = "#08306b"
"""Colour of the heading arrows of a vehicle: dark blue (the vehicle's own colour, darker)."""
START = "k"
"""Colour of the marker of a vehicle's initial position."""

LABELS = {
    "px": r"$p_x$ [m]",
    "py": r"$p_y$ [m]",
    "theta": r"heading $\theta$ [rad]",
    "v": r"velocity $v$ [m/s]",
    "omega": r"turn rate $\omega$ [rad/s]",
    "delta": r"steering $\delta$ [rad]",
    "a": r"acceleration $a$ [m/s$^2$]",
    "omega_delta": r"steering rate $\omega_\delta$ [rad/s]",
}
"""Axis label of every state and input of the vehicle models, with its unit."""

METHOD_STYLE = {
    "euler": {"color": SYSTEM, "ls": "-", "lw": 1.6, "label": "forward Euler (paper)"},
    "accurate": {"color": "k", "ls": "--", "lw": 1.2, "label": "accurate (DOP853)"},
}
"""Line style of a run by integration method (``Simulation.method``)."""

TRANSIENT = 1.0
"""Seconds shown on their own in the time-series figures (default)."""
SYMLOG_RATIO = 20.0
"""The transient panel of a series is symmetric-log when its peak exceeds the range after
the transient by this factor (linear otherwise)."""


def whole_seconds(t, every=1.0):
    """Indices of the samples of ``t`` at the whole multiples of ``every`` (0, 1 s, 2 s, …).

    A time counts when it lies within half a sample step of the multiple.
    """
    t = np.asarray(t, dtype=float)
    step = np.min(np.diff(t)) if len(t) > 1 else every
    marks = np.arange(0.0, t[-1] + step / 2, every)
    index = np.clip(np.searchsorted(t, marks), 0, len(t) - 1)
    previous = np.clip(index - 1, 0, len(t) - 1)
    index = np.where(np.abs(t[previous] - marks) < np.abs(t[index] - marks), previous, index)
    return index[np.abs(t[index] - marks) <= step / 2]


def plot_heading(ax, x, y, theta, length, **kwargs):
    """Arrows of the heading θ at the points (x, y), all of ``length`` data units."""
    style = {"color": HEADING, "angles": "xy", "scale_units": "xy", "scale": 1.0,
             "width": 0.0035, "headwidth": 4.0, "headlength": 4.5, "zorder": 4,
             "label": r"heading $\theta$ every 1 s"}
    return ax.quiver(x, y, length * np.cos(theta), length * np.sin(theta), **(style | kwargs))


def plot_trajectory(ax, simulation, *, every=1.0, vehicle="vehicle", title=None):
    """The path of a vehicle run: reference red, vehicle blue, heading arrows every second.

    ``simulation`` is a :class:`flatnr.Simulation` of a model whose state has ``px``,
    ``py`` and ``theta``. The arrows are drawn at the samples :func:`whole_seconds`
    picks, from the simulated θ. Returns the artists: ``{"reference", "vehicle",
    "heading", "start"}``.
    """
    x, y = simulation.state("px"), simulation.state("py")
    theta = simulation.state("theta")
    r = simulation.r
    (reference,) = plot_reference(ax, r[:, 0], r[:, 1], label="reference $r(t)$")
    (path,) = plot_system(ax, x, y, label=f"{vehicle} $(p_x, p_y)$")
    span = max(np.ptp(np.r_[x, r[:, 0]]), np.ptp(np.r_[y, r[:, 1]]), 1e-9)
    marks = whole_seconds(simulation.t, every)
    heading = plot_heading(ax, x[marks], y[marks], theta[marks], 0.03 * span,
                           label=rf"heading $\theta$ every {every:g} s")
    (start,) = ax.plot(x[0], y[0], "o", color=START, ms=6, zorder=5, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(r"$p_x$ [m]")
    ax.set_ylabel(r"$p_y$ [m]")
    if title:
        ax.set_title(title)
    return {"reference": reference, "vehicle": path, "heading": heading, "start": start}


def plot_time_series(simulation, names, *, transient=TRANSIENT, title=None):
    """States or inputs of a run over time, one row per name, in two columns.

    Left: the first ``transient`` seconds, on a symmetric log scale (linear up to the
    decade of the range after the transient) when the initial values of §V are more
    than :data:`SYMLOG_RATIO` times larger than that range, so they stay readable.
    Right: the whole run on a linear scale fitted to ``t >= transient`` (the
    transient peaks are clipped there). ``names`` are inputs or components of
    z (:data:`LABELS`). Returns the figure.
    """
    fig, axes = figure(len(names), 2, figsize=(9.0, 2.3 * len(names) + 0.6), sharex="col",
                       squeeze=False, gridspec_kw={"width_ratios": [1.0, 2.6]})
    t = simulation.t
    early = t <= transient
    late = t >= min(transient, t[-1])
    scales = []
    for row, name in zip(axes, names, strict=True):
        values = (simulation.input(name) if name in simulation.input_names
                  else simulation.state(name))
        low, high = float(values[late].min()), float(values[late].max())
        margin = 0.08 * (high - low) if high > low else max(abs(high), 1.0) * 0.1
        left, right = row
        plot_system(left, t[early], values[early], label=None)
        steady = max(abs(low), abs(high), 1e-3)
        if np.abs(values[early]).max() > SYMLOG_RATIO * steady:
            left.set_yscale("symlog", linthresh=10.0 ** math.ceil(math.log10(steady)))
            scales.append("symlog")
        left.set_ylabel(LABELS.get(name, name))
        plot_system(right, t, values, label=None)
        right.set_ylim(low - margin, high + margin)
        right.set_xlim(0.0, t[-1])
    scale = " (symlog)" if len(scales) == len(names) else " (symlog where large)" if scales else ""
    axes[0, 0].set_title(f"first {transient:g} s{scale}", fontsize=10)
    axes[0, 1].set_title(f"whole run (range of $t \\geq {transient:g}$ s)", fontsize=10)
    for ax in axes[-1]:
        ax.set_xlabel("time $t$ [s]")
    if title:
        fig.suptitle(title)
    return fig


def plot_inputs(simulation, *, transient=TRANSIENT, title=None):
    """The model inputs of a run over time (unicycle v, ω; bicycle a, ω_δ)."""
    return plot_time_series(simulation, list(simulation.input_names), transient=transient,
                            title=title)


def plot_velocity_heading(simulation, *, transient=TRANSIENT, title=None):
    """Speed v and heading θ of a run over time (the bicycle's extra figures of §V)."""
    return plot_time_series(simulation, ["v", "theta"], transient=transient, title=title)


def plot_tracking_error(ax, simulation, label=None, **kwargs):
    """The tracking error ‖r(t) - p(t)‖ on log-log axes (t > 0), styled by method."""
    style = dict(METHOD_STYLE.get(simulation.method, {"color": SYSTEM}))
    if label is not None:
        style["label"] = label
    (line,) = ax.loglog(simulation.t[1:], simulation.error[1:], **(style | kwargs))
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel(r"tracking error $|r(t) - p(t)|$ [m]")
    return line
