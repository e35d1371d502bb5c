"""A plain ``pip install .`` in a clean virtual environment gives a working flatnr."""

import ast
import re
import shutil
import subprocess
import sys
import tomllib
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


def test_every_imported_distribution_is_declared():
    """The third-party modules flatnr imports are its declared run-time dependencies."""
    declared = {re.split(r"[<>=!~ ]", requirement)[0] for requirement in
                tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]}
    imported = set()
    for path in (ROOT / "flatnr").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                imported |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                imported.add(node.module.split(".")[0])
    assert imported - set(sys.stdlib_module_names) == declared
