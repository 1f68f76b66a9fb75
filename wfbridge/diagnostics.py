"""Diagnostics: stable codes, severities, the report and the exception tree.

Codes come in bands (as ezdxf's ``AuditError``):

* 1xx syntax and statements
* 2xx references
* 3xx free-form consistency
* 4xx trimming, special curves and connectivity
* 5xx B-rep kernel (``wfbridge.converters``)
* 6xx mesh (``wfbridge.converters``)
* 7xx engines: native engine work that did not come back (``wfbridge.converters.engine``)
* 8xx files, ``call``, ``csh`` and resource limits

Tests assert codes, never message text. ``docs/format.md`` carries the table,
generated from this enum by ``python -m wfbridge.diagnostics``.
"""

from __future__ import annotations

import enum
import logging
from collections.abc import Iterator
from dataclasses import dataclass, field

logger = logging.getLogger("wfbridge")


class Code(enum.IntEnum):
    """Stable diagnostic codes. Never renumber; only add."""

    # 1xx syntax and statements
    UNKNOWN_STATEMENT = 101
    BAD_NUMBER = 102
    ARG_COUNT = 103
    BAD_ARGUMENT = 104
    MIXED_FACE_FORMS = 105
    BAD_REFERENCE = 106
    CONTINUATION_AT_EOF = 107
    OUTSIDE_BODY = 108
    INSIDE_BODY = 109
    MISSING_END = 110
    END_WITHOUT_ELEMENT = 111
    NESTED_ELEMENT = 112
    BAD_ENCODING = 113
    SUPERSEDED = 114
    WRONG_BODY_STATEMENT = 115
    DANGLING_BACKSLASH = 116

    # 2xx references
    REF_ZERO = 201
    REF_OUT_OF_RANGE = 202
    ELEMENT_REF_OUT_OF_RANGE = 203

    # 3xx free-form consistency
    MISSING_CSTYPE = 301
    MISSING_DEGREE = 302
    MISSING_BMAT = 303
    MISSING_STEP = 304
    MISSING_PARM = 305
    COUNT_MISMATCH = 306
    BMAT_SIZE = 307
    DEGREE_TOO_HIGH = 308
    BAD_DEGREE = 309
    PARM_DECREASING = 310
    PARM_NOT_STRICT = 311
    KNOT_MULTIPLICITY = 312
    RANGE_OUTSIDE = 313
    WEIGHT_NONPOSITIVE = 314
    CARDINAL_DEGREE = 315
    TOO_FEW_POINTS = 316
    EMPTY_RANGE = 317
    STEP_INVALID = 318

    # 4xx trimming, special curves, connectivity
    LOOP_NOT_CLOSED = 401
    LOOP_GAP = 402
    LOOP_OUTSIDE_RANGE = 403
    PIECE_OUTSIDE_CURVE = 404
    SP_DIMENSION = 405
    CON_EMPTY_RANGE = 406
    CON_MISMATCH = 407
    PIECE_NOT_EVALUABLE = 408
    LOOP_SELF_INTERSECTS = 409
    SP_OUTSIDE_RANGE = 410
    LOOP_ACROSS_SEAM = 411

    # 5xx B-rep kernel
    BREP_SURFACE_FAILED = 501
    BREP_TRIM_FAILED = 502
    BREP_FACE_INVALID = 503
    BREP_FIXED = 504
    BREP_SEW = 505
    BREP_WRITE_FAILED = 506
    BREP_POLYGON_NONPLANAR = 507
    BREP_MATERIAL_LIBRARY = 508
    BREP_CON_MISMATCH = 509
    BREP_CURVE_FAILED = 510
    IMPORT_READ_FAILED = 511
    IMPORT_SURFACE_INEXACT = 512
    IMPORT_PCURVE_COMPUTED = 513
    IMPORT_NOT_CONVERTED = 514
    IMPORT_NAME_CHANGED = 515
    BREP_EMPTY = 516
    BREP_DISCONTINUOUS = 517
    IMPORT_NO_SURFACE = 518  # a face without a surface (a mesh-only face): left out
    IMPORT_NOT_FINITE = 519  # a nan or inf number: the element is left out
    IMPORT_NO_GEOMETRY = 520  # products but no faces, edges or vertices to write

    # 6xx mesh
    MESH_TESSELLATION_FAILED = 601
    MESH_TRIM_FAILED = 602
    MESH_CLEAN_STEP = 603
    MESH_NOT_MANIFOLD = 604
    MESH_WRITE_FAILED = 605
    RENDER_FAILED = 606
    RENDER_EMPTY = 607
    MESH_NOTHING_TO_CONVERT = 608
    MESH_VERTEX_UNREADABLE = 609
    MESH_BUDGET_EXCEEDED = 610

    # 7xx engines (native code run in a supervised child process)
    ENGINE_CRASHED = 701  # the child died by a signal (SIGSEGV, SIGABRT, ...)
    ENGINE_TIMEOUT = 702  # past Limits.engine_seconds (wall) or engine_cpu_seconds
    ENGINE_OUT_OF_MEMORY = 703  # past Limits.engine_memory_bytes, or the system's memory
    ENGINE_FAILED = 704  # the child's result could not be passed back

    # 8xx files, call, csh, limits
    CALL_OUTSIDE_ROOT = 801
    CALL_CYCLE = 802
    CALL_DEPTH = 803
    CALL_NOT_FOUND = 804
    CALL_MOD_UNSUPPORTED = 805
    CSH_NOT_RUN = 806
    CSH_FAILED = 807
    LIMIT_EXCEEDED = 808
    FILE_UNREADABLE = 809
    CALL_ARGUMENT_MISSING = 810
    CSH_RAN = 811
    OPTION_INVALID = 812
    EXTRA_MISSING = 813
    WORKER_FAILED = 814
    FILE_UNWRITABLE = 815
    OUTPUT_IS_INPUT = 816
    FILE_NOT_COPIED = 817  # batch: an .mtl or texture map an output names, not copied
    FILE_NOT_TEXT = 818  # an input that is not text (binary data)
    INPUT_OUTSIDE_ROOT = 819  # batch: a file found in an input folder resolves outside it
    FILE_NOT_OBJ = 820  # an input in another format (STEP, IGES, STL, PLY, glTF, ...)
    FILE_TRAILING_NUL = 821  # warning: NUL bytes after the text, skipped
    FILE_EMPTY = 822  # warning: an input with no statement (0 bytes, or white space only)

    # Clearer names for existing codes. These are IntEnum aliases: Code.BMAT_STEP_MISSING
    # is Code.MISSING_STEP, and .name, the printed diagnostics, the corpus manifest and
    # the code table keep the first name (iterating Code skips aliases).
    BMAT_STEP_MISSING = 304  # MISSING_STEP: a bmatrix element without its step
    BMAT_STEP_INVALID = 318  # STEP_INVALID: the bmatrix step, not the STEP format
    MIXED_REFERENCE_FORMS = 105  # MIXED_FACE_FORMS: fires for f, l and surf alike
    PARM_REPEATED = 311  # PARM_NOT_STRICT
    CONTROL_POINT_COUNT = 306  # COUNT_MISMATCH
    KNOT_MULTIPLICITY_TOO_HIGH = 312  # KNOT_MULTIPLICITY

    @property
    def band(self) -> str:
        return _BANDS[self.value // 100]


_BANDS = {
    1: "syntax",
    2: "references",
    3: "free-form",
    4: "trimming",
    5: "brep",
    6: "mesh",
    7: "engine",
    8: "files",
}


class Severity(enum.Enum):
    ERROR = "error"
    WARNING = "warning"
    FIX = "fix"


@dataclass(frozen=True, slots=True)
class Location:
    """Where something is: path (or ``"<string>"``), 1-based line and column, and the
    element (``"surf 3"``) when the place is inside one. Line and column 0 mean the
    whole file."""

    path: str = "<string>"
    line: int = 0
    col: int = 0
    element: str = ""

    def __str__(self) -> str:
        return f"{self.path}:{self.line}:{self.col}"


NOWHERE = Location()


@dataclass(frozen=True, slots=True)
class Diagnostic:
    code: Code
    severity: Severity
    message: str
    location: Location = NOWHERE

    def __str__(self) -> str:
        return (
            f"{self.location}: {self.severity.value} {self.code.name}({int(self.code)}): "
            f"{self.message}"
        )

    def as_dict(self) -> dict:
        return {
            "path": self.location.path,
            "line": self.location.line,
            "col": self.location.col,
            "severity": self.severity.value,
            "code": int(self.code),
            "name": self.code.name,
            "message": self.message,
            **({"element": self.location.element} if self.location.element else {}),
        }


@dataclass
class Report:
    """Errors (not fixable), fixes (what was changed, and why) and warnings, kept apart."""

    errors: list[Diagnostic] = field(default_factory=list)
    fixes: list[Diagnostic] = field(default_factory=list)
    warnings: list[Diagnostic] = field(default_factory=list)

    def add(self, diagnostic: Diagnostic) -> None:
        {
            Severity.ERROR: self.errors,
            Severity.FIX: self.fixes,
            Severity.WARNING: self.warnings,
        }[diagnostic.severity].append(diagnostic)
        logger.debug("%s", diagnostic)

    def error(self, code: Code, message: str, location: Location = NOWHERE) -> None:
        self.add(Diagnostic(code, Severity.ERROR, message, location))

    def warning(self, code: Code, message: str, location: Location = NOWHERE) -> None:
        self.add(Diagnostic(code, Severity.WARNING, message, location))

    def fix(self, code: Code, message: str, location: Location = NOWHERE) -> None:
        self.add(Diagnostic(code, Severity.FIX, message, location))

    def extend(self, other: Report) -> None:
        self.errors.extend(other.errors)
        self.fixes.extend(other.fixes)
        self.warnings.extend(other.warnings)

    def counts(self) -> tuple[int, int, int]:
        """How many errors, fixes and warnings it holds: a mark for :meth:`since`."""
        return len(self.errors), len(self.fixes), len(self.warnings)

    def since(self, counts: tuple[int, int, int]) -> list[Diagnostic]:
        """The errors, fixes and warnings added after ``counts`` (:meth:`counts`), in
        that order."""
        return [d for kind, k in zip((self.errors, self.fixes, self.warnings), counts,
                                     strict=True) for d in kind[k:]]

    def __iter__(self) -> Iterator[Diagnostic]:
        """All diagnostics in file order (path, line, column)."""
        items = [*self.errors, *self.fixes, *self.warnings]
        return iter(sorted(items, key=lambda d: (d.location.path, d.location.line,
                                                 d.location.col)))

    def __len__(self) -> int:
        return len(self.errors) + len(self.fixes) + len(self.warnings)

    @property
    def ok(self) -> bool:
        return not self.errors

    def codes(self) -> set[Code]:
        return {d.code for d in self}

    def has(self, code: Code) -> bool:
        return any(d.code == code for d in self)


class WfbridgeError(Exception):
    """Root of every error wfbridge raises on purpose.

    Attributes:
        diagnostic: the diagnostic behind the error, when there is one.
    """

    def __init__(self, message: str, diagnostic: Diagnostic | None = None):
        super().__init__(message)
        self.diagnostic = diagnostic

    @property
    def code(self) -> Code | None:
        return self.diagnostic.code if self.diagnostic else None

    @property
    def location(self) -> Location:
        return self.diagnostic.location if self.diagnostic else NOWHERE


class ObjSyntaxError(WfbridgeError, ValueError):
    """A statement that cannot be read (1xx)."""


class ObjReferenceError(WfbridgeError, IndexError):
    """A vertex or element reference that does not resolve (2xx)."""


class FreeformError(WfbridgeError, ValueError):
    """Free-form data that is inconsistent (3xx, 4xx)."""


class ObjFileError(WfbridgeError, OSError):
    """A file that cannot be read or is refused (8xx)."""


class ObjSecurityError(ObjFileError, PermissionError):
    """A ``call`` or ``csh`` refused for safety (8xx)."""


class ConversionError(WfbridgeError, RuntimeError):
    """A conversion to an engine failed (5xx, 6xx)."""


class MissingExtraError(WfbridgeError, ImportError):
    """An optional dependency is not installed; the message names the install command."""


_SECURITY = {Code.CALL_OUTSIDE_ROOT, Code.CALL_CYCLE, Code.CALL_DEPTH, Code.LIMIT_EXCEEDED}


def exception_for(diagnostic: Diagnostic, cls: type[WfbridgeError] | None = None
                  ) -> WfbridgeError:
    """The exception for this diagnostic: ``cls`` when given, else the class of its band
    (what a strict read raises)."""
    if cls is not None:
        return cls(str(diagnostic), diagnostic)
    band = diagnostic.code.value // 100
    if diagnostic.code in _SECURITY:
        cls = ObjSecurityError
    elif band == 1:
        cls = ObjSyntaxError
    elif band == 2:
        cls = ObjReferenceError
    elif band in (3, 4):
        cls = FreeformError
    elif band in (5, 6, 7):
        cls = ConversionError
    else:
        cls = ObjFileError
    return cls(str(diagnostic), diagnostic)


def make_error(code: Code, message: str, location: Location = NOWHERE, *,
               cls: type[WfbridgeError] | None = None) -> WfbridgeError:
    """The one error factory: an exception that carries its code and location.

    Every error wfbridge raises on purpose is built here (``raise make_error(...)``),
    so a catcher re-emits ``exc.diagnostic`` instead of guessing a code from context.
    ``cls`` picks the exception class where the band's default does not fit (for
    example ``ConversionError`` for a freeform failure met during a conversion).
    """
    return exception_for(Diagnostic(code, Severity.ERROR, message, location), cls)


def diagnostic_of(exc: BaseException, code: Code, location: Location = NOWHERE
                  ) -> Diagnostic:
    """The diagnostic an exception carries, or an error with ``code`` at ``location``
    made from its text (for exceptions raised by engines, not by wfbridge)."""
    if isinstance(exc, WfbridgeError) and exc.diagnostic is not None:
        return exc.diagnostic
    return Diagnostic(code, Severity.ERROR, str(exc) or type(exc).__name__, location)


def require(module: str, extra: str):
    """Import an optional dependency or raise MissingExtraError naming the install command."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise MissingExtraError(
            f"{module} is needed for this; install it with: pip install 'wfbridge[{extra}]'"
        ) from exc


def code_table_markdown() -> str:
    """The code table for docs/format.md, generated from the enum."""
    lines = ["| code | name | band |", "|---|---|---|"]
    for code in Code:
        lines.append(f"| {int(code)} | `{code.name}` | {code.band} |")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    import sys

    sys.stdout.write(code_table_markdown() + "\n")
