"""A document builder that gathers the vertices and writes them at the end.

``Document.add_vertices`` concatenates the whole vertex array on every call, so
adding the poles of thousands of faces one face at a time costs quadratic time.
:class:`DeferredDocument` takes the same calls, hands out placeholders for the
vertex references, and :meth:`DeferredDocument.build` writes one ``v`` block and
one ``vp`` block per arity (3 or 4 numbers; 2 or 3) before replaying the
statements with the real 0-based references.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from wfbridge.model import Document


class Rows(NamedTuple):
    """A placeholder for the references of rows added with :meth:`DeferredDocument.rows`."""

    kind: str
    arity: int
    start: int
    stop: int


class DeferredDocument:
    """Records builder calls (``comment``, ``set``, ``use``, ``add_*``) for one
    :class:`~wfbridge.model.Document`; see the module doc."""

    def __init__(self) -> None:
        self._head: list[str] = []
        self._ops: list[tuple[str, tuple, dict[str, Any]]] = []
        self._rows: dict[tuple[str, int], list[np.ndarray]] = {}
        self._count: dict[tuple[str, int], int] = {}
        self.material: str | None = None

    def comment(self, text: str) -> None:
        if self._ops:
            self._ops.append(("comment", (text,), {}))
        else:
            self._head.append(text)

    def set(self, keyword: str, *values) -> None:
        if keyword == "usemtl":
            self.material = str(values[0]) if values else None
        self._ops.append(("set", (keyword, *values), {}))

    def use(self, **kw) -> None:
        self._ops.append(("use", (), kw))

    def rows(self, kind: str, data) -> Rows:
        """Vertices of one kind (``v`` or ``vp``); their references come from build()."""
        data = np.atleast_2d(np.asarray(data, dtype=np.float64))
        key = (kind, int(data.shape[1]))
        start = self._count.get(key, 0)
        self._rows.setdefault(key, []).append(data)
        self._count[key] = start + len(data)
        return Rows(kind, key[1], start, start + len(data))

    def call(self, method: str, *args, **kw) -> None:
        """A ``Document`` method to replay (``add_curve2d``, ``add_surface``,
        ``add_curve``, ``add_points``, ``add_connect``); Rows become references."""
        self._ops.append((method, args, kw))

    def build(self) -> Document:
        doc = Document()
        for text in self._head:
            doc.comment(text)
        offsets: dict[tuple[str, int], int] = {}
        for kind in ("v", "vp"):
            for key in sorted(k for k in self._rows if k[0] == kind):
                offsets[key], _ = doc.add_vertices(kind, np.concatenate(self._rows[key]))
        def refs(a):
            if not isinstance(a, Rows):
                return a
            start = offsets[(a.kind, a.arity)]
            return np.arange(start + a.start, start + a.stop)

        for method, args, kw in self._ops:
            getattr(doc, method)(*(refs(a) for a in args),
                                 **{key: refs(v) for key, v in kw.items()})
        return doc
