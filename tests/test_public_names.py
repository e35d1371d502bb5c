"""Every public name still imports where users found it: the package's names, the API page's
targets, and every module's earlier path (an alias of the module itself)."""

import importlib
import re
from pathlib import Path

import pytest

import flatnr
from flatnr import aliases

API_PAGE = Path(__file__).resolve().parents[1] / "book" / "api.md"
DIRECTIVE = re.compile(r"^\.\. (auto\w+|data|currentmodule):: (\S+)", re.MULTILINE)


def _resolve(path):
    """The object at the dotted ``path``: the longest importable module, then attributes."""
    parts = path.split(".")
    for split in range(len(parts), 0, -1):
        try:
            target = importlib.import_module(".".join(parts[:split]))
        except ModuleNotFoundError:
            continue
        for attribute in parts[split:]:
            target = getattr(target, attribute)
        return target
    raise ModuleNotFoundError(path)


def _api_targets():
    targets, current = [], "flatnr"
    for kind, name in DIRECTIVE.findall(API_PAGE.read_text(encoding="utf-8")):
        if kind == "currentmodule":
            current = name
        elif kind in ("automodule",) or name.startswith("flatnr."):
            targets.append(name)
        else:
            targets.append(f"{current}.{name}")
    return targets


@pytest.mark.parametrize("name", flatnr.__all__)
def test_every_name_of_the_package_imports(name):
    assert getattr(flatnr, name) is not None


@pytest.mark.parametrize("path", _api_targets())
def test_every_target_of_the_api_page_imports(path):
    assert _resolve(path) is not None


@pytest.mark.parametrize("old", sorted(aliases.MOVED))
def test_every_earlier_module_path_is_the_module_itself(old):
    module = importlib.import_module(f"flatnr.{old}")
    assert module is importlib.import_module(aliases.MOVED[old])
    assert getattr(flatnr, old) is module
    assert module.__spec__.name == aliases.MOVED[old]


def test_a_module_below_a_moved_package_is_not_loaded_twice():
    from flatnr.baselines import mpc

    from flatnr.comparison.baselines import mpc as moved

    assert mpc is moved
    assert importlib.import_module("flatnr.baselines.mpc").MPC is moved.MPC


def test_the_names_users_call():
    from flatnr import baselines, comparison, tracking_tasks

    for name in ("simulate", "simulate_batch", "FlatModel", "Reference", "t", "to_nlsys",
                 "reference_from_trajectory", "monte_carlo", "barriers", "unicycle", "bicycle",
                 "paper"):
        assert getattr(flatnr, name) is not None
    assert callable(comparison.run) and callable(baselines.get)
    assert tracking_tasks.get_task("sine").name == "sine"
    assert flatnr.paper.setting("bicycle").T == 0.8
    assert flatnr.paper.MODELS["unicycle"] is flatnr.unicycle.model
