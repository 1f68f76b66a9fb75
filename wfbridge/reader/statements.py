"""The statement handlers: vertices, polygons, attributes, free-form elements and
their bodies, ``con`` and the superseded 2.11 statements.

:data:`HANDLERS` maps each kind of :data:`wfbridge.keywords.KEYWORDS` to its handler;
``call``/``csh`` are in :mod:`wfbridge.reader.calls`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..audit import check_element
from ..diagnostics import Code, Severity
from ..keywords import (
    ATTRIBUTE,
    BODY,
    BODY_KEYWORDS,
    CALL,
    CONNECT,
    CSH,
    ELEMENT,
    ELEMENT_KEYWORDS,
    KEYWORDS,
    LEGACY,
    LOOP_KEYWORDS,
    POLYGON,
    VERTEX,
    VERTEX_ARITIES,
)
from ..lexer import Statement
from ..model import (
    Attribute,
    Connection,
    Curve,
    Curve2D,
    FreeformAttrs,
    FreeformElement,
    Loop,
    Parm,
    Piece,
    PolygonBlock,
    RawStatement,
    SpecialPoints,
    SupersededElement,
    Surface,
    VertexBlock,
    apply_attribute,
)
from .attributes import attribute_values
from .base import _Fail
from .calls import CallsMixin

_FREEFORM_ATTRIBUTES = frozenset({"cstype", "deg", "bmat", "step"})
# (keyword, values, their types, attributes before) -> attributes after
_ATTRS_AFTER: dict[tuple, FreeformAttrs] = {}

_ELEMENT_CLASSES: dict[str, type[FreeformElement]] = {
    "curv": Curve, "curv2": Curve2D, "surf": Surface,
}


class StatementsMixin(CallsMixin):
    """The per-statement handlers of :class:`~wfbridge.reader.Reader`."""

    # -- dispatch -------------------------------------------------------------------
    def _statement(self, st: Statement) -> None:
        kw = st.keyword
        if self._open is not None and kw not in BODY_KEYWORDS and kw not in ELEMENT_KEYWORDS:
            sev = Severity.ERROR if self.strict else Severity.WARNING
            self.emit(Code.INSIDE_BODY, sev, f"{kw} between {self._open.keyword} and its end "
                      "(results are unpredictable in the original software)", self._loc(st))
        row = KEYWORDS.get(kw)
        if row is None:
            if kw.startswith("#"):  # cannot happen: lexer strips comments
                return
            self.warning(Code.UNKNOWN_STATEMENT, f"unknown statement {kw!r} kept as it is", st)
            self._append(RawStatement(kw, st.text, self._loc(st)))
            return
        HANDLERS[row.kind](self, st)

    # vertex data ---------------------------------------------------------------------
    def _vertex(self, st: Statement) -> None:
        kind = st.keyword
        n = len(st.args)
        allowed = VERTEX_ARITIES[kind]
        values: list[float] = []
        bad = False
        try:
            if n not in allowed:
                self.fail(Code.ARG_COUNT, f"{kind} takes {' or '.join(map(str, allowed))} "
                          f"numbers, not {n}", st, min(n, 7) - 1 if n else -1)
            values = [self._float(st, i) for i in range(n)]
        except _Fail:
            bad = True
        idx = self._count[kind]
        if bad:
            # keep numbering: the vertex exists, its text is written back as it was
            self.doc.vertex_text[(kind, idx)] = st.rest()
            if self.doc.latin1_lines and (self._loc(st).path, st.line) in self.doc.latin1_lines:
                self.doc.latin1_vertices.add((kind, idx))
            values = []
            arity = 0
        else:
            arity = n
        row: tuple
        if kind == "v":
            if arity in (6, 7):
                xyz = values[:3]
                w = values[3] if arity == 7 else 1.0
                self._vcolor[idx] = tuple(values[-3:])  # type: ignore[assignment]
                row = (*xyz, w)
            elif arity == 4:
                row = tuple(values)
            elif arity == 3:
                row = (*values, 1.0)
            else:
                row = (np.nan, np.nan, np.nan, 1.0)
            if arity in (4, 7) and row[3] <= 0:
                self.warning(Code.WEIGHT_NONPOSITIVE, f"v weight {row[3]} is not positive", st,
                             3)
        elif kind == "vn":
            row = tuple(values) if arity == 3 else (np.nan, np.nan, np.nan)
        else:
            defaults = (np.nan, 0.0, 0.0) if kind == "vt" else (np.nan, 0.0, 1.0)
            row = tuple(values) + defaults[arity:]
            if kind == "vp" and arity == 3 and row[2] <= 0:
                self.warning(Code.WEIGHT_NONPOSITIVE, f"vp weight {row[2]} is not positive",
                             st, 2)
        self._vbuf[kind].append(row)
        self._arity[kind].append(arity)
        self._count[kind] = idx + 1
        self._extend_block(VertexBlock, kind, idx, st)

    def _extend_block(self, cls: type[VertexBlock | PolygonBlock], kind: str, idx: int,
                      st: Statement) -> None:
        target = self._open.body if self._open is not None else self._target
        last = target[-1] if target else None
        if isinstance(last, cls) and last.kind == kind and last.stop == idx:
            last.stop = idx + 1
        else:
            target.append(cls(kind, idx, idx + 1, self._loc(st)))

    # polygons ---------------------------------------------------------------------------
    def _polygon(self, st: Statement) -> None:
        kw = st.keyword
        short = "f" if kw in ("f", "fo") else kw
        lo = KEYWORDS[kw].min_args
        if len(st.args) < lo:
            self.fail(Code.ARG_COUNT, f"{kw} needs at least {lo} vertices, not {len(st.args)}",
                      st)
        max_parts = {"p": 1, "l": 2, "f": 3}[short]
        corners, _, _ = self._refs(st, 0, ("v", "v/vt", "v/vt/vn", "v//vn")[:max_parts + 1],
                                   max_parts)
        flat, sizes, states, lines = self._pbuf[short]
        flat.extend(corners.ravel().tolist())
        sizes.append(len(corners))
        states.append(self._sid())
        lines.append(st.line)
        idx = self._pcount[short]
        self._pcount[short] = idx + 1
        self._extend_block(PolygonBlock, kw, idx, st)
        if kw == "fo":
            self._superseded(st, "f")


    # attributes ---------------------------------------------------------------------------
    def _attribute(self, st: Statement) -> None:
        values = attribute_values(self, st)
        self._set_attribute(Attribute(st.keyword, values, self._loc(st)))
        if st.keyword == "res":
            self._superseded(st, "stech cparma")

    def _set_attribute(self, attr: Attribute) -> None:
        """The state after an attribute statement, and the statement as an item."""
        if self._quick and attr.keyword in _FREEFORM_ATTRIBUTES:
            # cstype/deg/bmat/step change the free-form attributes only, and files repeat
            # the same few: each new value is made once (the types are part of the key:
            # step 1 and step 1.0 are equal but are written back differently)
            values = attr.values
            key = (attr.keyword, values, tuple(map(type, values)), self._attrs)
            attrs = _ATTRS_AFTER.get(key)
            if attrs is None:
                self._state, attrs = apply_attribute(attr, self._state, self._attrs)
                if len(_ATTRS_AFTER) > 4096:
                    _ATTRS_AFTER.clear()
                _ATTRS_AFTER[key] = attrs
            self._attrs = attrs
        else:
            self._state, self._attrs = apply_attribute(attr, self._state, self._attrs)
        self._state_id = -1
        self._append(attr)


    # free-form elements ----------------------------------------------------------------
    def _element(self, st: Statement) -> None:
        kw = st.keyword
        if self._open is not None:
            self.error(Code.NESTED_ELEMENT, f"{kw} before the end of the {self._open.keyword} "
                       f"of line {self._open.location.line}", st)
            self._finish_open(st, fix=True)
        if kw == "curv2":
            self._ncurv2 += 1
        elif kw == "surf":
            self._nsurf += 1
        try:
            el = self._element_head(st)
        except _Fail:
            # kept as it was, with its number (con and trims count it), and its body read
            cls = _ELEMENT_CLASSES[kw]
            el = cls(self._attrs, np.zeros(0, dtype=np.int64), [], self._state, self._loc(st),
                     closed=False, raw=st.text)
        self._append(el)
        self._open = el

    def _element_head(self, st: Statement) -> FreeformElement:
        kw = st.keyword
        self._nargs(st, KEYWORDS[kw].min_args)
        if kw == "curv":
            u0, u1 = self._float(st, 0), self._float(st, 1)
            cv, _, _ = self._refs(st, 2, ("v",), 1)
            el: FreeformElement = Curve(self._attrs, cv[:, 0].copy(), [], self._state,
                                        self._loc(st), closed=False, range=(u0, u1))
        elif kw == "curv2":
            cv = self._vp_refs(st, 0)
            el = Curve2D(self._attrs, cv, [], self._state, self._loc(st), closed=False)
        else:
            rng = tuple(self._float(st, i) for i in range(4))
            corners, has_t, has_n = self._refs(st, 4, ("v", "v/vt", "v/vt/vn", "v//vn"), 3)
            el = Surface(self._attrs, corners[:, 0].copy(), [], self._state, self._loc(st),
                         closed=False, range=rng,  # type: ignore[arg-type]
                         cvt=corners[:, 1].copy() if has_t else None,
                         cvn=corners[:, 2].copy() if has_n else None)
        if self._attrs.cstype == "cardinal" and self._attrs.degree and any(
                d != 3 for d in self._attrs.degree):
            self.emit(Code.CARDINAL_DEGREE, Severity.WARNING, "cardinal is always cubic; the "
                      f"deg {' '.join(map(str, self._attrs.degree))} in force is ignored",
                      self._loc(st))
        return el


    def _finish_open(self, st: Statement | None, fix: bool = False) -> None:
        el = self._open
        if el is None:
            return
        self._open = None
        if st is None:
            self.emit(Code.MISSING_END, Severity.ERROR, f"{el.keyword} of line "
                      f"{el.location.line} has no end before the end of the file",
                      el.location)

    def _check(self, el: FreeformElement) -> None:
        """Check an element when its end is read (strict: in file order; docs/reference.md)."""
        if not self.run_audit:
            return
        # with remember, an element alike one checked before gets its remembered result
        self._checked[id(el)] = check_element(el, self.doc, self.report, self._count,
                                              strict=self.strict, tol=self.tol,
                                              limits=self.limits, remember=self._quick,
                                              references_known=el is self._refs_in_range)

    def _body(self, st: Statement) -> None:
        kw = st.keyword
        el = self._open
        if el is None:
            code = Code.END_WITHOUT_ELEMENT if kw == "end" else Code.OUTSIDE_BODY
            self.fail(code, f"{kw} outside the body of a curv, curv2 or surf", st)
            return
        row = KEYWORDS[kw]
        if kw not in LOOP_KEYWORDS:  # a loop outside a surf is reported first
            self._nargs(st, row.min_args, row.max_args)
        if kw == "end":
            el.closed = True
            self._open = None
            self._check(el)
            return
        if kw == "parm":
            d = st.args[0]
            if d not in el.parm_directions:
                self.fail(Code.BAD_ARGUMENT, f"parm: direction {d!r} is not one of "
                          f"{'/'.join(el.parm_directions)} for {el.keyword}", st, 0)
            vals = np.array(self._floats(st, 1))
            el.body.append(Parm(d, vals, self._loc(st)))
            return
        if kw in LOOP_KEYWORDS:
            if not isinstance(el, Surface):
                self.fail(Code.WRONG_BODY_STATEMENT, f"{kw} belongs in a surf body, not in "
                          f"{el.keyword}", st)
            self._nargs(st, row.min_args, row.max_args)
            if len(st.args) % 3:
                self.fail(Code.ARG_COUNT, f"{kw} takes triples u0 u1 curv2, not "
                          f"{len(st.args)} values", st)
            pieces = []
            for i in range(0, len(st.args), 3):
                u0, u1 = self._float(st, i), self._float(st, i + 1)
                c = self._resolve(st, i + 2, st.args[i + 2], self._ncurv2, "curv2",
                                  Code.ELEMENT_REF_OUT_OF_RANGE)
                pieces.append(Piece(u0, u1, c))
            el.body.append(Loop(kw, pieces, self._loc(st)))
            return
        if kw == "sp":
            el.body.append(SpecialPoints(self._vp_refs(st, 0), self._loc(st)))
            return

    def _con(self, st: Statement) -> None:
        self._nargs(st, KEYWORDS["con"].min_args, KEYWORDS["con"].max_args)
        a = st.args
        s1 = self._resolve(st, 0, a[0], self._nsurf, "surf", Code.ELEMENT_REF_OUT_OF_RANGE)
        q01, q11 = self._float(st, 1), self._float(st, 2)
        c1 = self._resolve(st, 3, a[3], self._ncurv2, "curv2", Code.ELEMENT_REF_OUT_OF_RANGE)
        s2 = self._resolve(st, 4, a[4], self._nsurf, "surf", Code.ELEMENT_REF_OUT_OF_RANGE)
        q02, q12 = self._float(st, 5), self._float(st, 6)
        c2 = self._resolve(st, 7, a[7], self._ncurv2, "curv2", Code.ELEMENT_REF_OUT_OF_RANGE)
        self._append(Connection(s1, q01, q11, c1, s2, q02, q12, c2, self._loc(st)))

    # legacy ---------------------------------------------------------------------------------
    def _legacy(self, st: Statement) -> None:
        kw = st.keyword
        self._nargs(st, KEYWORDS[kw].min_args, KEYWORDS[kw].max_args)
        cv, _, _ = self._refs(st, 0, ("v",), 1)
        self._append(SupersededElement(kw, cv[:, 0].copy(), self._state, self._loc(st)))
        self._superseded(st, "cstype/deg/surf" if kw != "cdc" else "cstype/deg/curv")


HANDLERS: dict[str, Callable[[StatementsMixin, Statement], None]] = {
    VERTEX: StatementsMixin._vertex,
    POLYGON: StatementsMixin._polygon,
    ATTRIBUTE: StatementsMixin._attribute,
    ELEMENT: StatementsMixin._element,
    BODY: StatementsMixin._body,
    CONNECT: StatementsMixin._con,
    LEGACY: StatementsMixin._legacy,
    CALL: StatementsMixin._call,
    CSH: StatementsMixin._csh,
}
