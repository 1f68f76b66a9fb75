"""Number and reference syntax, shared by the general reader and the Python scanner.

OBJ numbers are ASCII decimal (``float()`` alone would also take ``nan``, ``inf``,
underscores and non-ASCII digits, which the format does not allow). References are
ASCII integers, negative ones relative to the count at their line.
"""

from __future__ import annotations

import re

NUMBER_PATTERN = r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
INT_PATTERN = r"[+-]?[0-9]+"

_NUMBER = re.compile(NUMBER_PATTERN + r"\Z")
_INT = re.compile(INT_PATTERN + r"\Z")
NUMBER = _NUMBER
INT = _INT
INF = float("inf")


def is_number(tok: str) -> bool:
    """``tok`` is an OBJ number (ASCII decimal, optional exponent)."""
    return _NUMBER.match(tok) is not None


def is_int(tok: str) -> bool:
    """``tok`` is an OBJ integer (ASCII digits, optional sign)."""
    return _INT.match(tok) is not None
