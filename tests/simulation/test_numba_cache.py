"""The numba cache policy (:mod:`drivetrain._numba_cache`): a kernel edit changes the key, a
reinstall of the same source (new mtimes, another place) finds the cache, the user's
NUMBA_CACHE_DIR is the root, and every kernel of the package uses the policy."""

from __future__ import annotations

import importlib
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import drivetrain
from drivetrain import _numba_cache as nc

PACKAGE = Path(drivetrain.__file__).resolve().parent


def _copy_package(dest: Path) -> Path:
    target = dest / "drivetrain"
    shutil.copytree(PACKAGE, target, ignore=shutil.ignore_patterns("__pycache__"))
    return target


def test_the_key_follows_the_content_of_every_kernel_file(tmp_path):
    copy = _copy_package(tmp_path)
    key = nc._hash_sources(copy)
    assert key == nc.source_key()  # same content elsewhere: same key
    kernel = copy / "simulation" / "_kernels.py"
    os.utime(kernel, (1_000_000_000, 1_000_000_000))  # new mtime only (a reinstall)
    assert nc._hash_sources(copy) == key
    kernel.write_text(kernel.read_text() + "\n# an edit\n")
    edited = nc._hash_sources(copy)
    assert edited != key
    # a kernel file another kernel may import from counts as well
    (copy / "engine" / "_kernels_shared.py").write_text("X = 1\n")
    assert nc._hash_sources(copy) not in (key, edited)


def test_a_non_kernel_file_leaves_the_key(tmp_path):
    copy = _copy_package(tmp_path)
    key = nc._hash_sources(copy)
    (copy / "report" / "study.py").write_text("# changed\n")
    assert nc._hash_sources(copy) == key


def test_the_folder_is_keyed_by_version_and_source(monkeypatch, tmp_path):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    numba_config = sys.modules.get("numba.core.config")
    if numba_config is not None:
        monkeypatch.setattr(numba_config, "CACHE_DIR", "")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    if sys.platform.startswith("linux"):
        assert nc.cache_root() == tmp_path / "xdg" / "drivetrain" / "numba"
    assert nc.cache_dir().name == f"{drivetrain.__version__}-{nc.source_key()[:16]}"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert nc.cache_dir().parent == tmp_path / "mine" / "drivetrain"


def test_every_kernel_module_uses_the_policy():
    """Each ``*_kernels*.py`` installs the locator before its decorators (else numba would cache
    in ``__pycache__`` with a per-file stamp)."""
    modules = sorted(PACKAGE.rglob(nc.KERNEL_PATTERN))
    assert len(modules) >= 3
    for path in modules:
        name = ".".join(("drivetrain", *path.relative_to(PACKAGE).with_suffix("").parts))
        module = importlib.import_module(name)
        cached = [obj for obj in vars(module).values()
                  if getattr(obj, "_cache", None) is not None and hasattr(obj, "py_func")
                  and obj.py_func.__module__ == name]
        assert cached, name
        for dispatcher in cached:
            locator = dispatcher._cache._impl.locator
            assert type(locator).__name__ == "DrivetrainCacheLocator", (name, dispatcher)
            assert Path(locator.get_cache_path()).parent == nc.cache_dir()
            assert locator.get_source_stamp() == nc.source_key()


def test_every_file_with_cached_kernels_is_a_kernel_file():
    """A module that compiles cached kernels but is not named ``*_kernels*.py`` would be left
    out of the key: an edit of it alone would load its stale machine code (the response's
    chain outputs were such a file)."""
    uses = re.compile(r"njit\(.*cache=True|_install_cache\(\)")
    kernel_files = set(PACKAGE.rglob(nc.KERNEL_PATTERN))
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name == "_numba_cache.py":
            continue
        if uses.search(path.read_text()):
            assert path in kernel_files, path


def test_every_kernel_file_installs_the_locator_before_its_first_decorator():
    """Read from the source: the check above passes for a module that forgot :func:`install` as
    soon as another kernel module imported before it installed the locator (import order), so
    each file must call it itself, above its first ``@njit``."""
    # a decorator, or an alias of one bound for use as a decorator (modal: _kernel = njit(...))
    decorator = re.compile(r"^@(?:numba\.|nb\.)?njit\b|^\w+ = (?:numba\.|nb\.)?njit\(",
                           re.MULTILINE)
    call = re.compile(r"^_install_cache\(\)", re.MULTILINE)
    for path in sorted(PACKAGE.rglob(nc.KERNEL_PATTERN)):
        text = path.read_text()
        first = decorator.search(text)
        installed = call.search(text)
        assert first is not None, path
        assert installed is not None and installed.start() < first.start(), path
        assert "from drivetrain._numba_cache import install as _install_cache" in text, path


_PROBE = """
import sys
from drivetrain.simulation import _kernels as k
import numpy as np
k.next_knot(0.1, np.array([0.0, 0.5, 1.0]), 0.0)
print(k.next_knot.stats.cache_hits.get(k.next_knot.signatures[0], 0), k.__file__)
"""


def _probe(src: Path, cache: Path) -> tuple[int, str]:
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": str(cache)}
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True,
                         check=True, cwd=src)
    hits, where = out.stdout.split()
    return int(hits), where


@pytest.mark.slow
def test_a_reinstall_finds_the_cache_and_an_edit_recompiles(tmp_path):
    cache = tmp_path / "numba-cache"
    first = _copy_package(tmp_path / "install-1")
    hits, where = _probe(first.parent, cache)
    assert hits == 0 and where.startswith(str(first))  # compiled, in the copy
    assert list((cache / "drivetrain").glob("*/simulation/_kernels.next_knot-*.nbi"))
    second = _copy_package(tmp_path / "install-2")  # same source, new place, new mtimes
    assert _probe(second.parent, cache)[0] == 1  # loaded from the cache
    kernel = second / "simulation" / "_kernels.py"
    kernel.write_text(kernel.read_text() + "\n# edited\n")
    assert _probe(second.parent, cache)[0] == 0  # never the stale one
    assert len(list((cache / "drivetrain").iterdir())) == 2


def test_the_policy_leaves_other_numba_code_alone():
    """Functions outside the package get numba's own locators (``__pycache__`` beside them)."""
    from numba.core import caching

    from drivetrain.simulation import _kernels  # noqa: F401  (installs the locator)

    def user_function(x):
        return x + 1

    classes = caching.CacheImpl._locator_classes
    ours = classes[0]
    assert ours.__name__ == "DrivetrainCacheLocator"
    assert ours.from_function(user_function, __file__) is None  # this test file is not ours
    # numba's own in-tree locator (named _InTreeCacheLocator before numba 0.61)
    in_tree = getattr(caching, "InTreeCacheLocator", None) or caching._InTreeCacheLocator
    assert in_tree in classes and classes.count(ours) == 1
    nc.install()  # idempotent
    assert caching.CacheImpl._locator_classes.count(ours) == 1


def test_prune_deletes_only_old_cache_folders_of_other_sources(tmp_path):
    from drivetrain._numba_cache import MAX_AGE_DAYS, prune

    now = 1.0e9
    day = 86400.0
    keep = tmp_path / "0.1.0-0123456789abcdef"
    old = tmp_path / "0.1.0-fedcba9876543210"       # unused for 31 days: deleted
    recent = tmp_path / "0.0.9-aaaaaaaaaaaaaaaa"    # used yesterday: kept
    stamped = tmp_path / "0.1.0-bbbbbbbbbbbbbbbb"   # old folder, fresh .last-used: kept
    foreign = tmp_path / "my-notes"                  # not a cache folder name: never touched
    for folder in (old, recent, stamped, foreign):
        (folder / "simulation").mkdir(parents=True)
        (folder / "simulation" / "k.nbi").write_bytes(b"x")
    ages = {old: 31 * day, recent: 1 * day, stamped: 40 * day, foreign: 400 * day}
    for folder, age in ages.items():
        os.utime(folder, (now - age, now - age))
    (stamped / ".last-used").touch()
    os.utime(stamped / ".last-used", (now - day, now - day))
    assert MAX_AGE_DAYS == 30.0
    removed = prune(tmp_path, keep, now=now)
    assert removed == [old] and not old.exists()
    assert recent.exists() and stamped.exists() and foreign.exists()
    assert (keep / ".last-used").exists()  # this process marks its own folder as used
    # a root that cannot hold folders is no error: a cache is optional
    blocked = tmp_path / "a-file"
    blocked.write_text("not a folder")
    assert prune(blocked, blocked / "0.1.0-0123456789abcdef", now=now) == []
