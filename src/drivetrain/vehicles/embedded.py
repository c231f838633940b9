"""A vehicle as a result was computed with: its values, and the file they came from with its hash.

A result that names its vehicle by path (a sweep: ``vehicle = "my-car.toml"`` in its spec) keeps
an :class:`EmbeddedVehicle` in its file, so that it is read back with the values it was computed
with: the file may have moved since (the result still loads) or been edited (the result still
uses the values it was computed with, and :meth:`EmbeddedVehicle.checked` warns with a
:class:`VehicleFileWarning` that names the path and both hashes).
"""

from __future__ import annotations

import hashlib
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from drivetrain.stored import stored_type

if TYPE_CHECKING:
    from drivetrain.vehicles.vehicle import Vehicle

__all__ = ["EmbeddedVehicle", "VehicleFileWarning", "file_sha256"]


class VehicleFileWarning(UserWarning):
    """The vehicle file a result names differs from the one the result was computed with."""


def file_sha256(path: str | Path) -> str | None:
    """SHA-256 (hex) of a file's bytes, ``None`` if it cannot be read.

    Parameters
    ----------
    path
        The file.

    Returns
    -------
    str or None
        64 hex digits, or ``None`` for a missing or unreadable file.
    """
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


@stored_type
@dataclass(frozen=True)
class EmbeddedVehicle:
    """The vehicle a result was computed with.

    Attributes
    ----------
    vehicle
        Its values (the whole parameter set, as loaded; modifications are applied after).
    path
        Absolute path of the file it was read from, ``None`` if it came from no file.
    sha256
        SHA-256 of that file's bytes when it was read, ``None`` if unknown.
    """

    vehicle: Vehicle
    path: str | None = None
    sha256: str | None = None

    @classmethod
    def of(cls, vehicle: Vehicle) -> EmbeddedVehicle:
        """Record ``vehicle`` with the hash of its file now (call it right after loading).

        Parameters
        ----------
        vehicle
            A loaded vehicle (its :attr:`~drivetrain.vehicles.Vehicle.path` is the file).

        Returns
        -------
        EmbeddedVehicle
            The vehicle, the absolute path of its file and the file's SHA-256.
        """
        if vehicle.path is None:
            return cls(vehicle)
        path = Path(vehicle.path).absolute()
        return cls(vehicle, str(path), file_sha256(path))

    def checked(self) -> Vehicle:
        """The embedded vehicle, warning if the file at :attr:`path` now differs.

        A file that is gone (moved, or read on another machine) is no reason to warn: the
        values are in the result.

        Returns
        -------
        Vehicle
            :attr:`vehicle`, always (the values the result was computed with).

        Warns
        -----
        VehicleFileWarning
            If the file at :attr:`path` exists and its SHA-256 is not :attr:`sha256`.
        """
        if self.path is not None and self.sha256 is not None:
            now = file_sha256(self.path)
            if now is not None and now != self.sha256:
                warnings.warn(
                    f"{self.path}: the vehicle file changed since the result was computed "
                    f"(SHA-256 {self.sha256[:12]}... then, {now[:12]}... now); the result uses "
                    "the vehicle it was computed with, stored in the result file",
                    VehicleFileWarning, stacklevel=3)
        return self.vehicle
