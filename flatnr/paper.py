"""The paper's scenarios (§IV, §V): its two models, gains, starts and printed formulas.

A :class:`flatnr.FlatModel` needs none of this; the built-in models are looked up
here by name (:func:`flatnr.get_model`) and their paper settings by declaration
(:func:`setting`), so that a user's model called "bicycle" with other dynamics has
no paper setting. The references of §V, with their paper starts, are
:func:`flatnr.sine` and :func:`flatnr.spiral`.
"""

from dataclasses import dataclass

import sympy as sp

from . import bicycle, unicycle
from .errors import ParameterError

DT = 1e-3
"""The paper's forward-Euler step [s] (§V)."""
T_FINAL = 100.0
"""The paper's horizon [s] (§V)."""


@dataclass(frozen=True)
class Setting:
    """The paper's gains and defaults for one model (§V).

    Attributes
    ----------
    alpha : float
        The speedup α.
    T : float
        The prediction horizon [s].
    initial : dict
        Default initial values of the closed-loop state other than the flat output, by
        component symbol (§V gives θ0 = π/2; v0, δ0, a0 are this reproduction's choices).
    controls : callable
        The printed closed form of u̇_d (§IV), a function returning a sympy Matrix.
    """

    alpha: float
    T: float
    initial: dict
    controls: object


MODELS = {"unicycle": unicycle.model, "bicycle": bicycle.model}
"""The paper's models by name."""
SETTINGS = {
    "unicycle": Setting(alpha=100.0, T=0.02, initial={unicycle.theta: sp.pi / 2, unicycle.v: 1.0},
                        controls=unicycle.paper_controls),
    "bicycle": Setting(alpha=30.0, T=0.8,
                       initial={bicycle.theta: sp.pi / 2, bicycle.v: 1.0, bicycle.delta: 0.0,
                                bicycle.a: 0.0},
                       controls=bicycle.paper_controls),
}
"""The paper's settings by model name."""


def get_model(model):
    """``model`` itself if it is a FlatModel, else the paper's model of that name.

    Raises
    ------
    ParameterError
        For anything else, naming ``model``.
    """
    from .model import FlatModel

    if isinstance(model, FlatModel):
        return model
    if isinstance(model, str) and model in MODELS:
        return MODELS[model]
    raise ParameterError("model", f"unknown model {model!r}; use one of {sorted(MODELS)} "
                                  f"or a flatnr.FlatModel")


def setting(model):
    """The paper's :class:`Setting` of ``model`` (a name or a FlatModel), or None when the
    paper has none for it (any parameter values: the declaration decides)."""
    model = get_model(model)
    paper = MODELS.get(model.name)
    if paper is None or paper.declaration_key != model.declaration_key:
        return None
    return SETTINGS[model.name]


def printed_controls(model):
    """The printed closed form of u̇_d (§IV) of ``model``, read literally.

    Raises
    ------
    ParameterError
        When the paper prints none for ``model``, naming ``controller``.
    """
    found = setting(model)
    if found is None:
        others = [name for name in model.controllers.names if name != "paper"]
        raise ParameterError("controller", f"the paper prints no closed form for the "
                                           f"{model.name}; use {', '.join(others)}")
    return found.controls()
