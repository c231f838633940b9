"""CI's lowest-version run installs exactly the lower bounds of pyproject.toml.

``.ci/run`` runs ``pytest -m "not slow"`` a second time with ``pip install -c
.ci/constraints-lowest.txt``; the file pins every ``>=`` bound of the dependencies and of the
``dev`` extra to that very version, so raising a bound without the constraint (or the other way
round) fails here, not silently in CI."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
REQUIREMENT = re.compile(r"^([A-Za-z0-9_.-]+)(\[[^\]]*\])?\s*>=\s*([0-9][0-9A-Za-z.]*)")


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _lower_bounds() -> dict[str, str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    bounds = {}
    for spec in [*project["dependencies"], *project["optional-dependencies"]["dev"]]:
        match = REQUIREMENT.match(spec)
        assert match, f"pyproject.toml: {spec!r} has no lower bound"
        bounds[_canonical(match.group(1))] = match.group(3)
    return bounds


def _constraints() -> dict[str, str]:
    pins = {}
    for line in (ROOT / ".ci" / "constraints-lowest.txt").read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, _, version = line.partition("==")
            assert version, f"constraints-lowest.txt: {line!r} is not a pin"
            pins[_canonical(name)] = version.strip()
    return pins


def _same(bound: str, pin: str) -> bool:
    """``1.26`` and ``1.26.0`` are one version."""
    a, b = bound.split("."), pin.split(".")
    n = max(len(a), len(b))
    return a + ["0"] * (n - len(a)) == b + ["0"] * (n - len(b))


def test_every_lower_bound_is_pinned_in_the_lowest_constraints():
    bounds, pins = _lower_bounds(), _constraints()
    missing = sorted(set(bounds) - set(pins))
    assert not missing, f"not in .ci/constraints-lowest.txt: {missing}"
    differ = {name: (bounds[name], pins[name]) for name in bounds
              if not _same(bounds[name], pins[name])}
    assert not differ, f"pyproject.toml bound vs constraint: {differ}"


def test_ci_runs_both_ends_and_fails_on_no_tests():
    script = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert 'pip install -e ".[dev]"' in script
    assert "-c .ci/constraints-lowest.txt" in script and '-m "not slow"' in script
    assert '"$rc" -eq 5' in script  # pytest's "no tests collected" is not a pass
