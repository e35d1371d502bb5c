"""The simulation figures of §V, defined once: scenarios, captions and drawing functions.

The paper runs four scenarios (unicycle and bicycle, each tracking the sine and the
spiral of §V) and draws eight figures from them. :data:`SCENARIOS` holds the four
runs with the paper's parameters, :data:`FIGURES` the eight figures with the
paper's labels and captions, each with the function that draws it from the runs.
The notebooks and the command line simulate each scenario once
(:func:`simulate_scenarios`) and draw every figure from those runs;
:func:`write_all` regenerates all of them as files.

The paper does not give the initial speed, steering angle and acceleration; the
defaults of the models are ours: v0 = 1 m/s, δ0 = 0, a0 = 0 (:data:`OUR_CHOICES`).
"""

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib.pyplot as plt

from .. import plotting
from ..errors import ParameterError
from ..output import write_files
from ..simulation.run import simulate
from ..system.references import get_reference
from .scenarios import get_model, setting

OUR_CHOICES = {"v0": 1.0, "delta0": 0.0, "a0": 0.0}
"""Initial values the paper does not give (the models' defaults): v0 [m/s], δ0 [rad], a0 [m/s²]."""

TRANSIENTS = {"unicycle": 1.0, "bicycle": 5.0}
"""Seconds of the transient panel of the time-series figures: the unicycle's flat loop
settles within a fraction of a second (poles -50 ± 50i /s), the bicycle's within a few
seconds (slowest poles -1.31 ± 1.31i /s)."""

TITLES = {"sine": "sine wave", "spiral": "spiral"}
"""Panel titles of the references, as the paper's captions name them."""


@dataclass(frozen=True)
class Scenario:
    """One simulation of §V: ``model`` tracking ``reference`` with the paper's settings.

    α and T are the model's paper values (:data:`flatnr.paper.scenarios.SETTINGS`); the start is
    the reference's paper start and θ0 = π/2; dt = 1 ms forward Euler, 100 s.
    """

    name: str
    model: str
    reference: str
    t_final: float = 100.0
    dt: float = 1e-3
    controller: str = "flat"

    @property
    def alpha(self):
        """The paper's speedup for the model (§V)."""
        return setting(self.model).alpha

    @property
    def T(self):  # noqa: N802 (the paper's symbol)
        """The paper's prediction horizon for the model (§V)."""
        return setting(self.model).T

    def initial(self):
        """The initial state, by keyword of :func:`flatnr.simulate` (px0, py0, theta0, …)."""
        model = get_model(self.model)
        start = get_reference(self.reference).start
        values = {"px0": start[0], "py0": start[1]}
        for symbol, value in setting(model).initial.items():
            values[symbol.name.replace("_", "") + "0"] = float(value)
        return values

    def simulate(self, *, method="euler", t_final=None, **options):
        """The run of this scenario (``options`` go to :func:`flatnr.simulate`)."""
        return simulate(self.model, self.reference, self.alpha, self.T, dt=self.dt,
                        t_final=self.t_final if t_final is None else t_final,
                        controller=self.controller, method=method, **options)


SCENARIOS = {s.name: s for s in (
    Scenario("unicycle-sine", "unicycle", "sine"),
    Scenario("unicycle-spiral", "unicycle", "spiral"),
    Scenario("bicycle-sine", "bicycle", "sine"),
    Scenario("bicycle-spiral", "bicycle", "spiral"),
)}
"""The four simulations of §V, by name "model-reference"."""


def _trajectories(vehicle, *runs):
    fig, axes = plotting.figure(1, len(runs), figsize=(5.2 * len(runs), 4.9))
    axes = [axes] if len(runs) == 1 else list(axes)
    for letter, ax, run in zip("abcdefgh", axes, runs, strict=False):
        plotting.plot_trajectory(ax, run, vehicle=vehicle,
                                 title=f"({letter}) {TITLES.get(run.reference.name, '')}")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels))
    return fig


def _unicycle_trajectory(sine, spiral):
    return _trajectories("unicycle", sine, spiral)


def _bicycle_trajectory(sine, spiral):
    return _trajectories("bicycle rear axle", sine, spiral)


def _title(run, what):
    return f"{run.model.name}, {TITLES.get(run.reference.name, run.reference.name)}: {what}"


def _inputs(run):
    return plotting.plot_inputs(run, transient=TRANSIENTS.get(run.model.name, 1.0),
                                title=_title(run, "control inputs"))


def _extra(run):
    return plotting.plot_velocity_heading(run, transient=TRANSIENTS.get(run.model.name, 1.0),
                                          title=_title(run, "velocity and heading"))


@dataclass(frozen=True)
class PaperFigure:
    """A figure of §V: the paper's label ``name``, its caption, the runs it needs, its drawing.

    ``draw(*runs)`` takes the :class:`flatnr.Simulation` of each of ``scenarios`` in
    order and returns a matplotlib Figure. ``label`` is the figure's name in the book.
    """

    name: str
    caption: str
    scenarios: tuple
    draw: object = field(repr=False)

    @property
    def label(self):
        """The book's figure name: ``fig-`` and the paper's label with hyphens."""
        return "fig-" + self.name.replace("_", "-")

    def make(self, runs):
        """The Figure drawn from ``runs``, a dict of runs by scenario name."""
        missing = [name for name in self.scenarios if name not in runs]
        if missing:
            raise ParameterError("runs", f"{self.name} needs the runs {missing}; simulate them "
                                         f"with simulate_scenarios")
        return self.draw(*(runs[name] for name in self.scenarios))


FIGURES = (
    PaperFigure(
        "unicycle_trajectory",
        "Kinematic unicycle simulated to follow two reference trajectories (sine wave on the "
        "left and spiral on the right). The reference trajectories are plotted in red, while "
        "the unicycle trajectory is in blue (overlapping with red). Arrows show the heading of "
        "the unicycle at 1 second time intervals.",
        ("unicycle-sine", "unicycle-spiral"), _unicycle_trajectory),
    PaperFigure(
        "unicycle_sine_wave_inputs",
        "Control inputs to the unicycle computed using the proposed controller to track a sine "
        "wave reference trajectory.",
        ("unicycle-sine",), _inputs),
    PaperFigure(
        "unicycle_spiral_inputs",
        "Control inputs to the unicycle computed using the proposed controller to track a "
        "spiral reference trajectory.",
        ("unicycle-spiral",), _inputs),
    PaperFigure(
        "bicycle_trajectory",
        "Dynamic bicycle simulated to follow two reference trajectories (sine wave on the left "
        "and spiral on the right). The reference trajectories are plotted in red, while the "
        "trajectory of the rear axle of the bicycle are in blue. Arrows show the heading of "
        "the bicycle at 1 second time intervals.",
        ("bicycle-sine", "bicycle-spiral"), _bicycle_trajectory),
    PaperFigure(
        "bicycle_sine_wave_inputs",
        "Control inputs to the bicycle computed using the proposed controller to track a sine "
        "wave reference trajectory.",
        ("bicycle-sine",), _inputs),
    PaperFigure(
        "bicycle_spiral_inputs",
        "Control inputs to the bicycle computed using the proposed controller to track a "
        "spiral reference trajectory.",
        ("bicycle-spiral",), _inputs),
    PaperFigure(
        "bicycle_sine_wave_extra",
        "Velocity and heading of bicycle while tracking the sine wave reference trajectory.",
        ("bicycle-sine",), _extra),
    PaperFigure(
        "bicycle_spiral_extra",
        "Velocity and heading of bicycle while tracking the spiral reference trajectory.",
        ("bicycle-spiral",), _extra),
)
"""The eight simulation figures of §V, in the paper's order, with its captions verbatim."""


def get_figure(name):
    """The :class:`PaperFigure` with the paper's label ``name`` (e.g. "bicycle_trajectory")."""
    for paper_figure in FIGURES:
        if paper_figure.name == name:
            return paper_figure
    raise ParameterError("figure", f"unknown figure {name!r}; use one of "
                                   f"{[f.name for f in FIGURES]}")


def figures_of(model):
    """The figures of one model ("unicycle" or "bicycle"), in the paper's order."""
    return [f for f in FIGURES if f.name.startswith(model + "_")]


def simulate_scenarios(names=None, *, method="euler", t_final=None, progress=None):
    """Each scenario simulated once: ``{name: Simulation}``.

    ``names``: scenario names (default all of :data:`SCENARIOS`); ``t_final``: a
    shorter horizon than the paper's 100 s (a fast mode); ``progress(done, total,
    message)`` is called after each run.
    """
    names = list(SCENARIOS) if names is None else list(names)
    unknown = [name for name in names if name not in SCENARIOS]
    if unknown:
        raise ParameterError("names", f"unknown scenarios {unknown}; use {list(SCENARIOS)}")
    runs = {}
    for done, name in enumerate(names, start=1):
        runs[name] = SCENARIOS[name].simulate(method=method, t_final=t_final)
        if progress is not None:
            progress(done, len(names), f"simulated {name}")
    return runs


def write_all(outdir, formats=("png", "pdf"), progress=None, *, t_final=None, method="euler",
              runs=None):
    """Regenerate every figure of §V into ``outdir`` as ``<paper label>.<format>``.

    Simulates the four scenarios once (unless ``runs`` gives them; ``t_final``
    shortens the horizon, for a quick look), then draws and saves each figure of
    :data:`FIGURES` in every format. ``progress(done, total, message)`` is called
    after each run and after each figure (total = runs to simulate + figures). The
    figures are written all or none (:func:`flatnr.output.write_files`), so a failure
    leaves no partial set. Returns the written paths, in
    order.
    """
    formats = tuple(formats)
    if not formats or any(not isinstance(f, str) or not f.isalnum() for f in formats):
        raise ParameterError("formats", f"give file extensions such as ('png', 'pdf'), "
                                        f"got {formats!r}")
    if t_final is not None and not (math.isfinite(float(t_final)) and float(t_final) > 0):
        raise ParameterError("t_final", f"must be a finite number > 0, got {t_final!r}")
    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise ParameterError("outdir", f"{outdir} is not a directory; give a folder")
    runs = dict(runs or {})
    needed = [name for name in SCENARIOS if name not in runs]
    total = len(needed) + len(FIGURES)

    def step(done_runs, _total, message):
        if progress is not None:
            progress(done_runs, total, message)

    runs.update(simulate_scenarios(needed, method=method, t_final=t_final, progress=step))
    outdir.mkdir(parents=True, exist_ok=True)
    paths = [outdir / f"{paper_figure.name}.{extension}" for paper_figure in FIGURES
             for extension in formats]
    blocked = [path for path in paths if path.is_dir()]
    if blocked:
        raise ParameterError("outdir", f"{blocked[0]} is a directory where a figure goes; "
                                       f"move it away")

    def drawn():
        for done, paper_figure in enumerate(FIGURES, start=len(needed) + 1):
            fig = paper_figure.make(runs)
            try:
                for extension in formats:
                    yield (outdir / f"{paper_figure.name}.{extension}",
                           functools.partial(fig.savefig, format=extension))
            finally:
                plt.close(fig)
            if progress is not None:
                progress(done, total, f"drew {paper_figure.name} ({', '.join(formats)})")

    return write_files(drawn())
