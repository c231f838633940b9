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

* **Pruning**: every process that installs the locator touches ``.last-used`` in its own folder;
  a sibling ``<version>-<key>`` folder whose ``.last-used`` (or, without one, the folder itself)
  is older than :data:`MAX_AGE_DAYS` is deleted (an edited or upgraded installation leaves ~2 MB
  behind per kernel source; an installation that still uses an old folder touches it, and at
  worst compiles once more). Only folders of that name pattern inside the root are touched.
  ``rm -rf ~/.cache/drivetrain/numba`` is always safe, at the price of one recompilation.

Every kernel module calls :func:`install` before its first ``@njit(cache=True)``: numba picks
the cache locator when the decorator runs.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import sys
import time
from functools import lru_cache
from pathlib import Path
from typing import Any

__all__ = ["MAX_AGE_DAYS", "cache_dir", "cache_root", "install", "prune", "source_key"]

PACKAGE_DIR = Path(__file__).resolve().parent
KERNEL_PATTERN = "*_kernels*.py"
MAX_AGE_DAYS = 30.0
"""Cache folders of other kernel sources unused for this long are deleted."""
_FOLDER = re.compile(r"^[0-9][0-9A-Za-z.+!_-]*-[0-9a-f]{16}$")  # <version>-<key>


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


def prune(root: Path, keep: Path, *, max_age_days: float = MAX_AGE_DAYS,
          now: float | None = None) -> list[Path]:
    """Mark ``keep`` as used and delete the other ``<version>-<key>`` folders of ``root`` unused
    for ``max_age_days``; returns the deleted folders. Never raises (a cache is optional)."""
    now = time.time() if now is None else now
    removed: list[Path] = []
    try:
        keep.mkdir(parents=True, exist_ok=True)
        (keep / ".last-used").touch()
        entries = list(root.iterdir())
    except OSError:
        return removed
    for entry in entries:
        if entry == keep or not _FOLDER.match(entry.name) or not entry.is_dir():
            continue
        try:
            stamp = entry / ".last-used"
            used = (stamp if stamp.exists() else entry).stat().st_mtime
        except OSError:
            continue
        if now - used > max_age_days * 86400.0:
            shutil.rmtree(entry, ignore_errors=True)
            removed.append(entry)
    return removed


_PRUNED = False


def install() -> None:
    """Put drivetrain's locator first in numba's list (idempotent; imports numba) and, once per
    process, :func:`prune` the cache root."""
    global _LOCATOR, _PRUNED
    if not _PRUNED:
        _PRUNED = True
        prune(cache_root(), cache_dir())
    from numba.core import caching

    # older numba names the class _CacheImpl, which the installed numba's types do not know
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # type: ignore[attr-defined]
    if _LOCATOR is None:
        _LOCATOR = _locator_class()
    if _LOCATOR not in impl._locator_classes:
        impl._locator_classes.insert(0, _LOCATOR)
