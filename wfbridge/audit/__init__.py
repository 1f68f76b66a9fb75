"""Audit: the checks of docs/reference.md section 4, and more, each with a stable code.

:func:`check` runs every check on a document (read or built in code) and
returns a :class:`Report`. The reader runs the free-form and ``con`` checks
after reading (polygon references are already checked while reading).

The per-direction count, degree, bmat, step, parameter-order and knot rules
live in one place, :func:`wfbridge.freeform.check_direction`; this module
adds what needs the document: required data, surface grids, references,
trim loops (pieces join end to end and close, inside the range), ``sp``
dimensionality and ``con`` pairs. The trim loop checks are in
:mod:`wfbridge.audit.loops`, the pieces' samples in :mod:`wfbridge.audit.pieces`.
"""

from __future__ import annotations

import struct
from collections.abc import Callable

import numpy as np

from ..diagnostics import (
    Code,
    Diagnostic,
    Location,
    Report,
    Severity,
    WfbridgeError,
    exception_for,
)
from ..freeform import check_direction, check_range
from ..limits import DEFAULT_LIMITS, Limits
from ..model import (
    Connection,
    Curve,
    Curve2D,
    Document,
    FreeformAttrs,
    FreeformElement,
    Loop,
    Parm,
    PolygonData,
    Surface,
    VertexBlock,
    expected_points,
)
from ..tolerance import DEFAULT, Tolerance
from .loops import _SAMPLES, LoopChecks, _pt, _RangeJob, _why  # noqa: F401 (_SAMPLES: imports)
from .pieces import PieceSampler


class _Auditor(LoopChecks):
    def __init__(self, doc: Document, report: Report, strict: bool, tol: Tolerance,
                 counts: dict[str, int] | None = None, limits: Limits = DEFAULT_LIMITS,
                 remember: bool = True):
        self.doc = doc
        # the element checks remembered per distinct element, the pieces sampled together
        # (the reader's general path, WFBRIDGE_FASTPATH=0, checks each one by itself)
        self.remember = remember
        self.report = report
        self.strict = strict
        self.tol = tol
        self.limits = limits
        self.counts = counts  # vertex counts while the document is still being read
        # while the loops are checked: the diagnostics in order, a loop's crossing check
        # as its index in _crossings (checked together in _flush)
        self._queue: list | None = None
        self._crossings: list[tuple[np.ndarray, bool, float, Loop]] = []
        self._ranges: list[_RangeJob] = []
        self._sampler: PieceSampler | None = None  # while all_loops runs

    def emit(self, code: Code, message: str, loc: Location,
             severity: Severity = Severity.ERROR) -> None:
        if self._queue is not None:
            self._queue.append((code, message, loc, severity))
            if self.strict and severity is Severity.ERROR:
                self._flush()  # raises at this error, after those before it
            return
        diag = Diagnostic(code, severity, message, loc)
        self.report.add(diag)
        if self.strict and severity is Severity.ERROR:
            raise exception_for(diag)

    # -- elements -------------------------------------------------------------------
    def element(self, el: FreeformElement) -> bool:
        """Check one element; True when its geometry can be evaluated."""
        if el.raw is not None:
            return False  # could not be read: already reported
        key = _element_key(el) if self.remember else None
        hit = _ELEMENT_PROBLEMS.get(key) if key is not None else None
        problems: tuple[tuple[Code, str], ...]
        if hit is not None and hit[0] is el.attrs:
            problems, ok, stop = hit[1], hit[2], hit[3]
        else:
            found: list[tuple[Code, str]] = []
            try:
                ok, stop = _element_problems(el, found)
            except Exception:
                for code, message in found:  # those found before it, as they were
                    self.emit(code, message, el.location)
                raise
            problems = tuple(found)
            if key is not None:
                if len(_ELEMENT_PROBLEMS) >= 4096:
                    _ELEMENT_PROBLEMS.clear()
                _ELEMENT_PROBLEMS[key] = (el.attrs, problems, ok, stop)
        for code, message in problems:
            self.emit(code, message, el.location)
        if stop:
            return False  # required data missing: references are not checked
        return self.references(el) and ok and not problems

    def references(self, el: FreeformElement) -> bool:
        loc = el.location
        kind = "vp" if isinstance(el, Curve2D) else "v"
        ok = self._in_range(el.cv, self._count(kind), kind, el.keyword, loc)
        if isinstance(el, Surface):
            # -1 marks a corner without vt/vn (mixed forms, reported as 105 when read)
            if el.cvt is not None:
                ok = self._in_range(el.cvt[el.cvt != -1], self._count("vt"), "vt", "surf",
                                    loc) and ok
            if el.cvn is not None:
                ok = self._in_range(el.cvn[el.cvn != -1], self._count("vn"), "vn", "surf",
                                    loc) and ok
        return ok

    def _count(self, kind: str) -> int:
        if self.counts is not None:
            return self.counts[kind]
        return len(getattr(self.doc, kind))

    def _in_range(self, refs: np.ndarray, count: int, kind: str, kw: str, loc: Location) -> bool:
        if refs.dtype.kind in "iu" and refs.size <= 64:  # a few whole numbers: in Python
            vals = refs.tolist()
            if not vals or (min(vals) >= 0 and max(vals) < count):
                return True
        bad = refs[(refs < 0) | (refs >= count)]
        if bad.size:
            self.emit(Code.REF_OUT_OF_RANGE, f"{kw}: {kind} {int(bad[0]) + 1} does not exist "
                      f"({count} in the document)", loc)
            return False
        return True

    def special_points(self, el: FreeformElement, ok: bool) -> None:
        doc = self.doc
        for sp in (b for b in el.body if b.__class__.__name__ == "SpecialPoints"):
            if not self._in_range(sp.refs, len(doc.vp), "vp", "sp", sp.location):
                continue
            want = 2 if isinstance(el, Surface) else 1
            arity = doc.vp_arity[sp.refs]
            wrong = sp.refs[(arity != want) & (arity != 0)]
            if wrong.size:
                what = "surfaces take 2D (u v)" if want == 2 else "curves take 1D (u)"
                self.emit(Code.SP_DIMENSION, f"sp: vp {int(wrong[0]) + 1} has "
                          f"{int(doc.vp_arity[wrong[0]])} values; special points on {what}",
                          sp.location)
                continue
            if not ok:
                continue  # the element's range is not known
            if isinstance(el, Surface):
                s0, s1, t0, t1 = el.range
                lo = np.array([min(s0, s1), min(t0, t1)])
                hi = np.array([max(s0, s1), max(t0, t1)])
                uv = doc.vp[sp.refs, :2]
            elif isinstance(el, (Curve, Curve2D)):
                r = el.range
                lo, hi = np.array([min(r)]), np.array([max(r)])
                uv = doc.vp[sp.refs, :1]
            else:  # pragma: no cover - the three element kinds are above
                continue
            out = np.nonzero(((uv < lo) | (uv > hi)).any(axis=1))[0]
            if out.size:
                k = int(out[0])
                self.emit(Code.SP_OUTSIDE_RANGE, f"sp: vp {int(sp.refs[k]) + 1} at "
                          f"{_pt(uv[k])} is outside the {el.keyword} range", sp.location)

    # -- per-document budgets -------------------------------------------------------
    def budgets(self, elements: list[FreeformElement] | None = None) -> bool:
        """Limits.max_elements, max_control_points and max_trim_pieces for the whole
        document (called files included); each excess is a LIMIT_EXCEEDED error at the
        element that crosses it. False when one is exceeded.

        Args:
            elements: the document's free-form elements in file order, when known.
        """
        lim = self.limits
        bounds = {"max_elements": lim.max_elements, "max_control_points": lim.max_control_points,
                  "max_trim_pieces": lim.max_trim_pieces}
        what = {"max_elements": "free-form elements", "max_control_points":
                "control point references", "max_trim_pieces": "trim, hole and scrv pieces"}
        if elements is None:
            elements = [el for el in self.doc.iter_items() if isinstance(el, FreeformElement)]
        b_el, b_cv, b_tp = lim.max_elements, lim.max_control_points, lim.max_trim_pieces
        n_el = n_cv = n_tp = 0
        over: set[str] = set()
        for el in elements:
            n_el += 1
            n_cv += len(el.cv)
            if isinstance(el, Surface):
                n_tp += sum(len(b.pieces) for b in el.body if isinstance(b, Loop))
            if n_el <= b_el and n_cv <= b_cv and n_tp <= b_tp:
                continue
            total = {"max_elements": n_el, "max_control_points": n_cv, "max_trim_pieces": n_tp}
            for field, bound in bounds.items():
                if field not in over and total[field] > bound:
                    over.add(field)
                    self.emit(Code.LIMIT_EXCEEDED, f"the document has more than {bound} "
                              f"{what[field]} (at this {el.keyword}; Limits.{field}; raise "
                              "it with limits=dataclasses.replace(DEFAULT_LIMITS, "
                              f"{field}=...)); the loop and con checks are not run",
                              el.location)
        return not over

    # -- con ------------------------------------------------------------------------
    def connect(self, con, surfaces, curves2d, good_s: set[int], good_c: set[int]) -> None:
        loc = con.location
        ok = True
        for s, c in ((con.surf1, con.curve1), (con.surf2, con.curve2)):
            if not 0 <= s < len(surfaces):
                self.emit(Code.ELEMENT_REF_OUT_OF_RANGE, f"con: surf {s + 1} does not exist",
                          loc)
                ok = False
            if not 0 <= c < len(curves2d):
                self.emit(Code.ELEMENT_REF_OUT_OF_RANGE, f"con: curv2 {c + 1} does not exist",
                          loc)
                ok = False
        for k, (q0, q1) in enumerate(((con.q0_1, con.q1_1), (con.q0_2, con.q1_2)), 1):
            if q0 == q1:
                self.emit(Code.CON_EMPTY_RANGE, f"con: the range {q0:g}..{q1:g} on side {k} "
                          "is empty", loc)
        if not ok:
            return
        if not ({con.surf1, con.surf2} <= good_s and {con.curve1, con.curve2} <= good_c):
            return
        for k, (c, q0, q1) in enumerate(((con.curve1, con.q0_1, con.q1_1),
                                         (con.curve2, con.q0_2, con.q1_2)), 1):
            lo, hi = curves2d[c].range
            span = max(abs(hi - lo), 1.0)
            for q in (q0, q1):
                if q < lo - self.tol.parameter * span or q > hi + self.tol.parameter * span:
                    self.emit(Code.PIECE_OUTSIDE_CURVE, f"con: parameter {q:g} on side {k} is "
                              f"outside curv2 {c + 1}'s range {lo:g}..{hi:g}", loc)
                    return
        try:
            n = self.limits.con_check_samples
            a = _curve_on_surface(surfaces[con.surf1], curves2d[con.curve1], con.q0_1,
                                  con.q1_1, n)
            b = _curve_on_surface(surfaces[con.surf2], curves2d[con.curve2], con.q0_2,
                                  con.q1_2, n)
        except WfbridgeError as exc:
            self.emit(Code.PIECE_NOT_EVALUABLE, f"con: cannot evaluate its sides: {_why(exc)}",
                      loc, Severity.WARNING)
            return
        size = float(np.linalg.norm(np.ptp(np.vstack([a, b]), axis=0))) or 1.0
        res = surfaces[con.surf1].state.merge_resolution
        eps = max(res, self.tol.closure * size)
        d_end = max(float(np.linalg.norm(a[0] - b[0])), float(np.linalg.norm(a[-1] - b[-1])))
        # the sides may be parameterised differently: compare as point sets too
        d_set = float(np.max(np.min(np.linalg.norm(a[:, None] - b[None], axis=2), axis=1)))
        if d_end > eps or d_set > max(eps, size / (len(a) - 1)):
            self.emit(Code.CON_MISMATCH, f"con: surf {con.surf1 + 1} along curv2 "
                      f"{con.curve1 + 1} and surf {con.surf2 + 1} along curv2 {con.curve2 + 1} "
                      f"do not meet: ends {d_end:.3g} apart (tolerance {eps:.3g})", loc)

    # -- weights --------------------------------------------------------------------
    def weights(self) -> None:
        """Zero or negative weights (legal, warned about), for documents built in code."""
        path = self.doc.path or "<string>"
        for kind, col in (("v", 3), ("vp", 2)):
            arr = getattr(self.doc, kind)
            arity = getattr(self.doc, kind + "_arity")
            given = (arity == 4) | (arity == 7) if kind == "v" else arity == 3
            bad = np.nonzero(given & (arr[:, col] <= 0))[0]
            if not len(bad):
                continue
            blocks = [b for b in self.doc.iter_items()
                      if isinstance(b, VertexBlock) and b.kind == kind]
            for k in bad[:20].tolist():
                block = next((b for b in blocks if b.start <= k < b.stop), None)
                loc = Location(path, 0, 0) if block is None else block.location
                where = "" if block is None or block.stop - block.start == 1 or \
                    loc.line == 0 else f" (in the {kind} lines from line {loc.line})"
                self.emit(Code.WEIGHT_NONPOSITIVE, f"{kind} {k + 1}: weight {arr[k, col]:g} is "
                          f"not positive{where}", loc, Severity.WARNING)

    # -- polygons -------------------------------------------------------------------
    def polygons(self, name: str, data: PolygonData, minimum: int) -> None:
        if len(data) == 0:
            return
        doc = self.doc
        path = doc.path or "<string>"
        counts = (len(doc.v), len(doc.vt), len(doc.vn))
        for col, kind in enumerate(("v", "vt", "vn")):
            refs = data.corners[:, col]
            bad = (refs >= counts[col]) | ((refs < 0) & (refs != -1)) if col else \
                (refs < 0) | (refs >= counts[col])
            if bad.any():
                k = int(np.searchsorted(data.offsets, int(np.argmax(bad)), side="right") - 1)
                self.emit(Code.REF_OUT_OF_RANGE, f"{name} {k + 1}: {kind} "
                          f"{int(refs[bad][0]) + 1} does not exist ({counts[col]})",
                          Location(path, int(data.line[k]), 1))
        sizes = data.sizes
        small = np.nonzero(sizes < minimum)[0]
        if small.size:
            k = int(small[0])
            self.emit(Code.ARG_COUNT, f"{name} {k + 1} has {int(sizes[k])} vertices, fewer "
                      f"than {minimum}", Location(path, int(data.line[k]), 1))
        form = (data.corners[:, 1] >= 0).astype(np.int8) + 2 * (data.corners[:, 2] >= 0)
        starts = data.offsets[:-1][sizes > 0]
        lo = np.minimum.reduceat(form, starts)
        hi = np.maximum.reduceat(form, starts)
        mixed = np.nonzero(lo != hi)[0]
        if mixed.size:
            k = int(np.nonzero(sizes > 0)[0][mixed[0]])
            self.emit(Code.MIXED_FACE_FORMS, f"{name} {k + 1} mixes reference forms",
                      Location(path, int(data.line[k]), 1))


# (element class, attributes by identity, points, parm vectors, range) -> (attributes
# (kept alive, compared by identity), problems, ok, stop): files repeat the same few
_ELEMENT_PROBLEMS: dict[tuple, tuple[FreeformAttrs, tuple[tuple[Code, str], ...], bool,
                                     bool]] = {}
_KEY_VALUES = 256  # parm values of the longest vector in a key


def _element_key(el: FreeformElement) -> tuple | None:
    """What :func:`_element_problems` depends on, as a dict key (None: not remembered).
    The range by the bits of its values as floats: the checks read ``float()`` of them."""
    found: dict[str, object] = {}
    for item in el.body:  # the last parm of a direction wins (FreeformElement.parm)
        if type(item) is Parm or isinstance(item, Parm):
            found[item.direction] = item.values
    parms: list[tuple | None] = []
    for d in el.parm_directions:
        p = found.get(d)
        if p is None:
            parms.append(None)
        elif isinstance(p, np.ndarray) and (p.dtype is _F64 or p.dtype == np.float64) and \
                p.size <= _KEY_VALUES:
            parms.append((p.shape, p.tobytes()))
        else:
            return None  # not plain floats, or long (the keys stay small)
    if not isinstance(el.cv, np.ndarray):
        return None
    rng = () if isinstance(el, Curve2D) else getattr(el, "range", ())
    try:
        pack = _PACK.get(len(rng))
        if pack is None:
            pack = _PACK[len(rng)] = struct.Struct(f"{len(rng)}d").pack
        where: object = pack(*rng)  # -0.0 is not 0.0
    except (struct.error, TypeError, OverflowError):
        return None  # not numbers: checked each time
    return (type(el), id(el.attrs), len(el.cv), tuple(parms), where)


_F64 = np.dtype(np.float64)
_PACK: dict[int, Callable[..., bytes]] = {}  # struct packers of ranges by length


def _element_problems(el: FreeformElement, out: list[tuple[Code, str]]) -> tuple[bool, bool]:
    """The element checks that need no document, appended to ``out`` in order (the
    messages as reported); returns (ok, stop): ok False when a count does not match or
    a required datum is missing, stop True in the latter case (the references are then
    not checked)."""
    a, kw = el.attrs, el.keyword
    if a.cstype is None:
        out.append((Code.MISSING_CSTYPE, f"{kw} has no cstype before it"))
        return False, True
    need = len(el.parm_directions)
    if a.cstype != "cardinal" and (a.degree is None or len(a.degree) < need):
        out.append((Code.MISSING_DEGREE, f"{kw} needs deg with {need} degree(s) before it"))
        return False, True
    ok = True
    if a.cstype == "bmatrix":
        for k, d in enumerate(el.parm_directions):
            if (a.bmat_u if d == "u" else a.bmat_v) is None:
                out.append((Code.MISSING_BMAT, f"bmatrix {kw} has no bmat {d}"))
                ok = False
            if a.step is None or len(a.step) <= k:
                out.append((Code.MISSING_STEP, f"bmatrix {kw} has no step for {d}"))
                ok = False
    for d in el.parm_directions:
        if el.parm(d) is None:
            out.append((Code.MISSING_PARM, f"{kw} has no parm {d}"))
            ok = False
    if not ok:
        return False, True
    n = len(el.cv)
    if isinstance(el, Surface):
        du, dv = el.direction("u"), el.direction("v")
        nu, nv = expected_points(du), expected_points(dv)
        if nu * nv != n:
            out.append((Code.COUNT_MISMATCH, f"surf has {n} control points; its parm "
                        f"vectors and degrees need {nu} x {nv} = {nu * nv}"))
            ok = False
        problems = check_direction(du, max(nu, 0)) + check_direction(dv, max(nv, 0))
        if ok:
            problems += check_range(du, el.range[0], el.range[1])
            problems += check_range(dv, el.range[2], el.range[3])
    else:
        du = el.direction("u")
        problems = check_direction(du, n)
        if isinstance(el, Curve) and not problems:
            problems += check_range(du, el.range[0], el.range[1])
    out.extend((code, f"{kw}: {message}") for code, message in problems)
    return ok, False


def remembered_ok(el: FreeformElement, counts: dict[str, int],
                  references_known: bool = False) -> bool | None:
    """What :func:`check_element` (``remember=True``) returns for an element remembered
    without problems whose references are in range (it reports nothing then); None when
    it is not such an element (:func:`check_element` then checks it)."""
    if el.raw is not None:
        return None
    key = _element_key(el)
    hit = _ELEMENT_PROBLEMS.get(key) if key is not None else None
    if hit is not None and hit[0] is el.attrs and not hit[1] and not hit[3] and \
            (references_known or _references_fine(el, counts)):
        return hit[2]
    return None


def _references_fine(el: FreeformElement, counts: dict[str, int]) -> bool:
    """True when :meth:`_Auditor.references` of ``el`` reports nothing, for the usual
    elements (a few whole-number references, a surface without vt/vn); False when it
    may report (the auditor then checks)."""
    cv = el.cv
    if type(el) is Surface:
        if el.cvt is not None or el.cvn is not None:
            return False
        count = counts["v"]
    elif type(el) is Curve2D:
        count = counts["vp"]
    elif type(el) is Curve:
        count = counts["v"]
    else:
        return False
    if not isinstance(cv, np.ndarray) or cv.dtype.kind not in "iu" or cv.ndim != 1 or \
            cv.size > 64:
        return False
    vals = cv.tolist()
    return not vals or (min(vals) >= 0 and max(vals) < count)


def _curve_on_surface(surf: Surface, c: Curve2D, q0: float, q1: float, n: int):
    uv = c.geometry().evaluate(np.linspace(q0, q1, n))
    return surf.geometry().evaluate(uv[:, 0], uv[:, 1])


def check_element(el: FreeformElement, doc: Document, report: Report,
                  counts: dict[str, int], *, strict: bool = False, tol: Tolerance = DEFAULT,
                  limits: Limits = DEFAULT_LIMITS, remember: bool = True,
                  references_known: bool = False) -> bool:
    """Section-4 checks of one element as its ``end`` is read (the reader calls this).

    Args:
        counts: the vertex counts so far (the document's arrays are not built yet).
        remember: use (and fill) the checks remembered per distinct element.
        references_known: its references were in range when it was read (the counts
            only grow): with ``remember``, they are not checked again.

    Returns:
        True when the element is consistent (its geometry can be evaluated).
    """
    if remember:
        ok = remembered_ok(el, counts, references_known)
        if ok is not None:
            return ok
    a = _Auditor(doc, report, strict, tol, counts, limits, remember)
    try:
        return a.element(el)
    except WfbridgeError as exc:
        if strict:
            raise
        if exc.diagnostic is not None:
            report.add(exc.diagnostic)
        return False


def audit(doc: Document, report: Report | None = None, *, strict: bool = False,
          polygons: bool = False, tol: Tolerance = DEFAULT,
          checked: dict[int, bool] | None = None, limits: Limits = DEFAULT_LIMITS,
          remember: bool = True) -> Report:
    """Run the checks; append to ``report`` (a new one if None) and return it.

    Args:
        doc: the document.
        report: where diagnostics go.
        strict: raise at the first error.
        polygons: also check polygon references and forms (the reader already did).
        tol: tolerances (trim closure, parameter ends, con).
        limits: budgets (samples per trim piece and per con side).
        checked: {id(element): consistent} for elements already checked (by the reader,
            when their ``end`` was read); they are not checked again.
        remember: remember the element checks per distinct element and sample the
            trim pieces together (:mod:`wfbridge.audit.pieces`); the same diagnostics.
    """
    report = report if report is not None else Report()
    a = _Auditor(doc, report, strict, tol, limits=limits, remember=remember)
    if polygons:
        a.weights()
        a.polygons("f", doc.faces, 3)
        a.polygons("l", doc.lines, 2)
        a.polygons("p", doc.points, 1)
    # one pass: the elements and con statements in file order (what doc.curves2d,
    # doc.surfaces and doc.connections give: the items of exactly that type)
    elements: list[FreeformElement] = []
    connections: list[Connection] = []
    for item in doc.iter_items():
        if isinstance(item, FreeformElement):
            elements.append(item)
        elif type(item) is Connection:
            connections.append(item)
    curves2d = [el for el in elements if type(el) is Curve2D]
    surfaces = [el for el in elements if type(el) is Surface]
    good2d: set[int] = set()
    goods: set[int] = set()
    index2d = {id(c): k for k, c in enumerate(curves2d)}
    indexs = {id(s): k for k, s in enumerate(surfaces)}
    for el in elements:
        if checked is not None and id(el) in checked:
            ok = checked[id(el)]
        else:
            try:
                ok = a.element(el)
            except WfbridgeError as exc:
                if strict:
                    raise
                if exc.diagnostic is not None:
                    report.add(exc.diagnostic)
                ok = False
        a.special_points(el, ok)
        if ok and isinstance(el, Curve2D):
            good2d.add(index2d[id(el)])
        if ok and isinstance(el, Surface):
            goods.add(indexs[id(el)])
    if not a.budgets(elements):
        return report  # over a per-document budget: the loop and con checks are not run
    a.all_loops(surfaces, curves2d, good2d)
    for con in connections:
        a.connect(con, surfaces, curves2d, goods, good2d)
    return report


def check(doc: Document, *, strict: bool = False, tol: Tolerance = DEFAULT,
          limits: Limits = DEFAULT_LIMITS) -> Report:
    """Check a document (read or built in code): every audit check, polygons included.

    Returns:
        A new report (the document's own read report is not changed).
    """
    return audit(doc, Report(), strict=strict, polygons=True, tol=tol, limits=limits)
