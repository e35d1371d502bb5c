"""The tests keep flatnr's cache under the ignored _build/ folder, never in the user's home;
the models several test files share."""

import os
from pathlib import Path

import pytest
import sympy as sp
from hypothesis import settings

os.environ.setdefault("FLATNR_CACHE", str(Path(__file__).resolve().parents[1] / "_build" /
                                          "flatnr-cache"))

# In CI and in `make test` (--hypothesis-profile=ci) the property tests replay the same
# examples every run (a failure there is then reproducible), a quarter of the examples each
# test asks for (at least 10, or all it asks for if fewer); the failures found so far are
# @example cases, which run in every profile. Elsewhere they draw as many new ones as asked.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
CI_SHARE = 4
"""The ci profile runs 1/CI_SHARE of each property test's max_examples."""
CI_AT_LEAST = 10
"""... but at least this many."""

import flatnr  # noqa: E402 (after the cache directory is chosen)
from flatnr.symbols import flat_output_derivatives  # noqa: E402


@pytest.fixture(scope="session")
def point_mass():
    """A planar point mass (k = 0), declared as a user would: a third model that needs no new
    code, and has an equilibrium for a constant reference."""
    p_x, p_y, v_x, v_y, a_x, a_y = sp.symbols("p_x p_y v_x v_y a_x a_y", real=True)
    (y_1, y_2), (dy_1, dy_2), (ddy_1, ddy_2) = flat_output_derivatives(2, 2)
    return flatnr.FlatModel(
        "point mass", states=(p_x, p_y, v_x, v_y), inputs=(a_x, a_y),
        dynamics=(v_x, v_y, a_x, a_y), flat_output=(p_x, p_y),
        parametrisation={p_x: y_1, p_y: y_2, v_x: dy_1, v_y: dy_2, a_x: ddy_1, a_y: ddy_2})


def pytest_collection_modifyitems(items):
    """Under the ci profile, each property test runs its share of its own max_examples."""
    if settings.get_profile("ci") != settings.default:
        return
    for test in {item.obj for item in items if getattr(item.obj, "is_hypothesis_test", False)}:
        chosen = test._hypothesis_internal_use_settings
        examples = min(chosen.max_examples, max(CI_AT_LEAST, chosen.max_examples // CI_SHARE))
        test._hypothesis_internal_use_settings = settings(chosen, max_examples=examples)
