"""Where numba caches drivetrain's compiled kernels, and why a changed kernel is never stale.

numba's default (``@njit(cache=True)``) writes the cache into ``__pycache__`` beside the source,
which a reinstall deletes with the package, and stamps it with the source of the kernel's own
file only (numba 0.68: a hash of that file; older versions: its mtime and size). An edit of a
function or constant the kernel takes from another file goes unnoticed, and the stale machine
code is loaded.

The policy here, for drivetrain's kernels only (other numba code in the process keeps numba's
defaults):

* **Folder**: ``<root>/<version>-<key>/<subpackage>``, e.g.
  ``~/.cache/drivetrain/numba/0.1.0-3f2a.../simulation``. ``<root>`` is ``$NUMBA_CACHE_DIR/
  drivetrain`` when the user sets ``NUMBA_CACHE_DIR`` (or ``numba.config.CACHE_DIR``), else the
  user cache directory: ``$XDG_CACHE_HOME/drivetrain/numba`` (default ``~/.cache``), on macOS
  ``~/Library/Caches/drivetrain/numba``, on Windows ``%LOCALAPPDATA%\\drivetrain\\numba``.
* **Key**: the SHA-256 of the relative path and content of every ``*_kernels*.py`` file of the
  package (hashed once per process, about a millisecond). Any edit of any kernel file gives a new
  folder, so nothing compiled from another source is ever loaded, whatever calls what.
* **Stamp**: every cache index is stamped with the same key instead of a file's mtime, so
  reinstalling the same version (new mtimes, even another location) finds the cache again.

Old ``<version>-<key>`` folders are not deleted (another process or installation may still use
them); ``rm -rf ~/.cache/drivetrain/numba`` is always safe, at the price of one recompilation.

Every kernel module calls :func:`install` before its first ``@njit(cache=True)``: numba picks
the cache locator when the decorator runs.
"""

from __future__ import annotations

import hashlib
import os
import sys
from functools import lru_cache
from pathlib import Path
from typing import Any

__all__ = ["cache_dir", "cache_root", "install", "source_key"]

PACKAGE_DIR = Path(__file__).resolve().parent
KERNEL_PATTERN = "*_kernels*.py"


def _hash_sources(package_dir: Path) -> str:
    digest = hashlib.sha256()
    for path in sorted(package_dir.rglob(KERNEL_PATTERN)):
        digest.update(path.relative_to(package_dir).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


@lru_cache(maxsize=1)
def source_key() -> str:
    """The hash of the source of every kernel file of the installed package (hex)."""
    return _hash_sources(PACKAGE_DIR)


def cache_root() -> Path:
    """The folder that holds one subfolder per version and kernel source (module docstring)."""
    user = os.environ.get("NUMBA_CACHE_DIR", "")
    numba_config = sys.modules.get("numba.core.config")
    numba_dir = getattr(numba_config, "CACHE_DIR", None) if numba_config is not None else None
    if numba_dir:
        user = numba_dir
    if user:
        return Path(user).expanduser() / "drivetrain"
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "drivetrain" / "numba"


def cache_dir() -> Path:
    """``<root>/<version>-<key>``: the cache of this version and kernel source."""
    from drivetrain import __version__

    return cache_root() / f"{__version__}-{source_key()[:16]}"


_LOCATOR: Any = None


def _locator_class() -> Any:
    from numba.core import caching

    class DrivetrainCacheLocator(caching._CacheLocator):
        """numba cache locator of drivetrain's kernels (see :mod:`drivetrain._numba_cache`)."""

        def __init__(self, py_func: Any, py_file: str) -> None:
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            sub = Path(py_file).resolve().parent.relative_to(PACKAGE_DIR).parts
            self._cache_path = str(cache_dir() / ("_".join(sub) or "drivetrain"))

        def get_cache_path(self) -> str:
            return self._cache_path

        def get_source_stamp(self) -> str:
            return source_key()

        def get_disambiguator(self) -> str:
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> Any:
            try:
                Path(py_file).resolve().relative_to(PACKAGE_DIR)
            except ValueError:
                return None  # not drivetrain's: numba's own locators
            self = cls(py_func, py_file)
            try:
                self.ensure_cache_path()
            except OSError:
                return None  # not writable: numba's own locators
            return self

    return DrivetrainCacheLocator


def install() -> None:
    """Put drivetrain's locator first in numba's list (idempotent; imports numba)."""
    global _LOCATOR
    from numba.core import caching

    # older numba names the class _CacheImpl, which the installed numba's types do not know
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # type: ignore[attr-defined]
    if _LOCATOR is None:
        _LOCATOR = _locator_class()
    if _LOCATOR not in impl._locator_classes:
        impl._locator_classes.insert(0, _LOCATOR)
