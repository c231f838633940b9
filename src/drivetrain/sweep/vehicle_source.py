"""The vehicle of a sweep as content: what travels to the workers and what a store is keyed by.

A sweep names its vehicle by built-in name or by path. The path is read once, in the process
that starts the sweep (relative to its current folder); from then on the vehicle is its TOML
text and the SHA-256 of the file's bytes. Workers (local or on a Dask cluster, whose current
folder may be anywhere) build the vehicle from that text, never from the path, and the digest
of a resumable store covers the hash, so that a vehicle file edited between two runs is noticed.

A built-in vehicle travels by name (workers have the package installed); its hash (of the
packaged file) is checked on the worker, so that workers with another version of the package
are refused instead of computing with other numbers.
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from drivetrain.errors import ParameterError

if TYPE_CHECKING:
    from drivetrain.vehicles import Vehicle

__all__ = ["VehicleSource"]


@dataclass(frozen=True)
class VehicleSource:
    """A sweep's vehicle: ``name`` as written in the spec, ``sha256`` of the file's bytes and
    (for a file) its ``text``; ``None`` for a built-in vehicle."""

    name: str
    sha256: str
    text: str | None = None

    @classmethod
    def read(cls, name: str) -> VehicleSource:
        """Read the vehicle ``name`` (built-in name or path, relative to the current folder)."""
        from drivetrain import __version__
        from drivetrain.vehicles.loader import REGISTRY

        found = REGISTRY.resolve(name)
        if isinstance(found, str):  # built in
            path = REGISTRY.data_files().get(found) or REGISTRY.files().get(found)
            raw = path.read_bytes() if path is not None else f"{found}:{__version__}".encode()
            return cls(name, hashlib.sha256(raw).hexdigest())
        try:
            raw = Path(found).read_bytes()
        except OSError as exc:
            raise ParameterError(f"cannot read the vehicle file: {exc.strerror}",
                                 key="vehicle", value=name) from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise ParameterError("the vehicle file is not UTF-8 text", key="vehicle",
                                 value=name) from None
        return cls(name, hashlib.sha256(raw).hexdigest(), text)

    def load(self) -> Vehicle:
        """The vehicle, from the text (a file) or by name (built in, hash checked)."""
        if self.text is None:
            from drivetrain.vehicles import load_vehicle

            here = VehicleSource.read(self.name)
            if here.sha256 != self.sha256:
                raise ParameterError(
                    "the built-in vehicle differs from the one the sweep was started with "
                    "(another version of drivetrain here: install the same version everywhere)",
                    key="vehicle", value=self.name)
            return load_vehicle(self.name)
        import tomllib

        from drivetrain.vehicles.loader import vehicle_from_dict

        if hashlib.sha256(self.text.encode("utf-8")).hexdigest() != self.sha256:
            raise ParameterError("the vehicle content does not match its hash", key="vehicle",
                                 value=self.name)
        try:
            data = tomllib.loads(self.text)
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"not valid TOML: {exc}", source=self.name) from None
        return vehicle_from_dict(data, source=self.name)

    def to_json(self) -> dict[str, Any]:
        """Plain data (a task argument, a store attribute)."""
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> VehicleSource:
        return cls(str(data["name"]), str(data["sha256"]),
                   None if data.get("text") is None else str(data["text"]))
