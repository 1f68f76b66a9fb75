"""State in force while a file is read or a document is built.

:class:`State` is grouping, display and render state (``g``, ``s``, ``usemtl`` ...),
:class:`FreeformAttrs` the free-form attributes (``cstype``, ``deg``, ``bmat``,
``step``). :func:`apply_attribute` is the one rule for how an attribute statement
changes them: the reader, :meth:`Document.set` and the upgrade pass all use it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Protocol

from ..keywords import NAME_LIST_KEYWORDS, ON_OFF_KEYWORDS, words


@dataclass(frozen=True, slots=True)
class State:
    """Grouping, display and render state an element was read in.

    Attributes:
        groups: group names (``g``), ``("default",)`` until set.
        smoothing: smoothing group number (``s``), 0 when off.
        merge_group: merging group number (``mg``), 0 when off.
        merge_resolution: the merge resolution of ``mg``.
        object: object name (``o``).
        material: material name (``usemtl``).
        texture_map: texture map name (``usemap``), None when off.
        lod: level of detail (``lod``), 0 = all.
        bevel, c_interp, d_interp: the interpolation flags.
        ctech, stech: approximation technique as a tuple (``("cparm", 1.0)``).
        mtllib, maplib: the libraries in force.
        res: 2.11 ``res`` (useg, vseg) in force, for the upgrade.
    """

    groups: tuple[str, ...] = ("default",)
    smoothing: int = 0
    merge_group: int = 0
    merge_resolution: float = 0.0
    object: str | None = None
    material: str | None = None
    texture_map: str | None = None
    lod: int = 0
    bevel: bool = False
    c_interp: bool = False
    d_interp: bool = False
    ctech: tuple | None = None
    stech: tuple | None = None
    mtllib: tuple[str, ...] = ()
    maplib: tuple[str, ...] = ()
    res: tuple[int, int] | None = None


DEFAULT_STATE = State()


@dataclass(frozen=True, slots=True)
class FreeformAttrs:
    """Free-form attribute state (``cstype``, ``deg``, ``bmat``, ``step``)."""

    cstype: str | None = None
    rational: bool = False
    degree: tuple[int, ...] | None = None
    bmat_u: tuple[float, ...] | None = None
    bmat_v: tuple[float, ...] | None = None
    step: tuple[float, ...] | None = None


class AttributeLike(Protocol):
    """What :func:`apply_attribute` reads of an attribute statement."""

    keyword: str
    values: tuple[Any, ...]


# -- the free-form attributes: each returns the new FreeformAttrs


def _cstype(attrs: FreeformAttrs, vals: tuple) -> FreeformAttrs:
    return replace(attrs, cstype=vals[-1], rational=len(vals) == 2)


def _deg(attrs: FreeformAttrs, vals: tuple) -> FreeformAttrs:
    return replace(attrs, degree=tuple(int(x) for x in vals))


def _bmat(attrs: FreeformAttrs, vals: tuple) -> FreeformAttrs:
    data = tuple(float(x) for x in vals[1:])
    return replace(attrs, bmat_u=data) if vals[0] == "u" else replace(attrs, bmat_v=data)


def _step(attrs: FreeformAttrs, vals: tuple) -> FreeformAttrs:
    return replace(attrs, step=tuple(vals))


_FREEFORM: dict[str, Callable[[FreeformAttrs, tuple], FreeformAttrs]] = {
    "cstype": _cstype, "deg": _deg, "bmat": _bmat, "step": _step,
}


# -- the state attributes: each returns the new State


def _mg(state: State, vals: tuple) -> State:
    if vals[0] == "off" or int(vals[0]) == 0:
        return replace(state, merge_group=0, merge_resolution=0.0)
    res = float(vals[1]) if len(vals) > 1 else 0.0
    return replace(state, merge_group=int(vals[0]), merge_resolution=res)


def _usemap(state: State, vals: tuple) -> State:
    name = " ".join(vals)
    return replace(state, texture_map=None if name in ("", "off") else name)


def _on_off(field: str) -> Callable[[State, tuple], State]:
    def apply(state: State, vals: tuple) -> State:
        value = vals[0] in ("on", True)
        if field == "bevel":
            return replace(state, bevel=value)
        if field == "c_interp":
            return replace(state, c_interp=value)
        return replace(state, d_interp=value)

    return apply


_STATE: dict[str, Callable[[State, tuple], State]] = {
    "g": lambda s, v: replace(s, groups=tuple(v) if v else ("default",)),
    "s": lambda s, v: replace(s, smoothing=0 if v[0] == "off" else int(v[0])),
    "mg": _mg,
    "o": lambda s, v: replace(s, object=" ".join(v) if v else None),
    **{k: _on_off(k) for k in ON_OFF_KEYWORDS},
    "lod": lambda s, v: replace(s, lod=int(v[0])),
    "usemtl": lambda s, v: replace(s, material=" ".join(v) if v else None),
    "usemap": _usemap,
    "mtllib": lambda s, v: replace(s, mtllib=tuple(v)),
    "maplib": lambda s, v: replace(s, maplib=tuple(v)),
    "ctech": lambda s, v: replace(s, ctech=tuple(v)),
    "stech": lambda s, v: replace(s, stech=tuple(v)),
    "res": lambda s, v: replace(s, res=(int(v[0]), int(v[1]))),
    # shadow_obj, trace_obj: document-level (see Document.shadow_obj), no state
}


def apply_attribute(attr: AttributeLike, state: State, attrs: FreeformAttrs
                    ) -> tuple[State, FreeformAttrs]:
    """The state after an attribute statement (values already typed and valid)."""
    ff = _FREEFORM.get(attr.keyword)
    if ff is not None:
        return state, ff(attrs, attr.values)
    st = _STATE.get(attr.keyword)
    if st is not None:
        return st(state, attr.values), attrs
    return state, attrs


def attribute_tokens(keyword: str, values: tuple) -> tuple:
    """Attribute values as the tokens they are written as (names split at white space).

    A name in a list (``g``, ``mtllib``, ``maplib``) cannot hold white space in OBJ,
    and no value may hold ``#`` or a line break: those raise ValueError.
    """
    out: list = []
    for v in values:
        if isinstance(v, bool):  # bevel/c_interp/d_interp take on|off
            out.append("on" if v else "off")
        elif isinstance(v, str):
            if "#" in v or "\n" in v or "\r" in v or v.endswith("\\"):
                raise ValueError(f"{keyword}: {v!r} cannot be written in OBJ ('#', line "
                                 "breaks and a final '\\' are not allowed)")
            parts = words(v)
            if len(parts) != 1 and keyword in NAME_LIST_KEYWORDS:
                raise ValueError(f"{keyword}: the name {v!r} cannot hold white space in OBJ")
            out.extend(parts)
        else:
            out.append(v)
    return tuple(out)


_tokens = attribute_tokens  # the old private name


def copy_state(state: State, **changes) -> State:
    return replace(state, **changes)
