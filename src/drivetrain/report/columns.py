"""Column names of the report's tables: machine-friendly in CSV and JSON, human in HTML and
Markdown, and the number format of each column.

Convention (every table of every section, also those added later):

* CSV and JSON headers are ``snake_case`` identifiers with the unit as the last token:
  ``paper_hz``, ``speed_rpm``, ``shuffle_exact_hz``, ``amplitude_nm``, ``rise_time_s``,
  ``peak_to_peak_m_s2``; dimensionless quantities carry no unit token (``coefficient``,
  ``dlnf_dlnp``). A section may name its columns either way (``"mode 1 [Hz]"`` or
  ``"mode_1_hz"``); :func:`machine_name` gives the CSV name.
* The page shows words with the unit in brackets: ``paper [Hz]``, ``d ln f / d ln p``,
  ``error of eq. (19) [Hz]`` (:func:`human_header`, with :data:`HEADERS` where the words do not
  follow from the name).
* Numbers: every value of a column with the same number of significant digits (default 4,
  trailing zeros kept, so that ``2.500`` and ``17.09`` read as equally precise); published
  values as given (:func:`format_column`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

__all__ = [
    "HEADERS",
    "UNITS",
    "format_column",
    "format_number",
    "human_header",
    "is_numeric",
    "machine_name",
]

UNITS: dict[str, str] = {
    "hz": "Hz", "rpm": "rpm", "nm": "N*m", "s": "s", "ms": "ms", "m_s2": "m/s^2",
    "m_s3": "m/s^3", "pct": "%", "kg_m2": "kg*m^2", "nm_rad": "N*m/rad", "deg": "deg",
}
"""Unit token of a machine name -> the unit as shown."""

_SLUGS = {unit.lower(): token for token, unit in UNITS.items()} | {"n*m": "nm", "n m": "nm",
                                                                     "n m/rad": "nm_rad",
                                                                     "kg m^2": "kg_m2",
                                                                     "m/s²": "m_s2"}

HEADERS: dict[str, str] = {
    "dlnf_dlnp": "d ln f / d ln p",
    "first_order_hz": "eq. (19) estimate [Hz]",
    "first_order_error_hz": "error of eq. (19) [Hz]",
    "exact_hz": "exact re-solve [Hz]",
    "paper_hz": "paper [Hz]",
    "ours_hz": "ours [Hz]",
    "difference_hz": "ours - paper [Hz]",
    "paper_nm": "paper [N*m]",
    "ours_nm": "ours [N*m]",
    "all_wanted_exact": "all wanted (exact)",
    "first_order_agrees": "eq. (19) agrees",
    "lever_for": "lever for",
    "peak_to_peak_m_s2": "peak-to-peak [m/s^2]",
    "peak_to_peak_relative": "peak-to-peak / mean rise",
    "ours_most_sensitive": "ours: most sensitive",
    "paper_most_sensitive": "paper: most sensitive",
    "ours_values": "our coefficients",
    "operating": "between idle and max",
}
"""Machine name -> header, where the words do not follow from the name."""

_BRACKET = re.compile(r"^(.*?)\s*\[([^\]]+)\]\s*$")


def _slug(text: str) -> str:
    text = text.replace("eq.19", "first order").replace("eq. (19)", "first order")
    text = re.sub(r"[^0-9A-Za-z+]+", "_", text.strip())
    return text.strip("_").lower()


def machine_name(column: Any) -> str:
    """The CSV/JSON name of a column: ``"shuffle eq.19 [Hz]"`` -> ``"shuffle_first_order_hz"``,
    ``"stored as"`` -> ``"stored_as"``, ``"paper_hz"`` unchanged."""
    text = str(column)
    match = _BRACKET.match(text)
    if match is None:
        return _slug(text)
    name, unit = match.groups()
    token = _SLUGS.get(unit.strip().lower(), _slug(unit))
    return f"{_slug(name)}_{token}" if token and token != "1" else _slug(name)


def human_header(column: Any) -> str:
    """The header shown on the page: ``"paper_hz"`` -> ``"paper [Hz]"``,
    ``"cyclic_irregularity exact [Hz]"`` -> ``"cyclic irregularity exact [Hz]"``."""
    text = str(column)
    machine = machine_name(text)
    if machine in HEADERS:
        return HEADERS[machine]
    match = _BRACKET.match(text)
    if match is not None:
        name, unit = match.groups()
        unit = UNITS.get(_SLUGS.get(unit.strip().lower(), ""), unit)  # one style: "N*m"
    else:
        name, unit = text, ""
        for token in sorted(UNITS, key=len, reverse=True):
            if machine.endswith(f"_{token}"):
                name, unit = machine[: -len(token) - 1], UNITS[token]
                break
    name = name.replace("_", " ").replace("eq.19", "eq. (19)").strip()
    name = re.sub(r"\bfirst order\b", "eq. (19)", name) if match is None else name
    return f"{name} [{unit}]" if unit else name


def format_number(value: float, digits: int = 4) -> str:
    """``value`` with ``digits`` significant digits, trailing zeros kept; scientific notation
    outside 1e-4 <= |value| < 1e7. ``digits = 0``: the number as given (shortest form, for
    published values such as the paper's 17.1 Hz, which carry no more digits)."""
    if not math.isfinite(value):
        return "" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if digits <= 0:
        return f"{value:g}"
    if value == 0.0:
        return f"{0.0:.{digits - 1}f}"
    exponent = math.floor(math.log10(abs(value)))
    rounded = float(f"{value:.{digits - 1}e}")  # rounding may carry into the next decade
    if rounded != 0.0:
        exponent = math.floor(math.log10(abs(rounded)))
    if -4 <= exponent < 7:
        return f"{rounded:.{max(digits - 1 - exponent, 0)}f}"
    return f"{value:.{digits - 1}e}"


def format_column(values: Sequence[Any], digits: int = 4) -> list[str]:
    """Cell texts of one column: floats with ``digits`` significant digits each, integers as
    they are, booleans as yes/no, missing values empty, other values as text."""
    out = []
    for value in values:
        if value is None or value is pd.NA:
            out.append("")
        elif isinstance(value, bool | np.bool_):
            out.append("yes" if value else "no")
        elif isinstance(value, int | np.integer):
            out.append(str(int(value)))
        elif isinstance(value, float | np.floating):
            out.append(format_number(float(value), digits))
        else:
            out.append(str(value))
    return out


def is_numeric(values: Sequence[Any]) -> bool:
    """Whether a column is right aligned: numbers (booleans and text are left aligned)."""
    seen = False
    for value in values:
        if value is None or value is pd.NA or (isinstance(value, float) and math.isnan(value)):
            continue
        if isinstance(value, bool | np.bool_) or not isinstance(
                value, int | float | np.integer | np.floating):
            return False
        seen = True
    return seen
