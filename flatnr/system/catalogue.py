"""Models registered by name, with their default settings.

A :class:`flatnr.FlatModel` needs none of this. A package that ships models registers them
here (:func:`register`; :mod:`flatnr.paper` registers the paper's unicycle and bicycle), so
that ``simulate("bicycle", …)`` finds a model by name and its default gains and starts. A
setting belongs to a declaration, not a name: a user's model called "bicycle" with other
dynamics has none.
"""

from dataclasses import dataclass

from ..errors import ParameterError
from .controllers import register_printed
from .model import FlatModel

MODELS = {}
"""Registered models by name (:func:`register`)."""
SETTINGS = {}
"""Their settings by name."""


@dataclass(frozen=True)
class Setting:
    """The gains and defaults registered with a model (the paper's: §V).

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
        The printed closed form of u̇_d (§IV), a function returning a sympy Matrix; it becomes
        the model's controller "paper".
    """

    alpha: float
    T: float
    initial: dict
    controls: object


def register(name, model, setting):
    """Register ``model`` (a FlatModel) under ``name`` with its :class:`Setting`."""
    MODELS[name], SETTINGS[name] = model, setting
    register_printed(model, setting.controls)


def get_model(model):
    """``model`` itself if it is a FlatModel, else the registered model of that name.

    Raises
    ------
    ParameterError
        For anything else, naming ``model``.
    """
    if isinstance(model, FlatModel):
        return model
    if isinstance(model, str) and model in MODELS:
        return MODELS[model]
    raise ParameterError("model", f"unknown model {model!r}; use one of {sorted(MODELS)} "
                                  f"or a flatnr.FlatModel")


def setting(model):
    """The :class:`Setting` of ``model`` (a name or a FlatModel), or None when none is
    registered for its declaration (any parameter values: the declaration decides)."""
    model = get_model(model)
    registered = MODELS.get(model.name)
    if registered is None or registered.declaration_key != model.declaration_key:
        return None
    return SETTINGS[model.name]
