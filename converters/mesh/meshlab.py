"""pymeshlab: a named clean-up pipeline, loading and saving mesh formats.

Public API::

    CLEAN_STEPS                                  # the pipeline, in order
    CLEAN_STEP_NAMES                             # their names (STEP_NAMES: the old name)
    clean(source, destination=None, *, steps=None, skip=(), merge_tolerance=None,
          max_hole_size=30, non_manifold_method="Remove Faces", report=None,
          tol=DEFAULT, limits=DEFAULT_LIMITS) -> CleanResult
    save(doc, path, *, binary=True, report=None) -> None
    load(path) -> Document
    to_meshset(doc) -> (pymeshlab.MeshSet, MeshInfo)
    from_meshset(meshset_or_mesh, info=None) -> Document

Faces keep their OBJ state (groups, object, material, smoothing) through the
pipeline: the state index rides along as pymeshlab's per-face quality. OBJ
output is written by :func:`wfbridge.write`; every other format by pymeshlab,
with normals, texture coordinates and colours where the format carries them.
"""

from __future__ import annotations

import contextlib
import errno
import json
import locale
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

import wfbridge
from wfbridge.atomic import atomic_open, atomic_path, refuse_overwrite_of_input
from wfbridge.diagnostics import (
    Code,
    ConversionError,
    Location,
    ObjFileError,
    Report,
    WfbridgeError,
    make_error,
    require,
)
from wfbridge.geometry import numpy_quiet, printable, triangulate_polygon
from wfbridge.limits import DEFAULT_LIMITS, Limits
from wfbridge.model import Document
from wfbridge.tolerance import DEFAULT, Tolerance

from .formats import write_failed, write_obj
from .holes import close_holes
from .manifold import ManifoldInfo, inspect, triangles_of
from .tessellate import add_triangles, tessellate, use_state

__all__ = [
    "CLEAN_STEPS",
    "CLEAN_STEP_NAMES",
    "SAVE_FORMATS",
    "CleanResult",
    "CleanStepResult",
    "MeshInfo",
    "StepResult",
    "clean",
    "from_meshset",
    "load",
    "save",
    "to_meshset",
]

EXTRA = "mesh"

#: The clean-up pipeline, in the order it runs: (step name, pymeshlab filter).
CLEAN_STEPS: tuple[tuple[str, str], ...] = (
    ("remove_duplicate_vertices", "meshing_remove_duplicate_vertices"),
    ("merge_close_vertices", "meshing_merge_close_vertices"),
    ("remove_duplicate_faces", "meshing_remove_duplicate_faces"),
    ("remove_zero_area_faces", "meshing_remove_null_faces"),
    ("remove_unreferenced_vertices", "meshing_remove_unreferenced_vertices"),
    ("repair_non_manifold_edges", "meshing_repair_non_manifold_edges"),
    ("repair_non_manifold_vertices", "meshing_repair_non_manifold_vertices"),
    ("close_holes", "meshing_close_holes"),
)
CLEAN_STEP_NAMES = tuple(n for n, _ in CLEAN_STEPS)
#: The old name of :data:`CLEAN_STEP_NAMES`.
STEP_NAMES = CLEAN_STEP_NAMES

#: What pymeshlab 2025.7 accepts per format when saving (checked on this version);
#: formats not listed are saved with pymeshlab's defaults.
SAVE_FORMATS: dict[str, tuple[str, ...]] = {
    "ply": ("binary", "save_vertex_normal", "save_vertex_color", "save_wedge_texcoord",
            "save_face_color", "save_vertex_quality", "save_face_quality", "save_textures"),
    "stl": ("binary", "save_face_color", "save_textures"),
    "off": ("save_vertex_normal", "save_vertex_color", "save_face_color", "save_textures"),
    "3mf": ("save_textures",),
    "wrl": ("save_vertex_color", "save_wedge_texcoord", "save_textures"),
}


@dataclass
class MeshInfo:
    """What the conversion to pymeshlab must remember to come back to OBJ."""

    states: list = field(default_factory=list)
    has_texcoords: bool = False
    has_normals: bool = False
    has_colors: bool = False
    mtllibs: tuple[str, ...] = ()


@dataclass
class CleanStepResult:
    """One pipeline step: counts before and after, and what pymeshlab said."""

    name: str
    enabled: bool
    vertices_before: int = 0
    faces_before: int = 0
    vertices_after: int = 0
    faces_after: int = 0
    details: dict = field(default_factory=dict)
    error: str | None = None

    @property
    def changed(self) -> bool:
        return (self.vertices_before != self.vertices_after
                or self.faces_before != self.faces_after
                or bool(self.details.get("closed_holes") or self.details.get("new_faces")))

    def describe(self) -> str:
        if not self.enabled:
            return "skipped"
        if self.error:
            return f"failed: {self.error}"
        dv = self.vertices_after - self.vertices_before
        df = self.faces_after - self.faces_before
        parts = []
        if dv:
            parts.append(f"{dv:+d} vertices")
        if df:
            parts.append(f"{df:+d} faces")
        for k, v in self.details.items():
            if v:
                parts.append(f"{k}={v}")
        return ", ".join(parts) if parts else "no change"

    def as_dict(self) -> dict:
        return {"name": self.name, "enabled": self.enabled, "changed": self.changed,
                "vertices": [self.vertices_before, self.vertices_after],
                "faces": [self.faces_before, self.faces_after], "details": self.details,
                "error": self.error}


#: The old name of :class:`CleanStepResult`.
StepResult = CleanStepResult


@dataclass
class CleanResult:
    """The cleaned document, each step's effect, and the manifold check before and after."""

    document: object
    steps: list
    before: ManifoldInfo
    after: ManifoldInfo
    report: Report

    def summary(self) -> str:
        """A plain-text table of the steps (for the CLI to print)."""
        w = max(len(s.name) for s in self.steps)
        rows = [f"{'step'.ljust(w)}  result"]
        rows += [f"{s.name.ljust(w)}  {s.describe()}" for s in self.steps]
        for label, m in (("before", self.before), ("after", self.after)):
            rows.append(f"{label.ljust(w)}  manifold={m.manifold} genus={m.genus} "
                        f"volume={m.volume} boundary_edges={m.boundary_edges} "
                        f"nonmanifold_edges={m.nonmanifold_edges}")
        return "\n".join(rows)

    def as_dict(self) -> dict:
        return {"steps": [s.as_dict() for s in self.steps], "before": self.before.as_dict(),
                "after": self.after.as_dict(),
                "diagnostics": [d.as_dict() for d in self.report]}

    def write_json(self, path: str | os.PathLike) -> None:
        """Write :meth:`as_dict` as JSON, all or nothing (:func:`wfbridge.atomic.atomic_open`).

        Raises:
            ObjFileError: the folder is missing or the target is a folder (FILE_UNWRITABLE).
            OSError: the disk is full (the target is untouched).
        """
        with atomic_open(path, "w", encoding="utf-8") as fh:
            json.dump(self.as_dict(), fh, indent=1, default=str)
            fh.write("\n")


# --------------------------------------------------------------------------- conversion


def _face_triangles(doc, tol: Tolerance) -> tuple[np.ndarray, np.ndarray]:
    """(corners (m, 3, 3) of the triangles of every face, state index per triangle)."""
    v = np.asarray(doc.v[:, :3], dtype=np.float64)
    faces = doc.faces
    sizes = faces.sizes
    if len(faces) and np.all(sizes == 3):      # a triangle mesh: no loop over faces
        return (faces.corners.reshape(-1, 3, 3).astype(np.int64),
                np.asarray(faces.state, dtype=np.int64))
    rows = []
    state = []
    for k, f in enumerate(faces):
        if len(f) == 3:
            rows.append(f[None, :, :])
        else:
            rows.append(f[triangulate_polygon(v[f[:, 0]], tol)])
        state.append(np.full(len(rows[-1]), int(faces.state[k])))
    corners = np.concatenate(rows) if rows else np.zeros((0, 3, 3), dtype=np.int64)
    fstate = np.concatenate(state) if state else np.zeros(0, dtype=np.int64)
    return corners, fstate


@numpy_quiet
def to_meshset(doc, *, code: Code = Code.MESH_CLEAN_STEP, tol: Tolerance = DEFAULT):
    """A pymeshlab MeshSet with the document's faces as triangles (free-form is
    tessellated first; faces of more than three corners are split by
    :func:`wfbridge.geometry.triangulate_polygon`).

    Texture coordinates (as wedge texcoords) and normals (per vertex) come along when
    every face corner has them; vertex colours when every vertex has one. The state
    index of each face travels as the per-face quality (index + 1).

    Raises:
        ConversionError: no faces (MESH_NOTHING_TO_CONVERT), or pymeshlab refuses the
            mesh (``code``).
    """
    pm = require("pymeshlab", EXTRA)
    if doc.surfaces or doc.curves:
        doc = tessellate(doc)
    v = np.asarray(doc.v[:, :3], dtype=np.float64)
    corners, fstate = _face_triangles(doc, tol)
    info = MeshInfo(states=list(doc.states))
    libs: list[str] = []
    for item in doc.iter_items():
        if getattr(item, "keyword", None) == "mtllib":
            libs += [str(x) for x in item.values if str(x) not in libs]
    info.mtllibs = tuple(libs)
    kw = {}
    if len(corners) and np.all(corners[:, :, 1] >= 0) and len(doc.vt):
        info.has_texcoords = True
        kw["w_tex_coords_matrix"] = np.ascontiguousarray(
            doc.vt[corners[:, :, 1].ravel(), :2], dtype=np.float64)
    if len(corners) and np.all(corners[:, :, 2] >= 0) and len(doc.vn):
        info.has_normals = True
        vn = np.zeros_like(v)
        vn[corners[:, :, 0].ravel()] = doc.vn[corners[:, :, 2].ravel()]
        kw["v_normals_matrix"] = vn
    if len(v) and np.all(np.isfinite(doc.v_color)):
        info.has_colors = True
        col = np.clip(doc.v_color, 0, 1)
        kw["v_color_matrix"] = np.concatenate([col, np.ones((len(v), 1))], axis=1)
    where = Location(getattr(doc, "path", None) or "<document>")
    if len(v) == 0 or len(corners) == 0:
        raise make_error(Code.MESH_NOTHING_TO_CONVERT, "no faces to work on (the input "
                         "has no polygons, or every free-form surface was left out); "
                         "nothing was written", where, cls=ConversionError)
    try:
        mesh = pm.Mesh(vertex_matrix=np.ascontiguousarray(v),
                       face_matrix=np.ascontiguousarray(corners[:, :, 0], dtype=np.int32),
                       f_scalar_array=fstate.astype(np.float64) + 1.0, **kw)
    except Exception as exc:  # PyMeshLabException: not a Python error of ours
        raise make_error(code, f"pymeshlab cannot build the mesh: {printable(exc)}", where,
                         cls=ConversionError) from exc
    ms = pm.MeshSet()
    ms.add_mesh(mesh)
    return ms, info


@numpy_quiet
def from_meshset(ms, info: MeshInfo | None = None, *, limits: Limits = DEFAULT_LIMITS
                 ) -> Document:
    """A Document from the current mesh of a MeshSet (or a pymeshlab Mesh)."""
    mesh = ms.current_mesh() if hasattr(ms, "current_mesh") else ms
    info = info or MeshInfo()
    v = np.asarray(mesh.vertex_matrix(), dtype=np.float64)
    f = np.asarray(mesh.face_matrix(), dtype=np.int64)
    out = Document()
    if info.mtllibs:
        out.set("mtllib", *info.mtllibs)
    color = None
    if info.has_colors and mesh.has_vertex_color():
        color = np.asarray(mesh.vertex_color_matrix(), dtype=np.float64)[:, :3]
    out.add_vertices("v", v, color=color)
    vt_idx = None
    if info.has_texcoords and mesh.has_wedge_tex_coord():
        w = np.asarray(mesh.wedge_tex_coord_matrix(), dtype=np.float64).reshape(-1, 2)
        uniq, inv = np.unique(w, axis=0, return_inverse=True)
        out.add_vertices("vt", uniq)
        vt_idx = inv.ravel().reshape(-1, 3)
    vn_idx = None
    if info.has_normals:
        n = np.asarray(mesh.vertex_normal_matrix(), dtype=np.float64)
        ln = np.linalg.norm(n, axis=1, keepdims=True)
        n = np.where(ln > 0, n / np.where(ln > 0, ln, 1), n)
        out.add_vertices("vn", n)
        vn_idx = f
    states = info.states or []
    if mesh.has_face_scalar() and states:
        sid = np.rint(np.asarray(mesh.face_scalar_array())).astype(np.int64) - 1
        sid = _fill_new_face_states(f, sid, limits.clean_state_passes)
    else:
        sid = np.zeros(len(f), dtype=np.int64)
    corners = np.full((len(f), 3, 3), -1, dtype=np.int64)
    corners[:, :, 0] = f
    if vt_idx is not None:
        corners[:, :, 1] = vt_idx
    if vn_idx is not None:
        corners[:, :, 2] = vn_idx
    cuts = np.concatenate([[0], np.nonzero(sid[1:] != sid[:-1])[0] + 1, [len(f)]])
    for k, j in zip(cuts[:-1].tolist(), cuts[1:].tolist(), strict=True):
        if j <= k:
            continue
        if states and 0 <= sid[k] < len(states):
            use_state(out, states[int(sid[k])])
        add_triangles(out, corners[k:j])
    return out


def _fill_new_face_states(f: np.ndarray, sid: np.ndarray, passes: int) -> np.ndarray:
    """Faces pymeshlab added (quality 0, e.g. closed holes) take the state of a face that
    shares a vertex with them."""
    new = sid < 0
    if not new.any():
        return sid
    sid = sid.copy()
    vstate = np.full(int(f.max()) + 1 if len(f) else 0, -1, dtype=np.int64)
    for _ in range(passes):
        old = ~new
        vstate[f[old].ravel()] = np.repeat(sid[old], 3)
        cand = vstate[f[new]].max(axis=1)
        idx = np.nonzero(new)[0]
        ok = cand >= 0
        sid[idx[ok]] = cand[ok]
        new = sid < 0
        if not new.any():
            break
    sid[sid < 0] = 0
    return sid


# --------------------------------------------------------------------------- load / save


@contextlib.contextmanager
def kept_locale() -> Iterator[None]:
    """Restore the process locale after a pymeshlab call: its 3MF writer sets the C
    locale for the whole process, after which Python's default text encoding is ASCII."""
    saved = locale.setlocale(locale.LC_ALL)
    try:
        yield
    finally:
        with contextlib.suppress(locale.Error):
            locale.setlocale(locale.LC_ALL, saved)


def _refuse_cad(path: str) -> None:
    """A STEP, IGES or BRep file is no mesh: FILE_NOT_OBJ, naming ``wfbridge import``
    (docs/format.md, "Files that are not OBJ")."""
    from wfbridge.reader.formats import recognise

    with open(path, "rb") as fh:
        head = fh.read(4096)
    found = recognise(head, path)
    if found is not None and found.cad:
        raise make_error(Code.FILE_NOT_OBJ, f"{printable(path)} is {found.kind}, not a "
                         f"mesh: {found.hint}", Location(path), cls=ObjFileError)


@numpy_quiet
def load(path: str | os.PathLike) -> Document:
    """A polygon Document from an OBJ (read with wfbridge, free-form tessellated) or any
    mesh format pymeshlab reads.

    Raises:
        OSError: no such file.
        ConversionError: pymeshlab cannot read it (FILE_UNREADABLE).
    """
    p = str(path)
    if p.lower().endswith(".obj"):
        doc = wfbridge.read(p)
        if doc.surfaces or doc.curves:
            doc = tessellate(doc)
        return doc
    if not os.path.isfile(p):
        code = errno.EISDIR if os.path.isdir(p) else errno.ENOENT
        raise OSError(code, f"{os.strerror(code)}: {p}")
    _refuse_cad(p)
    pm = require("pymeshlab", EXTRA)
    ms = pm.MeshSet()
    try:
        with kept_locale():
            ms.load_new_mesh(p)
    except Exception as exc:
        raise make_error(Code.FILE_UNREADABLE,
                         f"pymeshlab cannot read {printable(p)}: {printable(exc)}",
                         Location(p), cls=ConversionError) from exc
    m = ms.current_mesh()
    info = MeshInfo(has_texcoords=m.has_wedge_tex_coord(), has_normals=True,
                    has_colors=m.has_vertex_color())
    return from_meshset(ms, info)


@numpy_quiet
def save(doc, path: str | os.PathLike, *, binary: bool = True,
         report: Report | None = None) -> None:
    """Write a polygon document: OBJ with wfbridge (state kept), other formats with
    pymeshlab (normals, texture coordinates and colours where the format has them).

    Raises:
        ConversionError: the format is unknown to pymeshlab or writing failed
            (MESH_WRITE_FAILED).
    """
    p = str(path)
    ext = os.path.splitext(p)[1].lower().lstrip(".")
    if ext == "obj":
        write_obj(doc, p, report=report)
        return
    if ext in ("glb", "gltf"):
        from .gltf import write_gltf

        write_gltf(doc, p, report=report)
        return
    try:
        ms, info = to_meshset(doc, code=Code.MESH_WRITE_FAILED)
        mesh = ms.current_mesh()
        allowed = SAVE_FORMATS.get(ext)
        kw: dict = {}
        if allowed is not None:
            want = {
                "binary": binary,
                "save_vertex_normal": info.has_normals,
                "save_vertex_color": info.has_colors,
                "save_wedge_texcoord": info.has_texcoords,
                "save_face_color": False,
                "save_vertex_quality": False,
                "save_face_quality": False,
                "save_textures": False,
            }
            kw = {k: v for k, v in want.items() if k in allowed}
        del mesh
        with atomic_path(p) as tmp, kept_locale():   # all or nothing, same suffix
            ms.save_current_mesh(tmp, **kw)
    except OSError as exc:
        if getattr(exc, "diagnostic", None) is not None:
            raise               # FILE_UNWRITABLE from atomic_path: already located
        raise write_failed(p, exc, report) from exc
    except WfbridgeError:
        raise
    except Exception as exc:
        pm = require("pymeshlab", EXTRA)
        if isinstance(exc, pm.PyMeshLabException):
            raise write_failed(p, exc, report) from exc
        raise


# --------------------------------------------------------------------------- clean


def _run_steps(pm, ms, info: MeshInfo, enabled: set, args: dict, max_hole_size: int,
               report: Report, loc: Location, tol: Tolerance, progress) -> list:
    """Run the enabled steps of :data:`CLEAN_STEPS` in order: one result each."""
    results = []
    for name, filt in CLEAN_STEPS:
        cur = ms.current_mesh()
        r = CleanStepResult(name, name in enabled, cur.vertex_number(), cur.face_number())
        if r.enabled and cur.face_number():
            if progress is not None:
                progress(name, cur.vertex_number(), cur.face_number())
            try:
                if name == "close_holes":   # never the outer boundary of an open sheet
                    out = close_holes(pm, ms, info, max_hole_size, tol)
                else:
                    out = getattr(ms, filt)(**args.get(name, {}))
                if isinstance(out, dict):
                    r.details = {k: (v.item() if hasattr(v, "item") else v)
                                 for k, v in out.items()}
            except Exception as exc:  # a failing filter is reported, the rest still run
                r.error = printable(exc)
                report.warning(Code.MESH_CLEAN_STEP, f"{name} failed: {printable(exc)}", loc)
        cur = ms.current_mesh()
        r.vertices_after, r.faces_after = cur.vertex_number(), cur.face_number()
        if r.enabled and r.changed and not r.error:
            report.fix(Code.MESH_CLEAN_STEP, f"{name}: {r.describe()}", loc)
        results.append(r)
    return results


@numpy_quiet
def clean(
    source,
    destination: str | os.PathLike | None = None,
    *,
    steps=None,
    skip=(),
    merge_tolerance: float | None = None,
    max_hole_size: int = 30,
    non_manifold_method: str = "Remove Faces",
    report: Report | None = None,
    tol: Tolerance = DEFAULT,
    limits: Limits = DEFAULT_LIMITS,
    progress: Callable[[str, int, int], None] | None = None,
) -> CleanResult:
    """Run the clean-up pipeline on a mesh and report what each step changed.

    Args:
        source: a path (OBJ or any format pymeshlab reads) or a Document.
        destination: where to write the result (see :func:`save`), or None.
        steps: the step names to run (default: all of :data:`CLEAN_STEPS`).
        skip: step names to leave out.
        merge_tolerance: absolute distance for ``merge_close_vertices``; default
            ``tol.clean_merge`` (1e-6) x the bounding-box diagonal.
        max_hole_size: ``close_holes`` closes holes of at most this many boundary edges,
            and never the longest boundary of a component (its outer boundary; see
            :mod:`wfbridge.converters.mesh.holes`).
        non_manifold_method: ``"Remove Faces"`` or ``"Split Vertices"``.
        report: collects MESH_CLEAN_STEP fixes (one per step that changed something)
            and a MESH_NOT_MANIFOLD warning when the result is not a closed manifold.
        tol, limits: the tolerances and budgets (mesh sections).
        progress: called as ``progress(step, vertices, faces)`` before each step runs
            (and with ``"load"``, ``"inspect"``, ``"write"``), for a progress line.

    Returns:
        CleanResult.

    Raises:
        ValueError: an unknown step name.
        ObjFileError: ``destination`` is ``source`` (OUTPUT_IS_INPUT).
    """
    pm = require("pymeshlab", EXTRA)
    report = report if report is not None else Report()
    enabled = set(CLEAN_STEP_NAMES if steps is None else steps)
    unknown = (enabled | set(skip)) - set(CLEAN_STEP_NAMES)
    if unknown:
        raise ValueError(f"unknown clean step(s): {', '.join(sorted(unknown))}; "
                         f"steps are {', '.join(CLEAN_STEP_NAMES)}")
    enabled -= set(skip)
    path = None

    def step(name: str, m=None) -> None:
        if progress is not None:
            progress(name, m.vertex_number() if m else 0, m.face_number() if m else 0)

    if isinstance(source, (str, os.PathLike)):
        path = str(source)
        if destination is not None:
            refuse_overwrite_of_input(destination, [path])   # OUTPUT_IS_INPUT
        step("load")
        doc = load(path)
    else:
        doc = source
    ms, info = to_meshset(doc, tol=tol)
    m0 = ms.current_mesh()
    step("inspect", m0)
    before = inspect((m0.vertex_matrix(), m0.face_matrix()))
    bbox = m0.bounding_box()
    diag = float(bbox.diagonal()) if m0.vertex_number() else 1.0
    tiny = float(np.finfo(np.float64).tiny)
    merge = merge_tolerance if merge_tolerance is not None else tol.clean_merge * max(diag, tiny)
    args = {
        "merge_close_vertices": {"threshold": pm.PureValue(merge)},
        "close_holes": {"maxholesize": int(max_hole_size)},
        "repair_non_manifold_edges": {"method": non_manifold_method},
    }
    loc = Location(path or "<document>")
    results = _run_steps(pm, ms, info, enabled, args, int(max_hole_size), report, loc, tol,
                         progress)
    # drop what the repairs left unreferenced
    try:
        ms.meshing_remove_unreferenced_vertices()
    except Exception:  # pragma: no cover
        pass
    cur = ms.current_mesh()
    step("inspect", cur)
    after = inspect((cur.vertex_matrix(), cur.face_matrix()), report=report, location=loc)
    out_doc = from_meshset(ms, info, limits=limits)
    if destination is not None:
        step("write", cur)
        save(out_doc, destination, report=report)
    return CleanResult(out_doc, results, before, after, report)


__all__ += ["STEP_NAMES", "triangles_of"]
#: the manifold inspection (re-exported for existing imports)
check = inspect
