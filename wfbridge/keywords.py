"""The statement table: every OBJ keyword wfbridge reads, its kind and its arity.

One table for the model (which keywords are attributes, vertex or polygon kinds),
the reader (dispatch and argument counts), the scanner's stop list (every keyword
it must hand back to the general reader) and the writer. A new statement is added
here first; docs/reference.md describes each one.
"""

from __future__ import annotations

from dataclasses import dataclass

# kinds of statement
VERTEX = "vertex"
POLYGON = "polygon"
ATTRIBUTE = "attribute"
ELEMENT = "element"
BODY = "body"
CONNECT = "connect"
LEGACY = "legacy"
CALL = "call"
CSH = "csh"


@dataclass(frozen=True, slots=True)
class Keyword:
    """One statement keyword.

    Attributes:
        name: the keyword as written.
        kind: one of the kind names above (``"vertex"``, ``"attribute"`` ...).
        min_args: the fewest arguments it takes.
        max_args: the most (None: no bound other than ``Limits.max_statement_args``).
    """

    name: str
    kind: str
    min_args: int = 0
    max_args: int | None = None


VERTEX_KEYWORDS = ("v", "vt", "vn", "vp")
POLYGON_KEYWORDS = ("f", "fo", "l", "p")
# Attribute statements: they set state and are written back as they were read.
FREEFORM_ATTRIBUTES = ("cstype", "deg", "bmat", "step")
STATE_ATTRIBUTES = (
    "g", "s", "mg", "o", "bevel", "c_interp", "d_interp", "lod", "usemtl", "mtllib",
    "usemap", "maplib", "shadow_obj", "trace_obj", "ctech", "stech", "res",
)
ATTRIBUTE_KEYWORDS = FREEFORM_ATTRIBUTES + STATE_ATTRIBUTES
ELEMENT_KEYWORDS = ("curv", "curv2", "surf")
LOOP_KEYWORDS = ("trim", "hole", "scrv")
BODY_KEYWORDS = ("parm", *LOOP_KEYWORDS, "sp", "end")
LEGACY_KEYWORDS = ("bzp", "bsp", "cdp", "cdc")
# attributes whose values are a list of names (a name cannot hold white space)
NAME_LIST_KEYWORDS = ("g", "mtllib", "maplib")
ON_OFF_KEYWORDS = ("bevel", "c_interp", "d_interp")

# the allowed numbers of values of each vertex statement
VERTEX_ARITIES = {"v": (3, 4, 6, 7), "vt": (1, 2, 3), "vn": (3,), "vp": (1, 2, 3)}

_ATTRIBUTE_ARGS: dict[str, tuple[int, int | None]] = {
    "cstype": (1, 2), "deg": (1, 2), "bmat": (2, None), "step": (1, 2),
    "g": (0, None), "s": (1, 1), "mg": (1, 2), "o": (0, None),
    "bevel": (1, 1), "c_interp": (1, 1), "d_interp": (1, 1), "lod": (1, 1),
    "usemtl": (1, None), "mtllib": (1, None), "usemap": (1, None), "maplib": (1, None),
    "shadow_obj": (1, None), "trace_obj": (1, None), "ctech": (1, None),
    "stech": (1, None), "res": (2, 2),
}


def _table() -> dict[str, Keyword]:
    rows: list[Keyword] = []
    rows += [Keyword(k, VERTEX, min(VERTEX_ARITIES[k]), max(VERTEX_ARITIES[k]))
             for k in VERTEX_KEYWORDS]
    rows += [Keyword(k, POLYGON, n) for k, n in (("p", 1), ("l", 2), ("f", 3), ("fo", 3))]
    rows += [Keyword(k, ATTRIBUTE, *_ATTRIBUTE_ARGS[k]) for k in ATTRIBUTE_KEYWORDS]
    rows += [Keyword(k, ELEMENT, n) for k, n in (("curv", 4), ("curv2", 2), ("surf", 5))]
    rows += [Keyword("parm", BODY, 3)]
    rows += [Keyword(k, BODY, 3) for k in LOOP_KEYWORDS]
    rows += [Keyword("sp", BODY, 1), Keyword("end", BODY, 0, 0)]
    rows += [Keyword("con", CONNECT, 8, 8)]
    rows += [Keyword(k, LEGACY, 16, 16) for k in ("bzp", "bsp", "cdp")]
    rows += [Keyword("cdc", LEGACY, 4)]
    rows += [Keyword("call", CALL, 1), Keyword("csh", CSH, 0)]
    return {row.name: row for row in rows}


KEYWORDS: dict[str, Keyword] = _table()
"""Every keyword, in the order the reader has always dispatched them."""


def kind_of(keyword: str) -> str | None:
    """The kind of a keyword, None for one wfbridge does not know (kept raw)."""
    row = KEYWORDS.get(keyword)
    return None if row is None else row.kind


def scanner_stop_keywords(fast: tuple[str, ...]) -> list[str]:
    """The keywords a scanner that parses ``fast`` itself must stop at: every known
    keyword but its own and the attribute statements (single-line state statements
    do not stop it: it defers them to the general reader, in file order)."""
    return [k for k, row in KEYWORDS.items() if row.kind != ATTRIBUTE and k not in fast]


# the characters that separate tokens on a line (the lexer's; not Python's str.split,
# which also splits at \x1c-\x1f and other Unicode spaces)
SEPARATORS = " \t\f\v\r"


def words(text: str) -> list[str]:
    """``text`` split into tokens as the lexer splits a line."""
    out: list[str] = []
    word: list[str] = []
    for c in text:
        if c in SEPARATORS:
            if word:
                out.append("".join(word))
                word = []
        else:
            word.append(c)
    if word:
        out.append("".join(word))
    return out
