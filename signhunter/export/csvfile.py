"""Signs as CSV: every column, a header row, positions at full float64 precision.

A text cell that a spreadsheet would read as a formula (it starts with ``=``, ``+``, ``-``,
``@``, a tab or a carriage return: CSV injection, OWASP) is written with a leading ``'``, so
opening the file never runs ``=HYPERLINK(...)`` from a sign's label; numbers are untouched.
"""

from __future__ import annotations

import pandas as pd

FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def _defused(value):
    if isinstance(value, str) and value.startswith(FORMULA_STARTS):
        return "'" + value
    return value


def csv_text(signs: pd.DataFrame) -> str:
    """CSV of ``signs``; floats are written in their shortest round-trip form (not rounded);
    formula-like text is defused (module docstring)."""
    out = signs.copy()
    for col in out.columns:
        if out[col].dtype == object or pd.api.types.is_string_dtype(out[col]):
            out[col] = out[col].map(_defused)
    return out.to_csv(index=False, lineterminator="\n")
