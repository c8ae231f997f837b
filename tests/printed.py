"""Matching a computed value against a number printed in a reference table."""

from __future__ import annotations


def assert_printed(value: float, printed: str) -> None:
    """Assert value rounds to the printed decimal string (half a unit in the last place)."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    tol = 0.5 * 10.0 ** (-decimals) * (1.0 + 1e-9)
    assert abs(value - float(printed)) <= tol, f"{value!r} does not round to {printed}"
