"""Lexer: physical lines to statements, with path, line and column of every token.

* ``\\`` at the end of a line continues the statement on the next line; the
  statement reports its first physical line.
* ``#`` at the start of a token starts a comment to the end of the line
  (``f 1 2 3 # note``). A line that holds only a comment is a comment statement.
* Tokens are separated by spaces or tabs; ``\\r\\n`` and ``\\n`` both end lines. A
  carriage return anywhere else is white space too (lines are only ever split at
  ``\\n``), so that no token and no comment carries one.
* A ``\\`` before a comment (``g a \\ # note``) does not continue the line (the line
  does not end in it); it is dropped and the statement is flagged, so that what is
  written back cannot turn into a continuation.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass, field


@dataclass(slots=True)
class Token:
    text: str
    line: int
    col: int


@dataclass(slots=True)
class Statement:
    """One logical statement.

    Attributes:
        keyword: the first token ("" for a comment-only statement).
        args: the remaining tokens.
        line: first physical line (1-based).
        tokens: every token including the keyword, each with its own line and column.
        comment: the text after ``#`` if the statement carried one, else None.
        continued_at_eof: the last line ended with a ``\\``.
        dangling_backslash: a ``\\`` stood before a comment and was dropped.
    """

    keyword: str
    args: list[str]
    line: int
    toks: list[Token] | None
    comment: str | None = None
    continued_at_eof: bool = False
    dangling_backslash: bool = False
    raw: str | None = field(default=None, repr=False, compare=False)

    @property
    def tokens(self) -> list[Token]:
        """Every token with its line and column (made on first use for a plain line)."""
        toks = self.toks
        if toks is None:
            toks = []
            _split(self.raw or "", self.line, toks)
            self.toks = toks
        return toks

    @property
    def text(self) -> str:
        """The statement as one line, tokens joined by single spaces."""
        if self.toks is None:
            return " ".join((self.keyword, *self.args))
        return " ".join(t.text for t in self.toks)

    def rest(self) -> str:
        """Everything after the keyword, as a string (names with spaces)."""
        return " ".join(self.args)

    def col(self, arg_index: int) -> int:
        """Column of argument ``arg_index`` (0-based), or of the keyword for -1."""
        k = arg_index + 1
        if k == 0 and self.toks is None and self.raw is not None:
            return len(self.raw) - len(self.raw.lstrip(" ")) + 1  # a plain line's keyword
        if 0 <= k < len(self.tokens):
            return self.tokens[k].col
        return self.tokens[0].col if self.tokens else 1


def _split(text: str, lineno: int, out: list[Token]) -> str | None:
    """Append the tokens of one physical line; return the comment text if any."""
    n = len(text)
    i = 0
    while i < n:
        c = text[i]
        if c == " " or c == "\t" or c == "\f" or c == "\v" or c == "\r":
            i += 1
            continue
        if c == "#":
            return text[i + 1:].replace("\r", " ")
        j = i
        while j < n and text[j] not in " \t\f\v\r":
            j += 1
        out.append(Token(text[i:j], lineno, i + 1))
        i = j
    return None


# a line without these is one whole statement whose tokens are its space-separated words
_NOT_PLAIN = re.compile("[#\\\\\t\f\v\r]")


def plain_words(raw: str) -> list[str] | None:
    """The words (keyword first) of a plain line: one without comment, continuation,
    carriage return or white space but spaces; None for any other line (blank lines
    included)."""
    if _NOT_PLAIN.search(raw) is not None:
        return None
    words = raw.split(" ")
    if "" in words:
        words = [w for w in words if w]
        if not words:
            return None
    return words


def plain_statement(raw: str, lineno: int) -> Statement | None:
    """The statement of a plain line (:func:`plain_words`; its tokens with their columns
    are made when asked for); None for any other line."""
    words = plain_words(raw)
    if words is None:
        return None
    return Statement(words[0], words[1:], lineno, None, raw=raw)


def lex(text: str, plain: bool = True) -> Iterator[Statement]:
    """Yield the statements of ``text`` in order (blank lines yield nothing).

    Args:
        plain: make the statements of plain lines (:func:`plain_statement`) by one split,
            their tokens when asked for (False: every line token by token, as before).
    """
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    tokens: list[Token] = []
    first = 0
    comment: str | None = None
    dangling = False
    for idx, raw in enumerate(lines):
        lineno = idx + 1
        if raw.endswith("\r"):
            raw = raw[:-1]
        if not tokens:
            if plain:
                st = plain_statement(raw, lineno)
                if st is not None:
                    yield st
                    continue
            first = lineno
        line_comment = _split(raw, lineno, tokens)
        if line_comment is not None:
            comment = line_comment if comment is None else comment + " " + line_comment
            if tokens and tokens[-1].line == lineno and tokens[-1].text.endswith("\\"):
                last = tokens.pop()
                if last.text != "\\":
                    tokens.append(Token(last.text[:-1], last.line, last.col))
                dangling = True
        continued = (
            line_comment is None and bool(tokens) and tokens[-1].line == lineno
            and tokens[-1].text.endswith("\\")
        )
        if continued:
            last = tokens[-1]
            if last.text == "\\":
                tokens.pop()
            else:
                tokens[-1] = Token(last.text[:-1], last.line, last.col)
            if idx + 1 < len(lines):
                continue
            yield _make(tokens, first, comment, True, dangling)
            tokens, comment, dangling = [], None, False
            continue
        if tokens or comment is not None:
            yield _make(tokens, first, comment, False, dangling)
        tokens, comment, dangling = [], None, False


def _make(tokens: list[Token], first: int, comment: str | None, eof: bool,
          dangling: bool = False) -> Statement:
    if tokens:
        return Statement(tokens[0].text, [t.text for t in tokens[1:]], first, tokens, comment,
                         eof, dangling)
    return Statement("", [], first, [], comment, eof, dangling)
