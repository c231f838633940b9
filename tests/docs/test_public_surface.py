"""The public surface is declared once and checked everywhere it shows.

* every name of a package's ``__all__`` resolves, and to an object defined inside the package;
* a lazy package (:func:`drivetrain._exports.lazy_exports`) lists under ``TYPE_CHECKING`` exactly
  the names of its table, each imported from the module the table names (the static view type
  checkers and editors read must be the one the package serves);
* every public module (no underscore in its path) has a ``::: module`` entry on an API page,
  the command line's modules excepted (documented by ``--help``) and the engine's data scripts.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
PACKAGES = sorted(".".join(p.parent.relative_to(SRC).parts)
                  for p in (SRC / "drivetrain").rglob("__init__.py")
                  if not any(part.startswith("_") for part in p.parent.relative_to(SRC).parts))


def _module_names() -> list[str]:
    names = []
    for path in sorted((SRC / "drivetrain").rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if any(part.startswith("_") for part in parts):
            continue
        names.append(".".join(parts))
    return names


def _type_checking_imports(tree: ast.Module) -> dict[str, str]:
    """Name -> module of the ``from M import name`` statements under ``if TYPE_CHECKING:``."""
    found: dict[str, str] = {}
    for node in tree.body:
        if (isinstance(node, ast.If) and isinstance(node.test, ast.Name)
                and node.test.id == "TYPE_CHECKING"):
            for stmt in node.body:
                if isinstance(stmt, ast.ImportFrom) and stmt.module:
                    for alias in stmt.names:
                        found[alias.asname or alias.name] = stmt.module
    return found


def _lazy_table(package: str) -> dict[str, str] | None:
    """The table handed to ``lazy_exports`` (a dict literal, or a name bound to one)."""
    tree = ast.parse((SRC / Path(*package.split(".")) / "__init__.py").read_text())
    literals = {t.id: node.value for node in tree.body if isinstance(node, ast.Assign)
                for t in node.targets if isinstance(t, ast.Name)}
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                and node.func.id == "lazy_exports"):
            arg = node.args[1]
            if isinstance(arg, ast.Name):
                arg = literals[arg.id]
            return ast.literal_eval(arg)
    return None


@pytest.mark.parametrize("package", PACKAGES)
def test_every_exported_name_resolves_inside_the_package(package):
    module = importlib.import_module(package)
    assert hasattr(module, "__all__"), f"{package} declares no __all__"
    assert len(set(module.__all__)) == len(module.__all__)
    for name in module.__all__:
        value = getattr(module, name)
        owner = getattr(value, "__module__", None) if not inspect.ismodule(value) else None
        if owner is not None and (inspect.isclass(value) or inspect.isfunction(value)):
            assert owner.startswith("drivetrain"), f"{package}.{name} comes from {owner}"
    assert set(module.__all__) <= set(dir(module))


@pytest.mark.parametrize("package", [p for p in PACKAGES if _lazy_table(p) is not None])
def test_a_lazy_package_declares_each_name_once_and_types_see_the_same(package):
    table = _lazy_table(package)
    assert table
    tree = ast.parse((SRC / Path(*package.split(".")) / "__init__.py").read_text())
    static = _type_checking_imports(tree)
    assert set(static) == set(table), (
        f"{package}: TYPE_CHECKING imports {sorted(set(static) ^ set(table))} differ from the "
        "table of lazy_exports")
    for name, where in table.items():
        target = where if where.startswith("drivetrain") else f"{package}.{where}"
        assert static[name] == target, f"{package}.{name}: typed from {static[name]}, served " \
                                       f"from {target}"
        module = importlib.import_module(package)
        assert getattr(module, name) is getattr(importlib.import_module(target), name)


def test_unknown_names_raise_attribute_error():
    import drivetrain.simulation

    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        drivetrain.simulation.nope  # noqa: B018


def test_every_public_module_has_an_api_page():
    pages = "".join(p.read_text() for p in (ROOT / "docs" / "api").glob("*.md"))
    documented = set(re.findall(r"^::: ([\w.]+)", pages, re.M))
    exempt = re.compile(r"^drivetrain\.cli(\.|$)|^drivetrain\.engine\.data\.")
    missing = [m for m in _module_names() if m not in documented and not exempt.match(m)]
    assert missing == [], f"public modules without an API page: {missing}"
    stale = sorted(m for m in documented if m.startswith("drivetrain")
                   and m not in set(_module_names()))
    assert stale == [], f"API pages name modules that do not exist: {stale}"
