"""The benchmark, ``python -m flatnr bench``: what users call, timed against references.

One process, medians over a few repeats, on §V's sine (100 000 forward-Euler steps
of dt = 1e-3 s, the "flat" controller, the paper's α and T). Each row is a ratio of
two implementations measured side by side in the same process:

* the public call :func:`flatnr.simulate` with its default arguments, against a
  hand-written numba loop of the same steps (the practical limit; at most 1.5×);
* python-control: the same closed loop as a discrete-time ``control.nlsys`` whose
  update is the Euler step z + dt F(z, u), with u = r(t_n + T) as the input signal,
  run by ``input_output_response`` (the same scheme, step for step);
* the plain-Python loop (:func:`flatnr.simulation.kernels.python_euler`, the reference the
  compiled core is pinned against).

And, each in fresh processes: code generation and compilation with an empty cache
(cold) and from the cache (warm), where a warm process's first
:func:`flatnr.simulate` must finish within 0.5 s of ``import flatnr``; the command
line end to end (``simulate bicycle sine --csv F --plot G``, at most 3 s); a batch of
1000 runs; µs per compiled step; and the real-conditions target: 10 000 runs of 20 s of
the bicycle on the spiral with measurement noise and the BMW 320i's limits
(:mod:`flatnr.models.commonroad`) by :func:`flatnr.simulate_batch`, with one and with two
workers (the threads of its compiled batch kernel), at most 60 s with two and a
near-linear speed-up (at least 1.7× from one to two). ``python -m flatnr bench`` writes the table as
JSON under ``out/`` (the recorded table in ``bench/results.json`` changes only with
``--record``).
"""

import datetime
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import control
import numba
import numpy as np
from numba import njit

from ..errors import ParameterError
from ..output import write_files
from ..simulation import kernels
from ..simulation.batch import simulate_batch
from ..simulation.run import SINGULAR_TOLERANCE, _initial_state
from ..simulation.run import simulate as simulate_one
from ..system.references import get_reference
from . import scenarios as paper

TARGETS = {"python_control": 250.0, "python": 15.0, "handwritten": 1.5, "batch_seconds": 10.0,
           "first_simulate_seconds": 0.5, "cli_seconds": 3.0, "real_seconds": 60.0,
           "real_speedup": 1.7}
"""Speedups of the public call over python-control and the plain loop (at least), its
slowdown over the hand-written loop (at most), the batch of 1000 runs, a warm process's
first simulate after import, the command line end to end and the real-conditions batch with
two workers (seconds, at most), and that batch's speed-up from one to two workers (at
least)."""
SCENARIOS = (("unicycle", "sine"), ("bicycle", "sine"))
STEPS = 100_000
DT = 1e-3
REAL_RUNS = 10_000
"""Runs of the real-conditions target."""
REAL_SECONDS = 20.0
"""The length of each of its runs [s] (20 000 steps of dt = 1e-3 s)."""
REAL_NOISE = {"px": 0.01, "py": 0.01}
"""Its measurement noise: σ [m] on the measured rear-axle position."""
REAL_WORKERS = (1, 2)
"""Its worker counts: the threads of the compiled batch kernel."""
RECORDED = Path(__file__).resolve().parents[2] / "bench" / "results.json"
"""The recorded benchmark the book shows (written only with ``--record``)."""
OUTPUT = Path("out") / "bench" / "results.json"
"""Where a run writes its table by default."""
PUBLIC_FIGURES = (
    "No per-step cost of an NR or NMPC controller could be cited precisely here: "
    "Morales-Cuadrado, Baird, Wardi and Coogan, arXiv:2508.14185 (2025), compare NR flow "
    "and NMPC computation times on a blimp and a quadrotor, but their figures were not "
    "readable in the sources available to this benchmark, so none is quoted.")


# --- hand-written loops (the practical limit; same arithmetic as the generated core) ------

@njit(cache=True, error_model="numpy")
def _unicycle_loop(z, alpha, T, dt, samples, crossings):
    """Unicycle, "flat" (= direct) NR on §V's sine, written out: ω, v̇ from e = r(t+T) - ŷ."""
    p_x, p_y, theta, v = z[0], z[1], z[2], z[3]
    gain = alpha / T
    previous, found = v, 0
    for n in range(samples.shape[0] - 1):
        t = n * dt + T
        c, s = math.cos(theta), math.sin(theta)
        e_x = t / 5 - p_x - T * v * c
        e_y = 10 * math.sin(2 * math.pi * t / 50) - p_y - T * v * s
        p_x, p_y, theta, v = (p_x + dt * v * c, p_y + dt * v * s,
                              theta + dt * gain * (c * e_y - s * e_x) / v,
                              v + dt * gain * (c * e_x + s * e_y))
        if not (math.isfinite(p_x) and math.isfinite(p_y) and math.isfinite(theta)
                and math.isfinite(v)) or not abs(v) >= 1e-9:
            return n + 1
        if v * previous < 0:
            crossings[found] = n + 1
            found += 1
        previous = v
        samples[n + 1, 0], samples[n + 1, 1], samples[n + 1, 2], samples[n + 1, 3] = (
            p_x, p_y, theta, v)
    return 0


@njit(cache=True, error_model="numpy")
def _bicycle_loop(z, alpha, T, dt, wheelbase, samples, crossings):
    """Bicycle, "flat" NR on §V's sine, written out (eq. dynbicycleNRflat, corrected)."""
    p_x, p_y, theta, v, delta, a = z[0], z[1], z[2], z[3], z[4], z[5]
    gain = 2 * alpha / (T * T)
    previous, found = v * math.cos(delta), 0
    for n in range(samples.shape[0] - 1):
        t = n * dt + T
        c, s = math.cos(theta), math.sin(theta)
        tangent, cosine = math.tan(delta), math.cos(delta)
        turn = v * v / wheelbase * tangent
        e_x = t / 5 - p_x - T * v * c - T * T / 2 * (a * c - turn * s)
        e_y = 10 * math.sin(2 * math.pi * t / 50) - p_y - T * v * s - T * T / 2 * (a * s + turn * c)
        delta_dot = (-3 * a * math.sin(delta) * cosine / v
                     + gain * wheelbase * cosine * cosine / (v * v) * (c * e_y - s * e_x))
        a_dot = v * v * v / (wheelbase * wheelbase) * tangent * tangent + gain * (c * e_x + s * e_y)
        p_x, p_y, theta, v, delta, a = (p_x + dt * v * c, p_y + dt * v * s,
                                        theta + dt * v / wheelbase * tangent, v + dt * a,
                                        delta + dt * delta_dot, a + dt * a_dot)
        product = v * math.cos(delta)
        if not (math.isfinite(p_x) and math.isfinite(p_y) and math.isfinite(theta)
                and math.isfinite(v) and math.isfinite(delta) and math.isfinite(a)) \
                or not abs(product) >= 1e-9:
            return n + 1
        if product * previous < 0:
            crossings[found] = n + 1
            found += 1
        previous = product
        samples[n + 1, 0], samples[n + 1, 1], samples[n + 1, 2] = p_x, p_y, theta
        samples[n + 1, 3], samples[n + 1, 4], samples[n + 1, 5] = v, delta, a
    return 0


def _handwritten(model_name, z0, alpha, T, steps=STEPS):
    samples, crossings = np.empty((steps + 1, len(z0))), np.empty(steps, dtype=np.int64)
    samples[0] = z0
    if model_name == "unicycle":
        status = _unicycle_loop(z0, alpha, T, DT, samples, crossings)
    else:
        status = _bicycle_loop(z0, alpha, T, DT, 2.0, samples, crossings)
    assert status == 0
    return samples


# --- helpers ------------------------------------------------------------------------------

def _median(function, repeats):
    """Median wall time of ``function()`` over ``repeats`` calls, and its last result."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def _cpu_model():
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine():
    """Platform, CPU model, cores, versions, date and load (the machine may be shared)."""
    return {"platform": platform.platform(), "cpu": _cpu_model(), "cores": os.cpu_count(),
            "python": platform.python_version(), "numpy": np.__version__,
            "numba": numba.__version__, "control": control.__version__,
            "threads": numba.get_num_threads(), "load_average": list(os.getloadavg()),
            "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")}


def control_system(model, controller, alpha, T):
    """The closed loop as a discrete-time ``control.nlsys``: z + dt F(z, r(t+T)), input r(t+T)."""
    field = model.numeric.closed_loop(controller)

    def update(t, z, u, params):
        return z + DT * np.array(field(*z, *u, alpha, T))

    return control.nlsys(update, None, inputs=model.chain.m, states=len(model.chain.z), dt=DT,
                         name=f"{model.name} NR")


# --- the measurements ---------------------------------------------------------------------

def scenario(model_name, reference_name, repeats, steps=STEPS):
    """The public call and three references on one §V scenario: seconds and ratios.

    With ``steps`` other than 100 000 the public call gets ``t_final = steps dt``.
    """
    model, reference = paper.get_model(model_name), get_reference(reference_name)
    setting = paper.setting(model)
    alpha, T = setting.alpha, setting.T
    z0 = _initial_state(model, reference, {})
    t = np.arange(steps + 1) * DT
    options = {} if steps == STEPS else {"t_final": steps * DT}

    def public():
        return simulate_one(model_name, reference_name, alpha, T, **options)

    r_ahead = kernels.reference_grid(reference, t + T)
    z_public = public().z
    _handwritten(model_name, np.array(z0), alpha, T, steps)
    system = control_system(model, "flat", alpha, T)
    seconds = {}
    seconds["public"], _ = _median(public, 4 * repeats)
    seconds["handwritten"], z_hand = _median(
        lambda: _handwritten(model_name, np.array(z0), alpha, T, steps), 4 * repeats)
    seconds["python"], python = _median(
        lambda: kernels.python_euler(model, "flat", reference, z0, alpha, T, DT, steps),
        max(1, repeats // 2))
    seconds["python_control"], response = _median(
        lambda: control.input_output_response(system, t, r_ahead.T, X0=z0),
        max(1, (repeats + 1) // 2))
    np.testing.assert_allclose(z_public, python[2], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(response.states.T, python[2], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(z_hand, python[2], rtol=1e-6, atol=1e-6)
    ratios = {"python_control": seconds["python_control"] / seconds["public"],
              "python": seconds["python"] / seconds["public"],
              "handwritten": seconds["public"] / seconds["handwritten"]}
    return {"model": model_name, "reference": reference_name, "controller": "flat",
            "steps": steps, "dt": DT, "alpha": alpha, "T": T, "seconds": seconds,
            "ratios": ratios,
            "met": {"python_control": ratios["python_control"] >= TARGETS["python_control"],
                    "python": ratios["python"] >= TARGETS["python"],
                    "handwritten": ratios["handwritten"] <= TARGETS["handwritten"]},
            "public_call": f"flatnr.simulate({model_name!r}, {reference_name!r}, {alpha:g}, "
                           f"{T:g}) (defaults: dt = 1e-3 s, t_final = 100 s)",
            "python_control_scheme": "discrete-time nlsys, update z + dt F(z, r(t+T)) "
                                     "(forward Euler on the same grid)"}


_START_SCRIPT = """
import json, sys, time
start = time.perf_counter()
import flatnr
result = {"import": time.perf_counter() - start}
for name in sys.argv[1:]:
    setting = flatnr.paper.setting(name)
    start = time.perf_counter()
    flatnr.simulate(name, "sine", setting.alpha, setting.T)
    result[name] = time.perf_counter() - start
print(json.dumps(result))
"""


def _environment(directory):
    environment = dict(os.environ, FLATNR_CACHE=directory)
    root = str(Path(__file__).resolve().parents[2])
    environment["PYTHONPATH"] = os.pathsep.join(filter(None, [root,
                                                             environment.get("PYTHONPATH")]))
    return environment


def start_costs(models, repeats):
    """A new process's import and first :func:`flatnr.simulate` per model: once with an empty
    cache (cold: derivation, code generation, compilation), then warm (median)."""
    with tempfile.TemporaryDirectory() as directory:
        environment = _environment(directory)

        def once():
            output = subprocess.run([sys.executable, "-c", _START_SCRIPT, *models], check=True,
                                    capture_output=True, text=True, env=environment).stdout
            return json.loads(output.strip().splitlines()[-1])

        cold = once()
        warm = [once() for _ in range(repeats)]
    median = {key: statistics.median(run[key] for run in warm) for key in warm[0]}
    return {"cold": cold, "warm": median,
            "met": all(median[name] <= TARGETS["first_simulate_seconds"] for name in models)}


def cli_cost(repeats):
    """``python -m flatnr simulate bicycle sine --csv F --plot G`` end to end, warm cache."""
    with tempfile.TemporaryDirectory() as directory:
        command = [sys.executable, "-m", "flatnr", "simulate", "bicycle", "sine",
                   "--csv", str(Path(directory) / "run.csv"),
                   "--plot", str(Path(directory) / "run.png")]
        environment = _environment(os.environ.get("FLATNR_CACHE") or
                                   str(Path(directory) / "cache"))

        def run():
            subprocess.run(command, check=True, capture_output=True, env=environment)

        run()
        seconds, _ = _median(run, repeats)
    return {"command": "python -m flatnr simulate bicycle sine --csv F --plot G",
            "seconds": seconds, "met": seconds <= TARGETS["cli_seconds"]}


def batch(model_name, repeats):
    """1000 runs of §V's sine: a 40 × 25 grid of α and T around the paper's values."""
    model, setting = paper.get_model(model_name), paper.setting(model_name)
    alphas = np.linspace(0.5, 2.0, 40) * setting.alpha
    horizons = np.linspace(0.5, 1.5, 25) * setting.T
    alpha, T = (values.ravel() for values in np.meshgrid(alphas, horizons, indexing="ij"))
    simulate_batch(model, "sine", alpha=alpha[:2], T=T[:2], t_final=0.01)
    seconds, summary = _median(lambda: simulate_batch(model, "sine", alpha=alpha, T=T,
                                                      t_final=STEPS * DT), repeats)
    return {"model": model_name, "runs": len(alpha), "steps": STEPS, "distinct_T": len(horizons),
            "seconds": seconds, "diverged": int(summary.diverged.sum()),
            "worst_max_error": float(np.nanmax(summary.max_error)),
            "met": seconds <= TARGETS["batch_seconds"]}


def per_step(model_name, controller, repeats):
    """µs per compiled Euler step (controller, dynamics, checks, storage), r(t+T) tabulated."""
    model, reference = paper.get_model(model_name), get_reference("sine")
    z0 = _initial_state(model, reference, {})
    setting = paper.setting(model)
    r_ahead = kernels.reference_grid(reference, np.arange(STEPS + 1) * DT + setting.T)
    kernel = kernels.kernel(model, controller)
    arrays = (np.empty((STEPS + 1, len(z0))), np.empty(STEPS, dtype=np.int64), np.empty(len(z0)))

    def run():
        return kernel.euler(np.array(z0), r_ahead, np.empty((0, model.chain.m)), 0,
                            setting.alpha, setting.T, DT, SINGULAR_TOLERANCE,
                            model.numeric.parameter_array, *arrays)

    run()
    seconds, (status, *_) = _median(run, repeats)
    return seconds / STEPS * 1e6 if status == 0 else math.nan


def real_limits():
    """The BMW 320i's limits on the bicycle's inputs and steering angle
    (:func:`flatnr.models.commonroad.limits` without the speed range)."""
    from ..models import commonroad

    return {name: value for name, value in commonroad.limits().items() if name != "v"}


def real_conditions(runs=REAL_RUNS, repeats=1, *, t_final=REAL_SECONDS, workers=REAL_WORKERS):
    """The real-conditions target: ``runs`` runs of the paper's bicycle on the spiral with
    :data:`REAL_NOISE` and :func:`real_limits`, by :func:`flatnr.simulate_batch`, timed
    (median of ``repeats``) with each number of ``workers`` (``numba.set_num_threads``).

    Every worker count must give the same runs (checked before the timings are reported).

    Returns
    -------
    dict
        ``seconds`` per worker count, ``speedup`` (the first count's seconds over the last's),
        the runs' summary (diverged, worst maximum error over [5, t_final] s [m], median time
        saturated per limited name [s]) and ``met``.
    """
    setting = paper.setting("bicycle")
    options = {"alpha": np.full(runs, setting.alpha), "T": setting.T, "t_final": t_final,
               "after": min(5.0, t_final), "limits": real_limits(), "noise": REAL_NOISE,
               "seed": 0}
    simulate_batch("bicycle", "spiral", **(options | {"alpha": options["alpha"][:2],
                                                      "t_final": 0.01, "after": 0.0}))
    threads, seconds, summaries = numba.get_num_threads(), {}, []
    try:
        for count in workers:
            numba.set_num_threads(count)
            seconds[count], summary = _median(
                lambda: simulate_batch("bicycle", "spiral", **options), repeats)
            summaries.append(summary)
    finally:
        numba.set_num_threads(threads)
    for summary in summaries[1:]:
        np.testing.assert_array_equal(summary.max_error, summaries[0].max_error)
        np.testing.assert_array_equal(summary.diverged, summaries[0].diverged)
    summary, fastest = summaries[0], seconds[workers[-1]]
    speedup = seconds[workers[0]] / fastest
    return {"model": "bicycle", "reference": "spiral", "runs": runs, "t_final": t_final,
            "steps": round(t_final / DT), "noise": REAL_NOISE, "limits": real_limits(),
            "workers": list(workers), "seconds": {str(c): s for c, s in seconds.items()},
            "speedup": speedup, "diverged": int(summary.diverged.sum()),
            "worst_max_error": float(np.nanmax(summary.max_error)),
            "median_saturated": {name: float(np.median(values))
                                 for name, values in summary.saturated.items()},
            "met": {"seconds": fastest <= TARGETS["real_seconds"],
                    "speedup": speedup >= TARGETS["real_speedup"]}}


def run(repeats=5, batch_repeats=3, *, steps=STEPS, quick=False):
    """All measurements, as a JSON-ready dict (``quick``: the scenario rows only, with
    ``steps`` Euler steps each)."""
    models = sorted({name for name, _ in SCENARIOS})
    results = {"machine": machine(), "targets": TARGETS,
               "scenarios": [scenario(name, reference, repeats, steps)
                             for name, reference in SCENARIOS]}
    if quick:
        return results
    return results | {
        "start": start_costs(models, repeats),
        "cli": cli_cost(max(1, repeats // 2)),
        "batch": [batch(name, batch_repeats) for name in models],
        "real_conditions": real_conditions(),
        "per_step_us": {name: {c: per_step(name, c, repeats) for c in ("flat", "direct")}
                        for name in models},
        "public_figures": PUBLIC_FIGURES,
    }


def table(results):
    """The results as text."""
    lines = [f"{results['machine']['cpu']}, {results['machine']['cores']} cores, "
             f"load {results['machine']['load_average'][0]:.2f}, "
             f"{results['machine']['date']}", ""]
    lines.append(f"{'scenario':16} {'simulate [ms]':>13} {'hand [ms]':>9} {'/hand':>6} "
                 f"{'control [s]':>11} {'×control':>9} {'python [s]':>10} {'×python':>8}")
    for s in results["scenarios"]:
        sec, ratio = s["seconds"], s["ratios"]
        lines.append(f"{s['model'] + ' ' + s['reference']:16} {sec['public'] * 1e3:13.2f} "
                     f"{sec['handwritten'] * 1e3:9.2f} {ratio['handwritten']:6.2f} "
                     f"{sec['python_control']:11.2f} {ratio['python_control']:9.0f} "
                     f"{sec['python']:10.3f} {ratio['python']:8.1f}")
    lines.append(f"targets: /hand <= {TARGETS['handwritten']}, ×control >= "
                 f"{TARGETS['python_control']:.0f}, ×python >= {TARGETS['python']:.0f}")
    if "start" in results:
        lines.append("")
        for state, costs in results["start"].items():
            if state != "met":
                lines.append(f"new process, {state} cache: import {costs['import']:.3f} s, "
                             f"first simulate " + ", ".join(
                                 f"{name} {value:.3f} s" for name, value in costs.items()
                                 if name != "import"))
        lines.append(f"target: warm first simulate <= {TARGETS['first_simulate_seconds']} s "
                     f"after import")
        c = results["cli"]
        lines.append(f"command line: {c['command']}: {c['seconds']:.2f} s "
                     f"(target <= {TARGETS['cli_seconds']:.0f} s)")
        for b in results["batch"]:
            lines.append(f"batch {b['model']:8} {b['runs']} runs × {b['steps']} steps: "
                         f"{b['seconds']:.2f} s (target <= {TARGETS['batch_seconds']:.0f} s), "
                         f"{b['diverged']} diverged")
        if "real_conditions" in results:
            lines.append(real_conditions_line(results["real_conditions"]))
        for name, costs in results["per_step_us"].items():
            lines.append(f"per step {name:8} " + ", ".join(f"{c} {us:.3f} µs"
                                                           for c, us in costs.items()))
        lines.append("")
        lines.append(results["public_figures"])
    return "\n".join(lines)


def real_conditions_line(real):
    """One line of the table for :func:`real_conditions`'s result."""
    seconds = ", ".join(f"{count} worker{'s' * (count != 1)} {real['seconds'][str(count)]:.2f} s"
                        for count in real["workers"])
    return (f"real conditions: {real['runs']} runs × {real['steps']} steps of the "
            f"{real['model']} on the {real['reference']} with noise and limits: {seconds} "
            f"(target <= {TARGETS['real_seconds']:.0f} s), speed-up {real['speedup']:.2f}× "
            f"(target >= {TARGETS['real_speedup']}×), {real['diverged']} diverged")


def check_output(output):
    """``output`` as a Path if a JSON table can be written there, else ParameterError."""
    output = Path(output)
    if output.is_dir() or (output.parent.exists() and not output.parent.is_dir()):
        raise ParameterError("output", f"{output} is not a file path; give a .json file")
    return output


def write(results, output):
    """Write ``results`` as JSON to ``output`` atomically (:func:`flatnr.output.write_files`:
    a temporary file, then a rename; nothing is left behind on failure)."""
    output.parent.mkdir(parents=True, exist_ok=True)
    text = (json.dumps(results, indent=2) + "\n").encode()
    write_files({output: lambda stream: stream.write(text)})
    return output
