"""The on-disk cache of generated code and symbolic derivations.

What flatnr derives from a model declaration — the sympy derivation of the flat
chain and controllers, and the Python source of the compiled Euler core that numba
compiles with ``cache=True`` — is kept between processes here. Everything in it is
loaded and run, so:

* the directory is ``$FLATNR_CACHE``, else ``$XDG_CACHE_HOME/flatnr``, else
  ``~/.cache/flatnr``; it is created with mode 0700, and nothing is read from it
  unless it is owned by the current user and writable by nobody else (otherwise the
  process warns and caches in a private temporary directory);
* each entry is named by the SHA-256 of its content, and that hash is checked
  before the entry is loaded (a changed file is discarded and re-derived);
* a lookup key (the declaration, the flatnr source and the request) maps to an
  entry through a small index file;
* the total size is bounded by ``$FLATNR_CACHE_SIZE`` bytes (default 512 MiB): the
  least recently used entries go first; :func:`clear` empties it
  (``python -m flatnr cache --clear``).

No maintained library keeps content-addressed, verified code for numba here, so
this module is written by hand (standard library only).
"""

import hashlib
import os
import shutil
import stat
from pathlib import Path

DEFAULT_SIZE = 512 * 2**20
"""Default bound on the cache's size in bytes."""
_SOURCE_VERSION = None


def directory():
    """The cache directory (not created): ``$FLATNR_CACHE``, ``$XDG_CACHE_HOME/flatnr`` or
    ``~/.cache/flatnr``."""
    if os.environ.get("FLATNR_CACHE"):
        return Path(os.environ["FLATNR_CACHE"]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "flatnr"


def size_limit():
    """The bound on the cache's size in bytes (``$FLATNR_CACHE_SIZE``, default 512 MiB)."""
    value = os.environ.get("FLATNR_CACHE_SIZE")
    if not value:
        return DEFAULT_SIZE
    try:
        limit = int(value)
    except ValueError:
        limit = -1
    if limit <= 0:
        raise OSError(f"FLATNR_CACHE_SIZE: must be a whole number of bytes > 0, got {value!r}")
    return limit


def source_version():
    """SHA-256 of flatnr's own source files: part of every key, so a change of the code
    that derives or generates invalidates what was derived or generated before."""
    global _SOURCE_VERSION
    if _SOURCE_VERSION is None:
        digest = hashlib.sha256()
        package = Path(__file__).resolve().parents[1]
        for path in sorted(package.rglob("*.py")):
            digest.update(path.relative_to(package).as_posix().encode() + b"\0"
                          + path.read_bytes())
        _SOURCE_VERSION = digest.hexdigest()
    return _SOURCE_VERSION


class CacheWarning(UserWarning):
    """The configured cache directory cannot be used; this process uses a temporary one."""


_FALLBACK = {}


def _private(path):
    """Create ``path`` (mode 0700) if needed; refuse it unless only this user can write it."""
    path.mkdir(mode=0o700, parents=True, exist_ok=True)
    info = path.stat()
    if info.st_uid != os.getuid() or info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise PermissionError(f"the flatnr cache {path} must be owned by you and writable by "
                              f"nobody else (chmod 700 it, or set FLATNR_CACHE to another "
                              f"directory)")
    return path


def _root():
    """The cache directory, checked; when it cannot be used (not private, not a directory),
    a private temporary directory for this process, with a :class:`CacheWarning`."""
    configured = directory()
    try:
        return _private(configured)
    except OSError as error:
        if configured not in _FALLBACK:
            import tempfile
            import warnings

            _FALLBACK[configured] = Path(tempfile.mkdtemp(prefix="flatnr-cache-"))
            warnings.warn(f"{error}; this process caches in {_FALLBACK[configured]} instead",
                          CacheWarning, stacklevel=3)
        return _FALLBACK[configured]


def _digest(data):
    return hashlib.sha256(data).hexdigest()


def entry(name):
    """The verified path of the entry ``name`` (``<sha256>.<suffix>``), or None when it is
    missing or its content does not match its name (it is then removed)."""
    path = _root() / name
    try:
        data = path.read_bytes()
    except OSError:
        return None
    if _digest(data) != name.split(".", 1)[0]:
        path.unlink(missing_ok=True)
        return None
    os.utime(path)
    return path


def _write(path, data):
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    temporary.write_bytes(data)
    os.replace(temporary, path)


def store(data, suffix):
    """Write ``data`` as the entry named by its SHA-256 and return that path."""
    root = _root()
    path = root / f"{_digest(data)}.{suffix}"
    if not path.exists():
        _write(path, data)
        _prune(root)
    return path


def memoize(key, produce, suffix):
    """The verified entry for ``key``: looked up in the index, else ``produce()`` (bytes)
    stored. Returns ``(path, data)``."""
    root = _root()
    index = _private(root / "index") / _digest(key.encode())
    try:
        name = index.read_text().strip()
    except OSError:
        name = None
    path = entry(name) if name else None
    if path is not None:
        return path, path.read_bytes()
    data = produce()
    path = store(data, suffix)
    _write(index, path.name.encode())
    return path, data


def _files(root):
    return [p for p in root.rglob("*") if p.is_file()]


def usage():
    """``(entries, bytes)`` held by the cache now."""
    root = directory()
    if not root.exists():
        return 0, 0
    files = _files(root)
    return len(files), sum(p.stat().st_size for p in files)


def _prune(root):
    """Remove the least recently used entries while the cache is over its size bound."""
    limit = size_limit()
    files = _files(root)
    total = sum(p.stat().st_size for p in files)
    if total <= limit:
        return
    for path in sorted(files, key=lambda p: p.stat().st_mtime):
        if total <= 0.8 * limit:
            break
        total -= path.stat().st_size
        path.unlink(missing_ok=True)


def clear():
    """Remove everything in the cache directory; return how many files were removed."""
    root = directory()
    if not root.exists():
        return 0
    if not root.is_dir() or root.stat().st_uid != os.getuid():
        raise PermissionError(f"the flatnr cache {root} is not a directory of yours; remove "
                              f"it by hand or set FLATNR_CACHE to another directory")
    count = len(_files(root))
    shutil.rmtree(root)
    return count


class derived:  # noqa: N801 (used like functools.cached_property)
    """A cached property whose value, a picklable sympy object, is also kept in the cache
    between processes, under the owner's ``declaration_key`` and the property's name."""

    def __init__(self, function):
        self.function = function
        self.name = function.__name__
        self.__doc__ = function.__doc__

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, instance, owner=None):
        if instance is None:
            return self
        values = instance.__dict__
        if self.name not in values:
            import pickle

            key = f"derivation:{instance.declaration_key}:{type(instance).__name__}.{self.name}"
            _, data = memoize(key, lambda: pickle.dumps(self.function(instance)), "pickle")
            values[self.name] = pickle.loads(data)  # noqa: S301 (a verified entry of ours)
        return values[self.name]
