"""A plain ``pip install .`` in a clean virtual environment gives a working flatnr."""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ("import flatnr; run = flatnr.simulate('bicycle', 'sine', 30.0, 0.8, t_final=0.5); "
          "assert run.error[-1] < run.error[0]; print('ok', flatnr.__file__)")


def test_pip_install_in_a_clean_environment(tmp_path):
    source = tmp_path / "source"
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name)
    shutil.copytree(ROOT / "flatnr", source / "flatnr",
                    ignore=shutil.ignore_patterns("__pycache__"))
    environment = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(environment)], check=True)
    python = environment / "bin" / "python"
    subprocess.run([str(python), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                    "--no-compile", str(source)], check=True, capture_output=True, cwd=tmp_path)
    result = subprocess.run([str(python), "-c", SCRIPT], check=True, capture_output=True,
                            text=True, cwd=tmp_path,
                            env={"FLATNR_CACHE": str(tmp_path / "cache"), "PATH": "/usr/bin"})
    assert result.stdout.startswith("ok ") and str(environment) in result.stdout
