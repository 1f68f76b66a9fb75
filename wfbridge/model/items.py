"""The statement items of a document that are not free-form elements.

Comments, raw (kept) statements, attribute statements, the vertex and polygon
blocks that point into the document's arrays, ``call``, ``csh``, superseded 2.11
elements and ``con``. Each has ``key()``: what :meth:`Document.equals` compares.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..diagnostics import NOWHERE, Location
from .state import DEFAULT_STATE, State


def _f(x: float) -> float | str:
    x = float(x)
    return "nan" if x != x else x


def _values_key(values) -> tuple:
    if isinstance(values, np.ndarray):
        return tuple(_f(x) for x in values.tolist())
    return tuple(_f(x) if isinstance(x, float) else x for x in values)



@dataclass(eq=False, slots=True)
class Comment:
    """A ``#`` comment; ``text`` is what follows the ``#``."""

    text: str
    location: Location = NOWHERE

    def key(self) -> tuple:
        return ("#", self.text)


@dataclass(eq=False, slots=True)
class RawStatement:
    """A statement kept as it was: unknown keyword, or a malformed statement in lenient mode.

    ``text`` is the whole statement (continuations joined with a space).
    """

    keyword: str
    text: str
    location: Location = NOWHERE

    def key(self) -> tuple:
        return ("raw", self.text)


@dataclass(eq=False, slots=True)
class Attribute:
    """A state statement (``g``, ``usemtl``, ``cstype``, ``deg``, ``ctech`` ...).

    ``values`` are typed: str for names and keywords, int or float for numbers.
    """

    keyword: str
    values: tuple[Any, ...]
    location: Location = NOWHERE

    def key(self) -> tuple:
        return (self.keyword, _values_key(self.values))


@dataclass(eq=False, slots=True)
class VertexBlock:
    """A run of ``v``/``vt``/``vn``/``vp`` statements: rows start..stop of that array."""

    kind: str
    start: int
    stop: int
    location: Location = NOWHERE

    def key(self) -> tuple:
        return ("vblock", self.kind, self.start, self.stop)


@dataclass(eq=False, slots=True)
class PolygonBlock:
    """A run of ``f``/``fo``/``l``/``p`` statements: elements start..stop of that array."""

    kind: str
    start: int
    stop: int
    location: Location = NOWHERE

    def key(self) -> tuple:
        return ("pblock", self.kind, self.start, self.stop)


@dataclass(eq=False, slots=True)
class Call:
    """``call file args``; ``items`` holds what the called file contributed (may be empty)."""

    filename: str
    args: tuple[str, ...] = ()
    items: list = field(default_factory=list)
    resolved: str | None = None
    location: Location = NOWHERE

    def key(self) -> tuple:
        return ("call", self.filename, self.args, tuple(i.key() for i in self.items))


@dataclass(eq=False, slots=True)
class Csh:
    """``csh command``; kept, never run unless the caller allows it."""

    command: str
    location: Location = NOWHERE

    @property
    def ignore_errors(self) -> bool:
        return self.command.startswith("-")

    def key(self) -> tuple:
        return ("csh", self.command)


@dataclass(eq=False, slots=True)
class SupersededElement:
    """A superseded 2.11 element: ``bzp``, ``bsp``, ``cdp`` (16 refs) or ``cdc`` (N >= 4 refs)."""

    keyword: str
    cv: np.ndarray
    state: State = DEFAULT_STATE
    location: Location = NOWHERE

    def key(self) -> tuple:
        return (self.keyword, tuple(int(i) for i in self.cv))


@dataclass(eq=False, slots=True)
class Connection:
    """``con``: surfaces ``surf1``/``surf2`` joined along curv2 ``curve1``/``curve2``.

    Indices are 0-based into ``doc.surfaces`` and ``doc.curves2d``.
    """

    surf1: int
    q0_1: float
    q1_1: float
    curve1: int
    surf2: int
    q0_2: float
    q1_2: float
    curve2: int
    location: Location = NOWHERE

    def key(self) -> tuple:
        return ("con", self.surf1, _f(self.q0_1), _f(self.q1_1), self.curve1,
                self.surf2, _f(self.q0_2), _f(self.q1_2), self.curve2)


# the names these classes had before (kept for existing imports)
Raw = RawStatement
Legacy = SupersededElement
Connect = Connection
