"""Names for legends and tables that numerics and plotting share (a leaf: imports nothing)."""

from __future__ import annotations

__all__ = ["order_name"]


def order_name(order: float) -> str:
    """Ordinal name of an engine order.

    Parameters
    ----------
    order
        Engine order [1] (multiple of the crank speed).

    Returns
    -------
    str
        ``3.0`` -> ``"3rd"``, ``1.5`` -> ``"1.5th"``, ``1`` -> ``"1st"``.

    Examples
    --------
    >>> [order_name(o) for o in (1, 1.5, 2, 3, 12)]
    ['1st', '1.5th', '2nd', '3rd', '12th']
    """
    if float(order).is_integer():
        k = int(order)
        suffix = {1: "st", 2: "nd", 3: "rd"}.get(k % 10 if k % 100 not in (11, 12, 13) else 0,
                                                  "th")
        return f"{k}{suffix}"
    return f"{order:g}th"
