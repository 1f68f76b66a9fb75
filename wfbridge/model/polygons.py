"""Polygon elements (faces, lines, points) as flat arrays."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np


def append_rows(holder: object, name: str, new: np.ndarray) -> np.ndarray:
    """The array attribute ``name`` of ``holder`` followed by the rows ``new``, as a
    view of the head of a buffer kept in ``holder._spare`` (reallocated to twice the
    need when full), so appending one call at a time costs O(total) in all.

    The caller stores the result back as the attribute. An attribute replaced from
    outside (not a view of the head of its buffer) is copied into a new buffer;
    views taken earlier keep their values (only rows past them are written)."""
    view = getattr(holder, name)
    spare = holder.__dict__.setdefault("_spare", {})
    buf = spare.get(name)
    n, k = len(view), len(new)
    dtype = np.result_type(view, new)
    if buf is None or view.base is not buf or buf.dtype != dtype or len(buf) < n + k \
            or view.__array_interface__["data"][0] != buf.__array_interface__["data"][0]:
        grown = np.empty((max(2 * (n + k), 16), *view.shape[1:]), dtype=dtype)
        grown[:n] = view
        spare[name] = buf = grown
    buf[n:n + k] = new
    return buf[:n + k]


@dataclass(eq=False)
class PolygonData:
    """Polygon elements of one kind, as flat arrays.

    Attributes:
        corners: (N, 3) int64, per corner the 0-based v, vt, vn index, -1 when absent
            (lines use v, vt; points use v).
        offsets: (n + 1,) int64; element k has corners offsets[k]:offsets[k + 1].
        state: (n,) int32 index into ``Document.states``.
        line: (n,) int64, the element's first physical line (0 when built in code).
    """

    corners: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))
    offsets: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.int64))
    state: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int32))
    line: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def __len__(self) -> int:
        return len(self.offsets) - 1

    @property
    def sizes(self) -> np.ndarray:
        return np.diff(self.offsets)

    def element(self, k: int) -> np.ndarray:
        """(m, 3) corners of element k."""
        return self.corners[self.offsets[k]:self.offsets[k + 1]]

    def __iter__(self) -> Iterator[np.ndarray]:
        for k in range(len(self)):
            yield self.element(k)

    def extend(self, corners: np.ndarray, sizes: np.ndarray, state: np.ndarray,
               line: np.ndarray) -> tuple[int, int]:
        """Append elements: ``corners`` (N, 3) for ``sizes`` (n,) elements, their states
        and lines; returns (first, stop) element indices.

        Amortised: each array grows in a buffer of twice the size it needs, so appending
        elements one call at a time costs O(total), not O(total ** 2). The attributes
        stay plain arrays (views of the head of their buffer); one that is replaced from
        outside is copied into a new buffer on the next call."""
        start = len(self)
        corners = np.asarray(corners, dtype=np.int64).reshape(-1, 3)
        sizes = np.asarray(sizes, dtype=np.int64).reshape(-1)
        ends = self.offsets[-1] + np.cumsum(sizes)
        self.corners = self._grown("corners", corners)
        self.offsets = self._grown("offsets", ends)
        self.state = self._grown("state", np.asarray(state, dtype=np.int32).reshape(-1))
        self.line = self._grown("line", np.asarray(line, dtype=np.int64).reshape(-1))
        return start, len(self)

    def _grown(self, name: str, new: np.ndarray) -> np.ndarray:
        return append_rows(self, name, new)

    def __getstate__(self) -> dict:
        """Pickled without the spare room of the buffers."""
        return {k: v for k, v in self.__dict__.items() if k != "_spare"}

    def equals(self, other: PolygonData, lines: bool = False) -> bool:
        return (
            np.array_equal(self.corners, other.corners)
            and np.array_equal(self.offsets, other.offsets)
            and (not lines or np.array_equal(self.line, other.line))
        )
