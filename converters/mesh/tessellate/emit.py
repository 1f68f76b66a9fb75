"""Writing into the polygon document: element state, polygon pass-through."""

from __future__ import annotations

import numpy as np

from wfbridge.diagnostics import Code, Report
from wfbridge.geometry import triangulate_polygon
from wfbridge.model import Document, PolygonBlock, State
from wfbridge.tolerance import DEFAULT, Tolerance

from .cdt import unique_sorted


def use_state(out: Document, state: State) -> None:
    """Emit the statements (``g``, ``o``, ``usemtl``, ``s``, ``usemap``) that make
    ``state`` current in ``out``, where it is not already."""
    out.use(groups=state.groups, material=state.material, object=state.object,
            smoothing=state.smoothing)
    if state.texture_map != out.current_state.texture_map:
        out.set("usemap", state.texture_map if state.texture_map else "off")


def _lazy_map(doc_arr: np.ndarray, mapping: np.ndarray, idx: np.ndarray, out: Document,
              kind: str, color: np.ndarray | None = None,
              arity: np.ndarray | None = None) -> np.ndarray:
    """Copy the rows of ``doc_arr`` that ``idx`` needs and ``mapping`` lacks into ``out``."""
    idx = idx[idx >= 0]
    need = unique_sorted(idx[mapping[idx] < 0])
    if len(need):
        rows = doc_arr[need]
        if kind == "v":
            ar = arity[need] if arity is not None else np.full(len(need), 3)
            has_w = bool(np.any((ar == 4) | (ar == 7)) or np.any(rows[:, 3] != 1.0))
            data = rows if has_w else rows[:, :3]
            col = None
            if color is not None:
                c = color[need]
                if np.all(np.isfinite(c)):
                    col = c
            start, _ = out.add_vertices("v", data, color=col)
        elif kind == "vt":
            ar = arity[need] if arity is not None else np.full(len(need), 3)
            k = int(ar.max()) if len(ar) else 3
            start, _ = out.add_vertices("vt", rows[:, :max(1, min(3, k))])
        else:
            start, _ = out.add_vertices(kind, rows)
        mapping[need] = np.arange(start, start + len(need))
    return mapping


def _look(mapping: np.ndarray, idx: np.ndarray) -> np.ndarray:
    out_idx = np.full(len(idx), -1, dtype=np.int64)
    ok = idx >= 0
    out_idx[ok] = mapping[idx[ok]]
    return out_idx


class PolygonCopier:
    """Copies polygon blocks of ``doc`` into ``out`` with the vertices they use (each
    copied once); ``triangulate`` splits faces of more than three corners."""

    def __init__(self, doc: Document, out: Document, triangulate: bool,
                 tol: Tolerance = DEFAULT, report: Report | None = None):
        self.doc, self.out, self.triangulate, self.tol = doc, out, triangulate, tol
        self.vmap = np.full(len(doc.v), -1, dtype=np.int64)
        self.vtmap = np.full(len(doc.vt), -1, dtype=np.int64)
        self.vnmap = np.full(len(doc.vn), -1, dtype=np.int64)
        self.report = report
        # rows the reader could not read (kept as NaN by a lenient read)
        self.bad: dict[str, np.ndarray] = {
            name: (~np.isfinite(np.asarray(arr, dtype=np.float64)).all(axis=1)
                   if len(arr) else np.zeros(0, dtype=bool)).astype(bool)
            for name, arr in (("v", doc.v[:, :3]), ("vt", doc.vt), ("vn", doc.vn))}

    def _screen(self, block, kind: str, corners: np.ndarray, offs: np.ndarray) -> tuple[
            np.ndarray, np.ndarray]:
        """(elements to keep, corners with unreadable vt/vn references dropped): an element
        that uses a vertex whose coordinates could not be read is left out (one located
        error per block); an unreadable vt or vn drops that reference of the element."""
        sizes = np.diff(offs)
        elem = np.repeat(np.arange(len(sizes)), sizes)

        def uses_bad(col: int, name: str) -> np.ndarray:
            idx = corners[:, col]
            hit = np.zeros(len(idx), dtype=bool)
            ok = idx >= 0
            hit[ok] = self.bad[name][idx[ok]]
            per = np.zeros(len(sizes), dtype=bool)
            per[elem[hit]] = True
            return per

        drop = uses_bad(0, "v")
        where = block.location
        if drop.any() and self.report is not None:
            rows = np.unique(corners[np.repeat(drop, sizes), 0])
            rows = rows[self.bad["v"][rows]]
            named = ", ".join(str(int(r) + 1) for r in rows[:5]) + (" ..." if len(rows) > 5
                                                                  else "")
            self.report.error(Code.MESH_VERTEX_UNREADABLE,
                              f"{int(drop.sum())} {kind} element(s) left out: they use "
                              f"vertices whose coordinates could not be read (v {named})",
                              where)
        corners = corners.copy()
        for col, name in ((1, "vt"), (2, "vn")):
            bad = uses_bad(col, name) & ~drop
            if bad.any():
                corners[np.repeat(bad, sizes), col] = -1
                if self.report is not None:
                    self.report.warning(Code.MESH_VERTEX_UNREADABLE,
                                        f"{int(bad.sum())} {kind} element(s) lost their "
                                        f"{name} references ({name} not readable)", where)
        return ~drop, corners

    def copy(self, block) -> None:
        doc, out = self.doc, self.out
        kind = {"fo": "f"}.get(block.kind, block.kind)
        data = doc.points if kind == "p" else doc.lines if kind == "l" else doc.faces
        lo, hi = block.start, block.stop
        if hi <= lo:
            return
        c0, c1 = data.offsets[lo], data.offsets[hi]
        offs = data.offsets[lo:hi + 1] - c0
        keep, corners = self._screen(block, kind, data.corners[c0:c1], offs)
        used = corners[np.repeat(keep, np.diff(offs))]
        _lazy_map(doc.v, self.vmap, used[:, 0], out, "v", doc.v_color, doc.v_arity)
        _lazy_map(doc.vt, self.vtmap, used[:, 1], out, "vt", arity=doc.vt_arity)
        _lazy_map(doc.vn, self.vnmap, used[:, 2], out, "vn")
        mapped = np.stack([_look(self.vmap, corners[:, 0]), _look(self.vtmap, corners[:, 1]),
                           _look(self.vnmap, corners[:, 2])], 1)
        k = lo
        while k < hi:
            j = k
            while j < hi and data.state[j] == data.state[k]:
                j += 1
            rows: list[np.ndarray] = []
            if keep[k - lo:j - lo].any():
                use_state(out, doc.states[int(data.state[k])])
            for e in range(k, j):
                if not keep[e - lo]:
                    continue
                r = mapped[offs[e - lo]:offs[e - lo + 1]]
                if kind == "f" and self.triangulate and len(r) > 3:
                    c = corners[offs[e - lo]:offs[e - lo + 1]]
                    tris = triangulate_polygon(doc.v[c[:, 0], :3], self.tol)
                    rows.extend(r[t] for t in tris)
                else:
                    rows.append(r)
            if rows:
                add_rows(out, kind, rows)
            k = j


def add_rows(out: Document, kind: str, rows: list) -> None:
    """Append polygon elements with their own v/vt/vn corner rows."""
    add = getattr(out, "add_polygons", None) or getattr(out, "_add_polygons", None)
    if add is not None:
        add(kind, rows)
        return
    for r in rows:  # pragma: no cover - fallback for a builder without the bulk method
        if kind == "f":
            out.add_face(r[:, 0], r[:, 1], r[:, 2])
        elif kind == "l":
            out.add_line(r[:, 0], r[:, 1])
        else:
            out.add_points(r[:, 0])


def add_triangles(out: Document, corners: np.ndarray) -> None:
    """Append triangles (m, 3, 3) of v/vt/vn corner references in the current state, in
    one block (the model's ``add_faces`` builds one small array per face)."""
    m = len(corners)
    if m == 0:
        return
    sid = out.intern_state(out.current_state)
    start, stop = out.faces.extend(np.asarray(corners, dtype=np.int64).reshape(-1, 3),
                                   np.full(m, 3), np.full(m, sid), np.zeros(m))
    last = out.items[-1] if out.items else None
    if isinstance(last, PolygonBlock) and last.kind == "f" and last.stop == start:
        last.stop = stop
    else:
        out.append(PolygonBlock("f", start, stop))
