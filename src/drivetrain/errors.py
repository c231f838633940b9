"""Exceptions of the package.

Every error raised on bad user input names where the input came from (file, key), the offending
value, what was expected (unit, range) and why it was rejected, so that a user can fix the file
without reading the code.
"""

from __future__ import annotations

from pathlib import Path


class DrivetrainError(Exception):
    """Base class of all errors raised by :mod:`drivetrain`."""


class ParameterError(DrivetrainError, ValueError):
    """A parameter (file entry or API argument) is missing, malformed or out of range.

    Parameters
    ----------
    reason
        Why the value is wrong, e.g. ``"must be positive"``.
    source
        The file (or other origin) the value came from; ``None`` for API arguments.
    key
        Dotted path of the entry inside the source, e.g. ``"inertias.j3.value"``.
    value
        The offending value as given by the user.
    expected
        What was expected: a unit (``"kg*m^2"``), a type or a range.
    """

    def __init__(
        self,
        reason: str,
        *,
        source: str | Path | None = None,
        key: str | None = None,
        value: object = None,
        expected: str | None = None,
    ) -> None:
        self.reason = reason
        self.source = None if source is None else str(source)
        self.key = key
        self.value = value
        self.expected = expected
        super().__init__(self._compose())

    def _compose(self) -> str:
        parts = [f"{self.source}: "] if self.source else []
        if self.key is not None:
            parts.append(f"key '{self.key}'")
            if self.value is not None:
                parts.append(f" = {plain(self.value)!r}")
            parts.append(": ")
        parts.append(self.reason)
        if self.expected is not None:
            parts.append(f" (expected {self.expected})")
        return "".join(parts)


def plain(value: object) -> object:
    """``value`` with numpy scalars turned into Python numbers (also inside tuples and lists), so
    that a message shows ``2.5``, not ``np.float64(2.5)``."""
    if isinstance(value, tuple | list):
        return type(value)(plain(v) for v in value)
    if type(value).__module__ == "numpy" and hasattr(value, "item"):
        try:
            return value.item()
        except (TypeError, ValueError):
            return value
    return value


class PrecisionError(DrivetrainError, ArithmeticError):
    """A result would be lost in round-off: the problem is too ill-conditioned for double
    precision (e.g. stiffnesses or inertias many decades apart). Raised instead of returning
    numbers that look exact but are not (such as eigenfrequencies of 0.0 Hz)."""


class ModificationError(DrivetrainError, ValueError):
    """A modification expression such as ``"c2*=0.5, c7*=2, c8=c7"`` is malformed or names an
    unknown parameter."""


class SimulationError(DrivetrainError, RuntimeError):
    """A time simulation failed (diverged, non-finite state); the message says when and where."""


class ResultFileError(ParameterError):
    """A result file cannot be read back: it is no saved drivetrain result, it names a class or
    a type that a result file may not contain (result files are data: nothing they name is
    imported or run), or it lacks what its result class holds.

    Parameters
    ----------
    reason, source, key, value, expected
        As for :class:`ParameterError`: ``source`` the file, ``key`` its attribute.
    tag
        The type or class name read from the file that was refused, if any.
    """

    def __init__(
        self,
        reason: str,
        *,
        source: str | Path | None = None,
        key: str | None = None,
        value: object = None,
        expected: str | None = None,
        tag: str | None = None,
    ) -> None:
        self.tag = tag
        super().__init__(reason, source=source, key=key, value=value, expected=expected)

    def located(self, source: str | Path, key: str | None = None) -> ResultFileError:
        """The same error, naming the file (and the attribute, if not named yet)."""
        return ResultFileError(self.reason, source=source,
                               key=self.key if self.key is not None else key,
                               value=self.value, expected=self.expected, tag=self.tag)
