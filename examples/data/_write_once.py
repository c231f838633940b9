"""What the example-data scripts share: write a file once, never replace one, and their command
line ``[FOLDER]``.

Imported by the scripts beside it (``python examples/data/make_*.py``: the script's folder is the
first entry of ``sys.path``), so that each runs with no installed helper and no import path set.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path


def write_once(folder: Path, name: str, data: bytes, script: str) -> Path | None:
    """Write ``folder/name`` with ``data``; ``None`` if it already holds exactly that.

    The file is written to a temporary file first and then hard-linked to its name, which fails
    if the name appeared meanwhile: nothing is ever replaced.

    Raises
    ------
    FileExistsError
        If a file of that name holds other data (it is kept and nothing is written).
    """
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    if path.is_file() and not path.is_symlink() and path.read_bytes() == data:
        return None
    if path.exists() or path.is_symlink():
        raise FileExistsError(f"{path} exists and holds other data: it is kept and nothing is "
                              f"written; give another folder (python examples/data/{script} "
                              "FOLDER)")
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=folder)
    with os.fdopen(fd, "wb") as handle:
        handle.write(data)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # a normally created file, not mkstemp's owner-only mode
    try:
        os.link(tmp, path)  # fails if path appeared meanwhile: never clobbers
    except FileExistsError:
        raise FileExistsError(f"{path} appeared while writing; it was kept") from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
    return path


def main(argv: list[str], script: str, name: str,
         write: Callable[[Path], Path | None]) -> int:
    """Command line ``[FOLDER]`` of ``script`` (default: the current folder): one line and exit
    code 2 on bad use or a refusal, else ``wrote PATH`` or ``up to date: PATH``."""
    if len(argv) > 1 or (argv and argv[0].startswith("-")):
        print(f"error: unexpected argument(s) {' '.join(argv)!r}; usage: python "
              f"examples/data/{script} [FOLDER]", file=sys.stderr)
        return 2
    folder = Path(argv[0]) if argv else Path.cwd()
    if folder.exists() and not folder.is_dir():
        print(f"error: {folder} is a file, not a folder", file=sys.stderr)
        return 2
    try:
        written = write(folder)
    except FileExistsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {written}" if written else f"up to date: {folder / name}")
    return 0
