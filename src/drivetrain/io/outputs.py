"""Where a command may write: output folders carry a marker, user files are never lost.

Every folder of results a command writes carries a small JSON file :data:`MARKER` (the tool, its
version, the command, the names of the files it wrote and the manifest of every file written,
inside sub-folders too: a sub-folder that holds a file not in the manifest is never removed).
:func:`check_output_dir` decides, before any computation, whether a path may receive results:

- a new path, an empty folder or a folder with the marker: yes;
- a non-empty folder without the marker: only with ``force`` (and then only the files the
  command writes are replaced, every other file is kept);
- a regular file, a path under a file, an unwritable place, ``/proc``, ``/sys``, ``/dev``: no;
- the current folder, the home folder, the root, a parent of the current folder, a git checkout
  or a parent of one: no, not even with ``force``.

While a command writes a folder it holds a lock (:func:`lock_output_dir`: ``fcntl.flock`` on the
hidden file ``.NAME.drivetrain-lock`` beside the folder, holding the pid and the command line);
a second run into the same folder refuses at once, naming the running one. The kernel releases
the lock of a killed process.

A run that was killed leaves its hidden temporary folder ``.NAME.XXXX.tmp`` (with a marker that
names the process); :func:`remove_stale_temporaries` removes those of a dead process or older
than :data:`STALE_AGE_S`. Everything here is standard library only: the command line imports it
at start-up.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path
from typing import Any

from drivetrain.errors import ParameterError

__all__ = [
    "MARKER",
    "STALE_AGE_S",
    "check_output_dir",
    "check_output_file",
    "check_replaceable",
    "lock_output_dir",
    "read_marker",
    "release_output_dir",
    "remove_stale_temporaries",
    "unknown_files",
]

MARKER = ".drivetrain-output"
"""Name of the marker file in every output folder."""

STALE_AGE_S = 30 * 60.0
"""A temporary folder older than this (or of a dead process) is a leftover of a killed run."""

_SYSTEM = (Path("/proc"), Path("/sys"), Path("/dev"))


def _error(reason: str, path: str | Path, key: str) -> ParameterError:
    return ParameterError(reason, key=key, value=str(path))


def read_marker(folder: str | Path) -> dict[str, Any] | None:
    """The marker of ``folder`` as a dict, or ``None`` if it has none (or not a valid one)."""
    try:
        data = json.loads((Path(folder) / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("tool") != "drivetrain":
        return None
    return data


def _git_top(start: Path) -> Path | None:
    for folder in (start, *start.parents):
        if (folder / ".git").exists():
            return folder
    return None


def _forbidden(resolved: Path) -> str | None:
    """Why ``resolved`` may never be an output folder (``None`` if it may)."""
    if resolved == Path(resolved.anchor):
        return "this is the root folder"
    for system in _SYSTEM:
        if resolved == system or system in resolved.parents:
            return f"{system} is a system folder"
    home = Path.home().resolve()
    if resolved == home:
        return "this is your home folder"
    cwd = Path.cwd().resolve()
    if resolved == cwd:
        return "this is the current folder; name a new folder inside it, e.g. -o results"
    if resolved in cwd.parents:
        return "this is a parent of the current folder"
    if (resolved / ".git").exists():
        return "this is a git checkout"
    for start in (cwd, Path(__file__).resolve().parent):
        top = _git_top(start)
        if top is not None and resolved in top.parents:
            return f"this is a parent of the git checkout {top}"
    return None


def _check_location(path: Path, key: str) -> Path:
    """Checks shared by folders and files; returns the resolved path."""
    resolved = Path(os.path.abspath(path))
    try:
        resolved = resolved.resolve()
    except (OSError, RuntimeError):  # a symlink loop
        raise _error("cannot resolve the path (symbolic link loop?)", path, key) from None
    reason = _forbidden(resolved)
    if reason is not None:
        raise _error(f"refused as an output location: {reason}", path, key)
    # the first existing ancestor must be a folder we can write in
    ancestor = resolved.parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise _error(f"{ancestor} is a file, not a folder", path, key)
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise _error(f"cannot write in {ancestor} (permission denied)", path, key)
    return resolved


def check_output_dir(path: str | Path, *, force: bool = False, key: str = "--out") -> Path:
    """Check, before any work, that ``path`` may receive a folder of results.

    Parameters
    ----------
    path
        The output folder as the user gave it.
    force
        Accept a non-empty folder without the marker (only the files written are replaced).
    key
        The option named in the error message.

    Returns
    -------
    Path
        ``path`` resolved to an absolute path.

    Raises
    ------
    ParameterError
        Naming the option, the path and why it is refused.
    """
    path = Path(path)
    if path.is_symlink() and not path.exists():
        raise _error("is a broken symbolic link", path, key)
    resolved = _check_location(path, key)
    if resolved.exists():
        if not resolved.is_dir():
            raise _error("is a file, not a folder; name a folder for the results", path, key)
        if not os.access(resolved, os.W_OK | os.X_OK):
            raise _error("cannot write in this folder (permission denied)", path, key)
        if read_marker(resolved) is None and any(resolved.iterdir()) and not force:
            raise _error(
                f"the folder exists and was not written by drivetrain (no {MARKER} file in it); "
                "name a new folder or add --force (then only the files this command writes "
                "are replaced, all others are kept)", path, key)
    return resolved


def check_output_file(path: str | Path, *, force: bool = False, key: str = "--out") -> Path:
    """Check, before any work, that ``path`` may receive one result file.

    An existing file is replaced only with ``force`` (a single file carries no marker).
    """
    path = Path(path)
    resolved = _check_location(path, key)
    if resolved.is_dir():
        raise _error("is a folder; name a file, e.g. comparison.png", path, key)
    if resolved.exists() and not force:
        raise _error("the file exists; name a new file or add --force to replace it", path, key)
    return resolved


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    except OSError:
        return False
    return True


def remove_stale_temporaries(path: str | Path, *, now: float | None = None) -> list[Path]:
    """Remove leftovers of killed runs that wrote to ``path``; return what was removed.

    Only hidden sibling folders ``.NAME.*.tmp`` and ``.NAME.old-PID`` that carry the marker are
    candidates (so a user's folder of a similar name is never touched); of those, the ones whose
    process is dead or that are older than :data:`STALE_AGE_S` are removed.
    """
    path = Path(path)
    parent = path.parent
    now = time.time() if now is None else now
    removed: list[Path] = []
    if not parent.is_dir():
        return removed
    candidates = [*parent.glob(f".{path.name}.*.tmp"), *parent.glob(f".{path.name}.old-*")]
    for folder in candidates:
        if folder.is_symlink() or not folder.is_dir():
            continue
        marker = read_marker(folder)
        if marker is None:
            continue
        pid = marker.get("pid")
        if pid is None and ".old-" in folder.name:
            tail = folder.name.rsplit(".old-", 1)[1]
            pid = int(tail) if tail.isdigit() else None
        started = marker.get("started")
        try:
            age = now - float(started) if started is not None else now - folder.stat().st_mtime
        except (TypeError, ValueError, OSError):
            age = float("inf")
        dead = isinstance(pid, int) and pid != os.getpid() and not _pid_alive(pid)
        if dead or age > STALE_AGE_S:
            shutil.rmtree(folder, ignore_errors=True)
            removed.append(folder)
    return removed


# -- what may be replaced ----------------------------------------------------------------------

def unknown_files(folder: str | Path, name: str) -> list[str]:
    """Files under the entry ``name`` of the output folder ``folder`` that drivetrain did not
    write there (relative paths, sorted): all files of a folder the marker does not list; of a
    listed folder those missing from the marker's manifest. Empty for a plain file and for a
    folder written by an older version without a manifest (its files are trusted)."""
    target = Path(folder) / name
    if target.is_symlink() or not target.is_dir():
        return []
    marker = read_marker(folder)
    ours = set(marker.get("files", [])) if marker else set()
    manifest = marker.get("manifest") if marker else None
    if name in ours and manifest is None:
        return []
    known = set(manifest or []) if name in ours else set()
    found = [p.relative_to(folder).as_posix() for p in target.rglob("*")
             if p.is_symlink() or not p.is_dir()]
    return sorted(f for f in found if f not in known)


def check_replaceable(folder: str | Path, names: list[str] | tuple[str, ...], *,
                      key: str = "--out") -> None:
    """Refuse, before any work, to write the entries ``names`` into ``folder`` where one of
    them is a folder holding files drivetrain did not write (not even with ``--force``: a
    folder is replaced as a whole, and those files would be lost)."""
    for name in names:
        unknown = unknown_files(folder, name)
        if unknown:
            more = f" and {len(unknown) - 1} more" if len(unknown) > 1 else ""
            raise _error(f"{name}/ holds {unknown[0]}{more}, not written by drivetrain: it would "
                         f"be replaced by the new {name}; move those files away or name another "
                         "folder (nothing written)", folder, key)


# -- one writer at a time --------------------------------------------------------------------

LOCK_SUFFIX = ".drivetrain-lock"
"""The lock file of the folder ``NAME`` is ``.NAME.drivetrain-lock`` beside it."""

_LOCKS: dict[str, tuple[int, Path]] = {}


def _lock_path(resolved: Path) -> Path:
    return resolved.parent / f".{resolved.name}{LOCK_SUFFIX}"


def lock_output_dir(path: str | Path, *, command: str | None = None,
                    key: str = "--out") -> bool:
    """Take the lock of the output folder ``path`` for this process (until
    :func:`release_output_dir` or the end of the process).

    Returns
    -------
    bool
        ``True`` if taken now, ``False`` if this process holds it already (or the platform has
        no ``fcntl``: no lock).

    Raises
    ------
    ParameterError
        Another process holds it: one line naming its pid and command line.
    """
    try:
        import fcntl
    except ImportError:  # Windows: no advisory locks here
        return False
    import atexit
    import shlex
    import sys

    resolved = Path(os.path.abspath(path))
    if str(resolved) in _LOCKS:
        return False
    lock = _lock_path(resolved)
    try:
        lock.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _error(f"cannot write here: {exc.strerror or exc}", path, key) from None
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as exc:
            raise _error(f"cannot create the lock file {lock.name}: {exc.strerror or exc}",
                         path, key) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = _holder(fd)
            os.close(fd)
            raise _error(f"another drivetrain run is writing this folder ({holder}); wait for "
                         "it to end or name another folder", path, key) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except OSError:
            same = False
        if same:
            break
        os.close(fd)  # the holder removed the file after we opened it: take the new one
    program = Path(sys.argv[0] if sys.argv else "")
    ours = program.name.startswith("drivetrain") or program.parent.name == "drivetrain"
    argv = ["drivetrain", *sys.argv[1:]] if ours else sys.argv  # also python -m drivetrain
    info = json.dumps({"pid": os.getpid(), "command": command, "argv": shlex.join(argv)})
    os.ftruncate(fd, 0)
    os.write(fd, info.encode())
    if not _LOCKS:
        atexit.register(_release_all)
    _LOCKS[str(resolved)] = (fd, lock)
    return True


def _holder(fd: int) -> str:
    try:
        data = json.loads(os.pread(fd, 4096, 0).decode() or "{}")
    except (OSError, ValueError):
        data = {}
    if not isinstance(data, dict) or "pid" not in data:
        return "its lock file is held"
    return f"pid {data['pid']}: {data.get('argv') or data.get('command') or '?'}"


def release_output_dir(path: str | Path) -> None:
    """Give up the lock of ``path`` taken by :func:`lock_output_dir` (removes the lock file)."""
    entry = _LOCKS.pop(str(Path(os.path.abspath(path))), None)
    if entry is None:
        return
    fd, lock = entry
    try:
        lock.unlink(missing_ok=True)  # while still holding it: no one else holds that inode
    except OSError:
        pass
    os.close(fd)


def _release_all() -> None:
    for path in list(_LOCKS):
        release_output_dir(path)
