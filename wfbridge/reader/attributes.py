"""The attribute statements' values: one small validator per keyword.

``VALIDATORS[keyword](reader, statement)`` checks a statement's arguments and
returns its typed values (names and keywords as str, numbers as int or float), or
reports the problem through ``reader.fail`` (which abandons the statement). The
argument counts come from :data:`wfbridge.keywords.KEYWORDS`.
"""

from __future__ import annotations

from collections.abc import Callable

from ..diagnostics import Code
from ..freeform.basis import CSTYPES
from ..keywords import ATTRIBUTE_KEYWORDS, KEYWORDS, ON_OFF_KEYWORDS
from ..lexer import Statement
from .base import ReaderBase

Validator = Callable[[ReaderBase, Statement], tuple]

_TECHNIQUES = {
    "ctech": {"cparm": 1, "cspace": 1, "curv": 2},
    "stech": {"cparma": 2, "cparmb": 1, "cspace": 1, "curv": 2},
}


def _arity(r: ReaderBase, st: Statement) -> None:
    row = KEYWORDS[st.keyword]
    if row.min_args or row.max_args is not None:
        r._nargs(st, row.min_args, row.max_args)


def _cstype(r: ReaderBase, st: Statement) -> tuple:
    args = st.args
    _arity(r, st)
    if len(args) == 2 and args[0] != "rat":
        r.fail(Code.BAD_ARGUMENT, f"cstype: expected 'rat', not {args[0]!r}", st, 0)
    if args[-1] not in CSTYPES:
        r.fail(Code.BAD_ARGUMENT, f"cstype: unknown type {args[-1]!r} (one of "
               f"{', '.join(sorted(CSTYPES))})", st, len(args) - 1)
    return tuple(args)


def _deg(r: ReaderBase, st: Statement) -> tuple:
    _arity(r, st)
    return tuple(r._int(st, i) for i in range(len(st.args)))


def _bmat(r: ReaderBase, st: Statement) -> tuple:
    _arity(r, st)
    if st.args[0] not in ("u", "v"):
        r.fail(Code.BAD_ARGUMENT, f"bmat: direction must be u or v, not {st.args[0]!r}",
               st, 0)
    return (st.args[0], *(r._float(st, i) for i in range(1, len(st.args))))


def _step(r: ReaderBase, st: Statement) -> tuple:
    _arity(r, st)
    return tuple(r._number(st, i) for i in range(len(st.args)))


def _names(r: ReaderBase, st: Statement) -> tuple:
    """g, o (any number of names); usemtl, usemap, mtllib, maplib, shadow_obj,
    trace_obj (at least one)."""
    _arity(r, st)
    return tuple(st.args)


def _s(r: ReaderBase, st: Statement) -> tuple:
    _arity(r, st)
    return ("off",) if st.args[0] == "off" else (r._int(st, 0),)


def _mg(r: ReaderBase, st: Statement) -> tuple:
    args = st.args
    _arity(r, st)
    if args[0] == "off":
        return ("off",)
    n = r._int(st, 0)
    if n == 0:
        return (0,) if len(args) == 1 else (0, r._float(st, 1))
    if len(args) < 2:
        r.fail(Code.ARG_COUNT, "mg needs a merge resolution after the group number", st, 0)
    res = r._float(st, 1)
    if res <= 0:
        r.fail(Code.BAD_ARGUMENT, f"mg: merge resolution must be > 0, not {res}", st, 1)
    return (n, res)


def _on_off(r: ReaderBase, st: Statement) -> tuple:
    _arity(r, st)
    if st.args[0] not in ("on", "off"):
        r.fail(Code.BAD_ARGUMENT, f"{st.keyword} takes on or off, not {st.args[0]!r}", st, 0)
    return (st.args[0],)


def _lod(r: ReaderBase, st: Statement) -> tuple:
    _arity(r, st)
    lod = r._int(st, 0)
    if not 0 <= lod <= 100:
        r.fail(Code.BAD_ARGUMENT, f"lod must be 0..100, not {lod}", st, 0)
    return (lod,)


def _technique(r: ReaderBase, st: Statement) -> tuple:
    table = _TECHNIQUES[st.keyword]
    _arity(r, st)
    name = st.args[0]
    if name not in table:
        r.fail(Code.BAD_ARGUMENT, f"{st.keyword}: unknown technique {name!r} (one of "
               f"{', '.join(table)})", st, 0)
    r._nargs(st, table[name] + 1, table[name] + 1)
    vals = [r._float(st, i) for i in range(1, len(st.args))]
    for i, x in enumerate(vals):
        if x < 0:
            r.fail(Code.BAD_ARGUMENT, f"{st.keyword} {name}: {x} must not be negative",
                   st, i + 1)
    return (name, *vals)


def _res(r: ReaderBase, st: Statement) -> tuple:
    _arity(r, st)
    u, v = r._int(st, 0), r._int(st, 1)
    for i, x in enumerate((u, v)):
        if not 3 <= x <= 120:
            r.warning(Code.BAD_ARGUMENT, f"res: {x} segments is outside 3..120", st, i)
    return (u, v)


VALIDATORS: dict[str, Validator] = {
    "cstype": _cstype, "deg": _deg, "bmat": _bmat, "step": _step,
    "g": _names, "s": _s, "mg": _mg, "o": _names,
    **{k: _on_off for k in ON_OFF_KEYWORDS},
    "lod": _lod,
    **{k: _names for k in ("usemtl", "usemap", "shadow_obj", "trace_obj", "mtllib",
                           "maplib")},
    "ctech": _technique, "stech": _technique,
    "res": _res,
}
assert set(VALIDATORS) == set(ATTRIBUTE_KEYWORDS)


def attribute_values(r: ReaderBase, st: Statement) -> tuple:
    """The typed values of an attribute statement (or ``r.fail``)."""
    return VALIDATORS[st.keyword](r, st)
