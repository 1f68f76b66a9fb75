"""Polygon elements (faces, lines, points) as flat arrays."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np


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
        start = len(self)
        corners = np.asarray(corners, dtype=np.int64).reshape(-1, 3)
        sizes = np.asarray(sizes, dtype=np.int64)
        self.corners = np.concatenate([self.corners, corners])
        self.offsets = np.concatenate([self.offsets, self.offsets[-1] + np.cumsum(sizes)])
        self.state = np.concatenate([self.state, np.asarray(state, dtype=np.int32)])
        self.line = np.concatenate([self.line, np.asarray(line, dtype=np.int64)])
        return start, len(self)

    def equals(self, other: PolygonData, lines: bool = False) -> bool:
        return (
            np.array_equal(self.corners, other.corners)
            and np.array_equal(self.offsets, other.offsets)
            and (not lines or np.array_equal(self.line, other.line))
        )
