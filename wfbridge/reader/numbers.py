"""Number and reference syntax, shared by the general reader and the Python scanner.

OBJ numbers are ASCII decimal (``float()`` alone would also take ``nan``, ``inf``,
underscores and non-ASCII digits, which the format does not allow). References are
ASCII integers, negative ones relative to the count at their line.
"""

from __future__ import annotations

import re

# unambiguous (each digit has one place in a match): "[0-9]+\.?[0-9]*" can split a run
# of digits in n ways, and a 5,000-digit token that fails made the regex backtrack for
# seconds (the pure-Python scanner matched whole lines with it: 18 s for a 10 KB file)
NUMBER_PATTERN = r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
INT_PATTERN = r"[+-]?[0-9]+"

_NUMBER = re.compile(NUMBER_PATTERN + r"\Z")
_INT = re.compile(INT_PATTERN + r"\Z")
NUMBER = _NUMBER
INT = _INT
INF = float("inf")


def parse_int(tok: str) -> int | None:
    """The value of an OBJ integer token, or None when Python would refuse it (more
    digits than ``sys.get_int_max_str_digits()``; leading zeros do not count)."""
    sign = "-" if tok[:1] == "-" else ""
    digits = tok.lstrip("+-").lstrip("0") or "0"
    try:
        return int(sign + digits)
    except ValueError:
        return None


def show(tok: str, width: int = 40) -> str:
    """A token as messages quote it: repr, cut to ``width`` characters with its length."""
    if len(tok) <= width:
        return repr(tok)
    return repr(tok[:width]) + f"... ({len(tok)} characters)"


def is_number(tok: str) -> bool:
    """``tok`` is an OBJ number (ASCII decimal, optional exponent)."""
    return _NUMBER.match(tok) is not None


def is_int(tok: str) -> bool:
    """``tok`` is an OBJ integer (ASCII digits, optional sign)."""
    return _INT.match(tok) is not None
