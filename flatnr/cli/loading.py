"""The command line's MODEL: a paper model by name, ``FILE.py:NAME`` or
``package.module:NAME`` (:func:`load_model`)."""

import importlib
import importlib.util
import re
import sys
from pathlib import Path

from ..paper.scenarios import MODELS
from ..system.model import FlatModel
from .errors import CommandLineError


def model_choices():
    """The forms of MODEL, for the messages."""
    return ", ".join(map(repr, MODELS)) + ", FILE.py:NAME or package.module:NAME"


def _import_file(text, source):
    """The module of the Python file ``source``, imported under a name of its own; its
    folder is on sys.path only while it runs (for its own imports), no bytecode is written."""
    path = Path(source)
    if not path.is_file():
        raise CommandLineError(f"argument model: no Python file {source!r} (from {text!r}); "
                               f"give FILE.py:NAME with the path of an existing file")
    name = "flatnr_model_" + re.sub(r"\W", "_", path.stem)
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None:
        raise CommandLineError(f"argument model: cannot import {source!r}; give the path of "
                               f"a Python file ending in .py")
    module = importlib.util.module_from_spec(spec)
    folder = str(path.resolve().parent)
    sys.path.insert(0, folder)
    sys.modules[name] = module
    bytecode, sys.dont_write_bytecode = sys.dont_write_bytecode, True
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    finally:
        sys.dont_write_bytecode = bytecode
        sys.path.remove(folder)
    return module


def _import_module(text, source):
    """The module ``source`` (dotted, importable from sys.path)."""
    if not all(part.isidentifier() for part in source.split(".")):
        raise CommandLineError(f"argument model: {text!r} is not FILE.py:NAME nor "
                               f"package.module:NAME; use one of {model_choices()}")
    try:
        return importlib.import_module(source)
    except ModuleNotFoundError as error:
        if error.name is None or not (source == error.name
                                      or source.startswith(error.name + ".")):
            raise
        raise CommandLineError(f"argument model: no module named {error.name!r} (from "
                               f"{text!r}); put its folder on PYTHONPATH, or give "
                               f"FILE.py:NAME") from None


def load_model(text):
    """The model of the command line's MODEL: a paper model by name, or the
    :class:`flatnr.FlatModel` named NAME in ``FILE.py:NAME`` (a path; the file is
    imported as a module of its own, see ``_import_file``) or in
    ``package.module:NAME`` (imported from sys.path).

    Raises
    ------
    CommandLineError
        Naming ``model``: an unknown name, a missing file or module, an import that
        failed, no NAME in the module, or a NAME that is not a FlatModel.
    """
    if text in MODELS:
        return MODELS[text]
    source, colon, name = text.rpartition(":")
    if not (colon and source and name):
        raise CommandLineError(f"argument model: unknown model {text!r}; use one of "
                               f"{model_choices()}")
    try:
        module = (_import_file(text, source) if source.endswith(".py") or "/" in source
                  else _import_module(text, source))
    except CommandLineError:
        raise
    except (Exception, SystemExit) as error:
        raise CommandLineError(f"argument model: importing {source!r} failed "
                               f"({type(error).__name__}: {error}); fix the module") from None
    if not hasattr(module, name):
        found = sorted(key for key, value in vars(module).items()
                       if isinstance(value, FlatModel))
        raise CommandLineError(f"argument model: {source!r} has no {name!r}; "
                               + (f"its FlatModels: {', '.join(found)}" if found else
                                  "it defines no flatnr.FlatModel"))
    model = getattr(module, name)
    if not isinstance(model, FlatModel):
        raise CommandLineError(f"argument model: {name!r} in {source!r} is a "
                               f"{type(model).__name__}, not a flatnr.FlatModel; name the "
                               f"model declared with flatnr.FlatModel(...)")
    return model
