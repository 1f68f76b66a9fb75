"""Upgrade pass: superseded 2.11 statements to their 3.0 form (docs/reference.md section 7).

* ``bzp``/``bsp``/``cdp`` (16 refs) become ``cstype``/``deg 3 3``/``surf 0 1 0 1``
  with the control points reordered (3.0 point (i, j) is 2.11 point
  4(3 - j) + i), ``parm u``/``parm v`` and ``end``;
* ``cdc v1 .. vN`` becomes ``cstype cardinal``/``deg 3``/``curv 0 N-3``/
  ``parm u 0 1 .. N-3``/``end``;
* ``res useg vseg`` becomes ``stech cparma useg/3 vseg/3`` before the
  patches it applies to;
* ``fo`` becomes ``f``.

Vertex numbering does not change (no vertex is added or removed); ``con``
surface numbers are renumbered for the surfaces the patches add; the
free-form state (cstype, deg, stech) that later 3.0 statements rely on is
restored after the upgraded patches.
"""

from __future__ import annotations

import copy

import numpy as np

from .diagnostics import Code, Report
from .model import (
    DEFAULT_STATE,
    Attribute,
    Call,
    Connection,
    Curve,
    Document,
    FreeformAttrs,
    FreeformElement,
    Parm,
    PolygonBlock,
    SupersededElement,
    Surface,
    VertexBlock,
    apply_attribute,
)

_PATCH = {
    "bzp": ("bezier", [0.0, 1.0]),
    "bsp": ("bspline", [-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0, 4.0]),
    "cdp": ("cardinal", [0.0, 1.0]),
}

# 3.0 point (i, j), listed with i fastest, is 2.11 point 4 (3 - j) + i
PATCH_ORDER = np.array([4 * (3 - j) + i for j in range(4) for i in range(4)])


def _needs(items: list) -> bool:
    for it in items:
        if isinstance(it, FreeformElement) and _needs(it.body):
            return True
        if isinstance(it, SupersededElement) or (isinstance(it, Attribute) and it.keyword == "res"):
            return True
        if isinstance(it, PolygonBlock) and it.kind == "fo":
            return True
        if isinstance(it, Call) and _needs(it.items):
            return True
    return False


class _Upgrader:
    def __init__(self, doc: Document, report: Report):
        self.doc = doc
        self.report = report
        self.state = DEFAULT_STATE
        self.attrs = FreeformAttrs()
        self.res: tuple[int, int] | None = None

    def apply(self, attr: Attribute) -> None:
        self.state, self.attrs = apply_attribute(attr, self.state, self.attrs)

    def emit(self, out: list, keyword: str, *values) -> None:
        attr = Attribute(keyword, tuple(values))
        self.apply(attr)
        out.append(attr)

    def items(self, items: list, after: tuple = ()) -> list:
        """Upgrade a list of items; ``after`` are the items that follow the list in the file
        (the caller's, for a called file), which a restored state must serve too."""
        out: list = []
        saved: tuple | None = None  # (cstype attr values, deg, stech) before a legacy run
        for k, item in enumerate(items):
            if isinstance(item, SupersededElement):
                if saved is None:
                    saved = (self.attrs, self.state.stech)
                self.legacy(item, out)
                continue
            if saved is not None:
                self.restore(saved, [*items[k:], *after], out)
                saved = None
            if isinstance(item, Attribute):
                if item.keyword == "res":
                    self.res = (int(item.values[0]), int(item.values[1]))
                    self.report.fix(Code.SUPERSEDED, f"res {self.res[0]} {self.res[1]} "
                                    "becomes stech cparma before the patches it applies to",
                                    item.location)
                    continue
                self.apply(item)
            elif isinstance(item, PolygonBlock) and item.kind == "fo":
                item.kind = "f"
                self.report.fix(Code.SUPERSEDED, "fo becomes f", item.location)
            elif isinstance(item, Call):
                item.items = self.items(item.items, (*items[k + 1:], *after))
            elif isinstance(item, FreeformElement):
                moved = self.body(item)
                out.append(item)
                # 2.11 elements inside a body (read with a 109 warning) move after its end
                out.extend(self.items(moved, (*items[k + 1:], *after)))
                continue
            out.append(item)
        if saved is not None:
            self.restore(saved, list(after), out)
        return out

    def body(self, el: FreeformElement) -> list:
        """Upgrade what stands in an element's body; return the legacy items taken out."""
        moved = []
        kept = []
        for b in el.body:
            if isinstance(b, SupersededElement):
                self.report.fix(Code.SUPERSEDED, f"{b.keyword} inside the body of the "
                                f"{el.keyword} of line {el.location.line} moves after its end",
                                b.location)
                moved.append(b)
                continue
            if isinstance(b, Attribute):
                if b.keyword == "res":
                    self.res = (int(b.values[0]), int(b.values[1]))
                    self.report.fix(Code.SUPERSEDED, "res becomes stech cparma before the "
                                    "patches it applies to", b.location)
                    continue
                self.apply(b)
            elif isinstance(b, PolygonBlock) and b.kind == "fo":
                b.kind = "f"
                self.report.fix(Code.SUPERSEDED, "fo becomes f", b.location)
            kept.append(b)
        el.body = kept
        return moved

    def legacy(self, item: SupersededElement, out: list) -> None:
        a = self.attrs
        if item.keyword == "cdc":
            if a.cstype != "cardinal" or a.rational:
                self.emit(out, "cstype", "cardinal")
            if a.degree != (3,):
                self.emit(out, "deg", 3)
            n = len(item.cv)
            el: FreeformElement = Curve(self.attrs, item.cv.copy(), [], item.state, item.location,
                                range=(0.0, float(n - 3)))
            el.body.append(Parm("u", np.arange(n - 2, dtype=np.float64)))
            what = f"cstype cardinal, deg 3, curv 0 {n - 3}"
        else:
            cstype, parm = _PATCH[item.keyword]
            if a.cstype != cstype or a.rational:
                self.emit(out, "cstype", cstype)
            if self.attrs.degree != (3, 3):
                self.emit(out, "deg", 3, 3)
            if self.res is not None:
                stech = ("cparma", self.res[0] / 3.0, self.res[1] / 3.0)
                if self.state.stech != stech:
                    self.emit(out, "stech", *stech)
            el = Surface(self.attrs, item.cv[PATCH_ORDER].copy(), [], item.state,
                         item.location, range=(0.0, 1.0, 0.0, 1.0))
            el.body.append(Parm("u", np.array(parm)))
            el.body.append(Parm("v", np.array(parm)))
            what = f"cstype {cstype}, deg 3 3, surf 0 1 0 1 (points reordered)"
        el.doc = self.doc
        out.append(el)
        self.report.fix(Code.SUPERSEDED, f"{item.keyword} becomes {what}", item.location)

    def restore(self, saved: tuple, rest: list, out: list) -> None:
        """Put back cstype, deg and stech if a later element relies on them."""
        if not any(isinstance(i, (FreeformElement, Call)) for i in rest):
            return
        attrs, stech = saved
        if attrs.cstype is not None and (attrs.cstype, attrs.rational) != (
                self.attrs.cstype, self.attrs.rational):
            self.emit(out, "cstype", *(("rat",) if attrs.rational else ()), attrs.cstype)
        if attrs.degree is not None and attrs.degree != self.attrs.degree:
            self.emit(out, "deg", *attrs.degree)
        if stech is not None and stech != self.state.stech:
            self.emit(out, "stech", *stech)


def _merge_blocks(items: list) -> list:
    out: list = []
    for it in items:
        last = out[-1] if out else None
        if (isinstance(it, (VertexBlock, PolygonBlock)) and isinstance(last, type(it))
                and last.kind == it.kind and last.stop == it.start):
            last.stop = it.stop
            continue
        if isinstance(it, Call):
            it.items = _merge_blocks(it.items)
        out.append(it)
    return out


def restate(doc: Document) -> None:
    """Recompute the state and free-form attributes every element was 'read' in.

    Walks the items in file order as the reader does (attribute statements
    apply to what follows), so that a document edited by a pass equals what
    reading its written form gives.
    """
    state, attrs = DEFAULT_STATE, FreeformAttrs()

    def walk(items: list) -> None:
        nonlocal state, attrs
        for it in items:
            if isinstance(it, Attribute):
                state, attrs = apply_attribute(it, state, attrs)
            elif isinstance(it, PolygonBlock):
                data = doc.points if it.kind == "p" else doc.lines if it.kind == "l" \
                    else doc.faces
                data.state[it.start:it.stop] = doc.intern_state(state)
            elif isinstance(it, FreeformElement):
                it.state, it.attrs = state, attrs
                for b in it.body:
                    if isinstance(b, Attribute):
                        state, attrs = apply_attribute(b, state, attrs)
            elif isinstance(it, SupersededElement):
                it.state = state
            elif isinstance(it, Call):
                walk(it.items)

    walk(doc.items)
    doc.resume(state, attrs)


def upgrade(doc: Document, report: Report | None = None) -> Report:
    """Upgrade the 2.11 statements of ``doc`` in place to their 3.0 form.

    Returns:
        The report (a new one if none is given) with one fix per change.
    """
    report = report if report is not None else Report()
    if not _needs(doc.items):
        return report
    old_surfaces = doc.surfaces
    doc.items = _merge_blocks(_Upgrader(doc, report).items(doc.items))
    restate(doc)
    new_index = {id(s): k for k, s in enumerate(doc.surfaces)}
    for item in doc.iter_items():
        if isinstance(item, Connection):
            if 0 <= item.surf1 < len(old_surfaces):
                item.surf1 = new_index[id(old_surfaces[item.surf1])]
            if 0 <= item.surf2 < len(old_surfaces):
                item.surf2 = new_index[id(old_surfaces[item.surf2])]
    return report


def upgraded(doc: Document, report: Report | None = None) -> Document:
    """``doc`` itself when it has no 2.11 statements, else an upgraded copy (the
    caller's document is left as it is). The converters call this before they read
    the free-form elements."""
    if not doc.legacy:
        return doc
    out = copy.deepcopy(doc)
    upgrade(out, report)
    return out
