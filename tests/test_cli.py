"""The command line (flatnr.cli, issue 3): in process through ``main(argv)``, once as
``python -m flatnr``.

Fast mode: the paper runs to 100 s; these runs stop at t_final = 2 s (21 s for the
max-error window over [20, t_final]) so that the file runs in a few seconds.
"""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flatnr
from flatnr import cli

SHORT = "2"
"""The horizon of the fast runs (s)."""
ROOT = Path(__file__).resolve().parents[1]


def run(capsys, *argv):
    """``main(argv)``: the exit status, stdout and stderr."""
    status = cli.main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


@pytest.mark.parametrize("argv, model, reference, initial", [
    (["unicycle", "sine"], "unicycle", "sine", {}),
    (["bicycle", "spiral", "--px0", "-11", "--delta0", "0.1", "--a0", "0.5"], "bicycle",
     "spiral", {"px0": -11.0, "delta0": 0.1, "a0": 0.5}),
])
def test_json_summary_matches_simulate(capsys, argv, model, reference, initial):
    """--json: the paper's α, T (from the model), dt, controller and method by default, the
    initial state, the final error of an independent simulate() call; no window < 20 s."""
    status, out, err = run(capsys, "simulate", *argv, "--t-final", SHORT, "--json")
    assert (status, err) == (0, "")
    document = json.loads(out)
    chosen = flatnr.get_model(model)
    expected = flatnr.simulate(model, reference, flatnr.paper.setting(chosen).alpha, flatnr.paper.setting(chosen).T,
                               t_final=float(SHORT), **initial)
    assert document["model"] == model and document["reference"] == reference
    assert document["parameters"] == {
        "alpha": flatnr.paper.setting(chosen).alpha, "T": flatnr.paper.setting(chosen).T, "dt": 1e-3, "t_final": 2.0,
        "controller": "flat", "method": "euler",
        "initial_state": dict(zip(expected.z_names, expected.z[0].tolist(), strict=True))}
    for key, value in initial.items():
        assert document["parameters"]["initial_state"][key[:-1]] == value
    assert document["final_error"] == expected.error[-1]
    assert document["max_error_after_20s"] is None
    assert document["wall_time_s"] > 0


def test_options_and_max_error_window(capsys):
    """--alpha, --T, --dt, --controller, --method reach simulate(); the maximum error is
    taken over [20, t_final]."""
    status, out, _ = run(capsys, "simulate", "unicycle", "spiral", "--alpha", "50", "--T",
                         "0.05", "--dt", "2e-3", "--t-final", "21", "--controller", "direct",
                         "--json")
    assert status == 0
    document = json.loads(out)
    expected = flatnr.simulate("unicycle", "spiral", 50.0, 0.05, dt=2e-3, t_final=21.0,
                               controller="direct")
    assert document["parameters"] | {"initial_state": None} == {
        "alpha": 50.0, "T": 0.05, "dt": 2e-3, "t_final": 21.0, "controller": "direct",
        "method": "euler", "initial_state": None}
    assert document["max_error_after_20s"] == expected.error[expected.t >= 20].max()
    assert document["final_error"] == expected.error[-1]


def test_human_summary(capsys):
    """Without --json: a few lines naming the run and its errors, not JSON."""
    status, out, err = run(capsys, "simulate", "unicycle", "sine", "--t-final", SHORT)
    assert (status, err) == (0, "")
    assert out.startswith("unicycle tracking the sine: alpha = 100, T = 0.02")
    assert "final error" in out and "n/a (t_final < 20 s)" in out
    assert len(out.splitlines()) <= 5


@pytest.mark.parametrize("model", ["unicycle", "bicycle"])
def test_csv(capsys, tmp_path, model):
    """--csv: header t, states, inputs (an input that is a state of z once), rx, ry,
    error; one row per step plus the start; the columns are the simulation's arrays."""
    path = tmp_path / "run.csv"
    assert run(capsys, "simulate", model, "sine", "--t-final", SHORT, "--csv", str(path))[0] == 0
    chosen = flatnr.get_model(model)
    expected = flatnr.simulate(model, "sine", flatnr.paper.setting(chosen).alpha, flatnr.paper.setting(chosen).T,
                               t_final=float(SHORT))
    header = path.read_text().splitlines()[0].split(",")
    inputs = [name for name in expected.input_names if name not in expected.z_names]
    assert header == ["t", *expected.z_names, *inputs, "rx", "ry", "error"]
    assert header == {"unicycle": ["t", "px", "py", "theta", "v", "omega", "rx", "ry", "error"],
                      "bicycle": ["t", "px", "py", "theta", "v", "delta", "a", "omega_delta",
                                  "rx", "ry", "error"]}[model]
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert data.shape == (round(float(SHORT) / 1e-3) + 1, len(header))
    table = dict(zip(header, data.T, strict=True))
    np.testing.assert_array_equal(table["t"], expected.t)
    for name in expected.z_names:
        np.testing.assert_array_equal(table[name], expected.state(name))
    for name in expected.input_names:
        np.testing.assert_array_equal(table[name], expected.input(name))
    np.testing.assert_array_equal(np.column_stack([table["rx"], table["ry"]]), expected.r)
    np.testing.assert_array_equal(table["error"], expected.error)


def test_plot_writes_png(capsys, tmp_path):
    """--plot: a non-empty PNG."""
    path = tmp_path / "trajectory.png"
    assert run(capsys, "simulate", "bicycle", "sine", "--t-final", SHORT, "--plot",
               str(path))[0] == 0
    assert path.read_bytes().startswith(b"\x89PNG\r\n\x1a\n") and path.stat().st_size > 1000


@pytest.mark.parametrize("argv, names", [
    (["unicycle", "sine", "--v0", "0"], "v0"),
    (["bicycle", "sine", "--v0", "0"], "v0"),
    (["bicycle", "sine", "--delta0", str(np.pi / 2)], "delta0"),
    (["unicycle", "sine", "--delta0", "0.1"], "delta0"),
    (["unicycle", "sine", "--dt", "0"], "dt"),
    (["unicycle", "sine", "--T", "-1"], "T"),
    (["unicycle", "sine", "--dt", "0.5"], "dt"),
    (["unicycle", "sine", "--alpha", "nan"], "alpha"),
    (["unicycle", "sine", "--t-final", "0"], "t_final"),
    (["unicycle", "sine", "--alpha", "1e6", "--t-final", SHORT], "diverged"),
    (["unicycle", "sine", "--t-final", SHORT, "--csv", "/nonexistent/run.csv"], "run.csv"),
])
def test_flatnr_errors_are_one_line(capsys, argv, names):
    """ParameterError, TrajectoryError, OSError: ``flatnr: error: <message>``, status 2."""
    status, out, err = run(capsys, "simulate", *argv)
    assert (status, out) == (2, "")
    assert err.startswith("flatnr: error: ") and err.count("\n") == 1 and names in err


@pytest.mark.parametrize("argv, names", [
    (["simulate", "car", "sine"], "model"),
    (["simulate", "unicycle", "circle"], "reference"),
    (["simulate", "unicycle"], "reference"),
    (["simulate", "unicycle", "sine", "--controller", "pid"], "--controller"),
    (["simulate", "unicycle", "sine", "--method", "rk4"], "--method"),
    (["simulate", "unicycle", "sine", "--alpha", "fast"], "--alpha"),
    (["simulate", "unicycle", "sine", "--foo"], "--foo"),
    (["figures"], "outdir"),
    (["draw"], "COMMAND"),
    ([], "COMMAND"),
])
def test_argparse_errors(capsys, argv, names):
    """argparse's errors: usage, then one error line; status 2, no traceback."""
    status, out, err = run(capsys, *argv)
    assert (status, out) == (2, "")
    assert err.startswith("usage: flatnr") and "Traceback" not in err
    assert err.splitlines()[-1].startswith(("flatnr: error: ", "flatnr simulate: error: ",
                                            "flatnr figures: error: "))
    assert names in err.splitlines()[-1]


def test_help(capsys):
    """--help lists the commands; simulate --help the paper's α and T per model."""
    status, out, _ = run(capsys, "--help")
    assert status == 0 and all(command in out for command in ("simulate", "figures", "bench"))
    status, out, _ = run(capsys, "simulate", "--help")
    words = " ".join(out.split())
    assert status == 0 and "unicycle 100, bicycle 30" in words and "--delta0" in words


def test_bench_delegates(capsys, monkeypatch):
    """bench: the remaining arguments go to flatnr.bench.main, its status is returned."""
    import flatnr.bench

    calls = []
    monkeypatch.setattr(flatnr.bench, "main", lambda argv: calls.append(argv) or 3)
    assert run(capsys, "bench", "--repeats", "1", "--output", "x.json")[0] == 3
    assert calls == [["--repeats", "1", "--output", "x.json"]]


@pytest.mark.skipif(importlib.util.find_spec("flatnr.figures") is None,
                    reason="flatnr.figures is not written yet (another engineer's file)")
@pytest.mark.parametrize("options, t_final", [([], None), (["--t-final", "5"], 5.0)])
def test_figures_delegates_with_progress(capsys, monkeypatch, tmp_path, options, t_final):
    """figures OUTDIR: flatnr.figures.write_all(OUTDIR, PNG and PDF) with a progress bar on
    stderr (write_all is replaced here: the real figures take about 20 s even at
    --t-final 2)."""
    import flatnr.figures

    calls = []

    def write_all(outdir, formats, progress, t_final):
        calls.append((outdir, formats, t_final))
        for done in range(1, 4):
            progress(done, 3, f"figure{done}")
        return [outdir / "a.png", outdir / "a.pdf"]

    monkeypatch.setattr(flatnr.figures, "write_all", write_all)
    status, out, err = run(capsys, "figures", str(tmp_path), *options)
    assert (status, out) == (0, f"wrote 2 files to {tmp_path}\n")
    assert calls == [(tmp_path, ("png", "pdf"), t_final)]
    assert err.count("\r") == 3 and "3/3 figure3" in err and err.endswith("\n")
    assert "[" + "#" * 30 + "]" in err and "[" + "#" * 10 + "." * 20 + "] 1/3" in err


def test_subprocess():
    """``python -m flatnr simulate … --json``: status 0 and the in-process document; a bad
    argument: status 2 and one line on stderr."""
    command = [sys.executable, "-m", "flatnr", "simulate", "unicycle", "sine"]
    done = subprocess.run([*command, "--t-final", SHORT, "--json"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert (done.returncode, done.stderr) == (0, "")
    document = json.loads(done.stdout)
    expected = flatnr.simulate("unicycle", "sine", 100.0, 0.02, t_final=float(SHORT))
    assert document["final_error"] == expected.error[-1]
    assert document["parameters"]["initial_state"]["px"] == 12.0
    failed = subprocess.run([*command, "--v0", "0"], cwd=ROOT, capture_output=True, text=True,
                            timeout=120)
    assert (failed.returncode, failed.stdout) == (2, "")
    assert failed.stderr.startswith("flatnr: error: v0: ") and failed.stderr.count("\n") == 1
