"""The package metadata: the wheel built from pyproject.toml, LICENSE and CITATION.cff.

The wheel is built offline (no build isolation, the environment's pinned setuptools)
from a copy of the files it needs, so no ``build/`` folder appears in the checkout.
"""

import ast
import email.parser
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from importlib.metadata import packages_distributions
from pathlib import Path

import pytest
import yaml
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
PAPER_TITLE = ("α-stability of Differentially Flat Systems with Application to "
               "Newton-Raphson Tracking Control for Vehicle Dynamics")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """The wheel of flatnr, as a ``zipfile.ZipFile``."""
    source = tmp_path_factory.mktemp("source")
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, source / name)
    shutil.copytree(ROOT / "flatnr", source / "flatnr",
                    ignore=shutil.ignore_patterns("__pycache__"))
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
         "--disable-pip-version-check", "--quiet", "--wheel-dir", str(out), str(source)],
        check=True, cwd=source)
    (path,) = out.glob("flatnr-*.whl")
    with zipfile.ZipFile(path) as archive:
        yield archive


def _dist_info_file(wheel, name):
    (member,) = [m for m in wheel.namelist()
                 if re.fullmatch(rf"flatnr-[^/]+\.dist-info/{name}", m)]
    return wheel.read(member).decode("utf-8")


@pytest.fixture(scope="module")
def metadata(wheel):
    return email.parser.Parser().parsestr(_dist_info_file(wheel, "METADATA"))


def _third_party_imports():
    """The distributions of every module flatnr imports that is not in the standard library."""
    modules = set()
    for path in (ROOT / "flatnr").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                modules |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                modules.add(node.module.split(".")[0])
    modules -= set(sys.stdlib_module_names) | {"flatnr"}
    distributions = packages_distributions()
    return {canonicalize_name(distributions[module][0]) for module in modules}


def test_wheel_names_the_package(metadata):
    assert metadata["Name"] == "flatnr"
    assert metadata["Version"] == PYPROJECT["project"]["version"]
    assert "Newton-Raphson" in metadata["Summary"]
    assert metadata["Requires-Python"] == ">=3.11"
    assert metadata["Author"] == "The flatnr developers"


def test_wheel_license_is_bsd_3_clause(wheel, metadata):
    assert metadata["License-Expression"] == "BSD-3-Clause"
    assert metadata.get_all("License-File") == ["LICENSE"]
    license_text = _dist_info_file(wheel, "licenses/LICENSE")
    assert license_text == (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert "Redistributions in binary form must reproduce" in license_text
    assert "Copyright (c) 2026, The flatnr developers" in license_text


def test_wheel_requires_every_imported_distribution(metadata):
    required = {canonicalize_name(Requirement(line).name)
                for line in metadata.get_all("Requires-Dist")}
    imported = _third_party_imports()
    assert imported, "the scan of flatnr's imports found nothing"
    assert imported <= required, f"imported but not required: {imported - required}"


def test_wheel_holds_every_module(wheel):
    modules = {path.name for path in (ROOT / "flatnr").glob("*.py")}
    packed = {Path(m).name for m in wheel.namelist() if m.startswith("flatnr/")}
    assert modules <= packed


def test_citation_names_the_paper():
    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert citation["cff-version"] == "1.2.0"
    assert citation["license"] == PYPROJECT["project"]["license"]
    assert citation["version"] == PYPROJECT["project"]["version"]
    paper = citation["preferred-citation"]
    assert " ".join(paper["title"].split()) == PAPER_TITLE
    families = [author["family-names"] for author in paper["authors"]]
    assert families == ["Ali Sabry", "Notomista"]
    bib = (ROOT / "book" / "references.bib").read_text(encoding="utf-8")
    entry = bib[bib.index("@inproceedings{alisabry2025alpha"):].split("\n}", 1)[0]
    assert f"year         = {{{paper['year']}}}" in entry
    assert paper["type"] == "conference-paper" and paper["year"] == 2026
    assert "ITSC" in paper["collection-title"] and "ITSC" in entry
    assert paper["url"] == "https://arxiv.org/abs/2605.29231" and "arXiv:2605.29231" in entry
    for author in paper["authors"]:
        assert f"{author['family-names']}, {author['given-names']}" in entry
