"""The tests keep flatnr's cache under the ignored _build/ folder, never in the user's home;
the models several test files share."""

import os
from pathlib import Path

import pytest
import sympy as sp
from hypothesis import settings

os.environ.setdefault("FLATNR_CACHE", str(Path(__file__).resolve().parents[1] / "_build" /
                                          "flatnr-cache"))

# In CI the property tests replay the same examples every run (a failure there is then
# reproducible); elsewhere they draw new ones.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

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
