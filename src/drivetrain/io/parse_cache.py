"""Between-process cache of the package's parsed built-in parameter files (vehicles, engines).

Parsing a parameter file validates it with pydantic and converts its units with pint; in a fresh
process that costs about 0.5 s of imports (pint alone imports dask), while the parsed object
unpickles in under a millisecond without either. Only files shipped with the package are
cached (a user's file is parsed every time: its errors must be reported, and pickles are read
only where this package wrote them).

An entry is keyed by a SHA-256 of the file's path and content, of every further file its parse
reads (an engine's turbocharger maps), of the source of every module that turns a file into
the object, and of the versions of Python, pydantic and pint: a changed file, a changed parser
or another environment never loads a stale entry. The entry's name carries a hash of the path
and the environment (its slot): a new entry replaces the older ones of its own slot only, so
two environments sharing the user cache keep theirs. Entries live under
``$XDG_CACHE_HOME/drivetrain/<kind>/`` (default ``~/.cache``); ``DRIVETRAIN_NO_CACHE=1``
switches the cache off. A damaged entry is parsed again and replaced.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import sys
from collections.abc import Callable, Iterable
from importlib import metadata
from pathlib import Path
from typing import Any, TypeVar

__all__ = ["cache_file", "load_cached", "load_entry", "package_sources", "store_entry"]

T = TypeVar("T")

PACKAGE = Path(__file__).resolve().parent.parent
"""The ``drivetrain`` package folder."""


def package_sources(*patterns: str) -> list[Path]:
    """The package's files matching the glob ``patterns`` (relative to the package), sorted."""
    return sorted({p for pattern in patterns for p in PACKAGE.glob(pattern)})


def _environment() -> str:
    versions = [sys.version]
    for dist in ("pydantic", "pint"):
        try:
            versions.append(metadata.version(dist))
        except metadata.PackageNotFoundError:
            versions.append("")
    return "|".join(versions)


def cache_file(kind: str, path: Path, raw: bytes, sources: Iterable[Path],
               inputs: Iterable[Path] = ()) -> Path | None:
    """Where the parsed ``path`` with content ``raw`` is cached (see the module docstring);
    ``None`` if the cache is off or a file cannot be read.

    Parameters
    ----------
    kind
        The cache's sub-folder (``"vehicles"``, ``"engines"``).
    path, raw
        The parameter file and its content.
    sources
        The modules whose code parses it.
    inputs
        Further files the parse reads.
    """
    if os.environ.get("DRIVETRAIN_NO_CACHE"):
        return None
    try:
        digest = hashlib.sha256()
        digest.update(str(path.resolve()).encode() + b"\0" + raw)
        for extra in sorted(inputs):
            digest.update(b"\0input\0" + extra.name.encode() + b"\0" + extra.read_bytes())
        for source in sorted(sources):
            digest.update(source.name.encode() + source.read_bytes())
        environment = _environment()
        digest.update(environment.encode())
        root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
        where = hashlib.sha256(str(path.resolve()).encode() + b"\0"
                               + environment.encode()).hexdigest()[:8]
        name = f"{path.stem}-{where}-{digest.hexdigest()[:24]}.pickle"
        return root / "drivetrain" / kind / name
    except OSError:
        return None


def load_entry(cache: Path | None, expected: type) -> Any | None:
    """The object cached in ``cache`` if it is there, unpickles and is an ``expected``;
    else ``None`` (then parse and :func:`store_entry`)."""
    if cache is None or not cache.is_file():
        return None
    try:
        with cache.open("rb") as handle:
            # written by store_entry into the user's own cache folder, for a package file
            value = pickle.load(handle)  # noqa: S301
    except Exception:  # a damaged entry is rebuilt by the caller  # noqa: BLE001
        return None
    return value if isinstance(value, expected) else None


def store_entry(cache: Path | None, value: Any) -> None:
    """Write the entry atomically and remove the older entries of its slot (same folder,
    ``<stem>-<slot>-<digest>.pickle``, written by this function); nothing on failure (the next
    process parses again)."""
    if cache is None:
        return
    from drivetrain.io.atomic import atomic_write_bytes

    try:
        atomic_write_bytes(cache, pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))
        prefix = cache.name.rsplit("-", 1)[0]  # <stem>-<slot>
        for old in cache.parent.glob(f"{prefix}-*.pickle"):
            if old != cache and len(old.name) == len(cache.name):
                old.unlink(missing_ok=True)
    except (OSError, pickle.PicklingError):
        pass


def load_cached(path: Path, expected: type[T], parse: Callable[[Path], T],
                where: Callable[[Path, bytes], Path | None]) -> T:
    """``parse(path)``, or its entry from the cache: ``where(path, raw)`` names the entry
    (:func:`cache_file` with the loader's sources), ``expected`` is the type it must unpickle
    to; a new parse is stored. An unreadable file goes to ``parse``, which reports it."""
    try:
        raw = path.read_bytes()
    except OSError:
        return parse(path)
    cache = where(path, raw)
    value = load_entry(cache, expected)
    if value is None:
        value = parse(path)
        store_entry(cache, value)
    return value
