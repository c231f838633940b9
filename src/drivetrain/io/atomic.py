"""Atomic writes: a failed run never leaves a half-written result behind, and never loses a file.

A file is written to a temporary sibling and moved into place with :func:`os.replace`, which is
atomic on POSIX and Windows for paths on the same file system. A folder of results is assembled in
a temporary sibling folder that carries the marker of :mod:`drivetrain.io.outputs`; on success it
is swapped in as a whole when the old folder holds only files of an earlier run, otherwise its
files are moved in one by one and every other file stays. What may be written where is decided by
:func:`drivetrain.io.outputs.check_output_dir` (called again here, and by the command line before
any computation).
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from drivetrain.errors import ParameterError
from drivetrain.io.outputs import (
    MARKER,
    check_output_dir,
    check_replaceable,
    lock_output_dir,
    read_marker,
    release_output_dir,
    remove_stale_temporaries,
)

_GRANTS: dict[str, tuple[bool, str | None]] = {}
_WRITTEN: list[Path] = []


def grant_output(path: str | Path, *, force: bool, command: str | None) -> None:
    """Record the command line's decision for ``path`` (used by the next write to it).

    The command line checks its ``--out`` and ``--force`` options before any computation; the
    library code that writes the folder later (e.g. ``StudyResult.write``) takes ``force`` and
    the command name for the marker from here.
    """
    _GRANTS.clear()  # one command line, one output: nothing carries over to a later call
    _GRANTS[os.path.abspath(path)] = (force, command)


def written_paths() -> list[Path]:
    """Outputs this process has put in place so far (for the message of an interrupted run)."""
    return list(_WRITTEN)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return the path.

    The file gets the permissions of a normally created file (``0o666`` less the umask), not
    the owner-only mode of :func:`tempfile.mkstemp`.

    Parameters
    ----------
    path
        The file to write (its folder must exist).
    data
        The whole content.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
        _WRITTEN.append(path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8, ``\\n`` line ends) and return the path.

    Parameters
    ----------
    path
        The file to write (its folder must exist).
    text
        The whole content.
    encoding
        Text encoding.
    """
    return atomic_write_bytes(path, text.encode(encoding))


def _marker_text(command: str | None, files: list[str], manifest: list[str] | None = None,
                 **extra: object) -> str:
    from drivetrain import __version__

    data = {"tool": "drivetrain", "version": __version__, "command": command, **extra}
    if files or not extra:
        data["files"] = files
    if manifest is not None:
        data["manifest"] = manifest
    return json.dumps(data, indent=2) + "\n"


def _manifest(tmp: Path) -> list[str]:
    """Every file (and symbolic link) under ``tmp`` but the marker, as relative paths."""
    return sorted(p.relative_to(tmp).as_posix() for p in tmp.rglob("*")
                  if (p.is_symlink() or not p.is_dir()) and p != tmp / MARKER)


@contextlib.contextmanager
def atomic_output_dir(path: str | Path, *, force: bool | None = None,
                      command: str | None = None) -> Iterator[Path]:
    """Build a results folder in a temporary sibling and move it to ``path`` on success.

    Parameters
    ----------
    path
        The output folder. Refused (:class:`~drivetrain.errors.ParameterError`) when it is a
        file, a non-empty folder without the marker (unless ``force``), or a place such as the
        current, home or root folder (see :func:`~drivetrain.io.outputs.check_output_dir`).
    force
        Write into a non-empty folder without the marker: only the files written are replaced.
        ``None``: as granted by the command line for this path (default ``False``).
    command
        Recorded in the marker (default: as granted by the command line).

    On an exception the temporary folder is removed and an existing ``path`` is left untouched.
    On success the folder holds the new files and the marker; files that an earlier run did not
    write are kept. Leftovers of killed runs into the same ``path`` are removed first.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> root = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_output_dir(root / "report") as tmp:
    ...     _ = (tmp / "a.txt").write_text("hello")
    >>> (root / "report" / "a.txt").read_text()
    'hello'
    >>> sorted(p.name for p in (root / "report").iterdir())
    ['.drivetrain-output', 'a.txt']
    """
    path = Path(path)
    granted_force, granted_command = _GRANTS.pop(os.path.abspath(path), (False, None))
    force = granted_force if force is None else force
    command = granted_command if command is None else command
    check_output_dir(path, force=force)
    locked = lock_output_dir(path, command=command)  # one writer at a time
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(path)
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
        os.chmod(tmp, 0o777 & ~_umask())  # a normal folder, not mkdtemp's owner-only mode
        (tmp / MARKER).write_text(_marker_text(command, [], pid=os.getpid(),
                                               started=time.time()), encoding="utf-8")
    except OSError as exc:
        if locked:
            release_output_dir(path)
        raise ParameterError(f"cannot write here: {exc.strerror or exc}", key="--out",
                             value=str(path)) from None
    try:
        yield tmp
        _commit(tmp, path, force=force, command=command)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if exc.errno not in _PLACE_ERRORS:
            raise
        raise ParameterError(f"cannot write the results: {exc.strerror}; nothing written",
                             key="--out", value=str(path)) from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        if locked:  # taken here (a library call): given up; the command line's lasts
            release_output_dir(path)
    _WRITTEN.append(path)


# errors of the place written to (not of the program): reported in one line
_PLACE_ERRORS = {errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EPERM, errno.EROFS,
                 errno.EXDEV, errno.ENAMETOOLONG}


def _commit(tmp: Path, path: Path, *, force: bool, command: str | None) -> None:
    files = sorted(p.name for p in tmp.iterdir() if p.name != MARKER)
    (tmp / MARKER).write_text(_marker_text(command, files, _manifest(tmp)), encoding="utf-8")
    if not path.exists():
        os.replace(tmp, path)
        return
    marker = read_marker(path)
    ours = set(marker.get("files", [])) if marker else set()
    # a sub-folder to replace or remove must hold only files an earlier run wrote (its
    # manifest), else nothing is written: never removed with a user's file in it
    check_replaceable(path, sorted((set(files) | ours) - {MARKER}))
    foreign = {p.name for p in path.iterdir()} - ours - {MARKER}
    if not foreign:  # only an earlier run's files (or nothing): swap the folder as a whole
        old = path.with_name(f".{path.name}.old-{os.getpid()}")
        os.replace(path, old)
        os.replace(tmp, path)
        shutil.rmtree(old, ignore_errors=True)
        return
    clash = sorted(foreign & set(files))
    if clash and not force:
        raise ParameterError(
            f"would replace {', '.join(clash)}, not written by drivetrain; nothing written "
            "(add --force to replace them)", key="--out", value=str(path))
    for name in files:  # file by file: the user's files stay where they are
        target = path / name
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        os.replace(tmp / name, target)
    for name in sorted(ours - set(files)):  # outputs of an earlier run this one no longer makes
        old_file = path / name
        if old_file.is_dir() and not old_file.is_symlink():
            shutil.rmtree(old_file, ignore_errors=True)
        else:
            with contextlib.suppress(FileNotFoundError):
                old_file.unlink()
    os.replace(tmp / MARKER, path / MARKER)
    os.rmdir(tmp)
