"""What a picture shows: triangles with a colour each, polylines and points (numpy only
here; the engines that read CAD and mesh files are imported inside the functions).

Public API::

    Scene                                       # points, triangles, colours, lines, points
    scene_of_document(doc, report) -> Scene     # OBJ: tessellated as the file asks
    scene_of_file(path, report) -> Scene        # OBJ, STEP/IGES/BRep, ply/stl/off/3mf
    CAD_EXTENSIONS, MESH_EXTENSIONS
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from wfbridge.converters.ocp import ocp
from wfbridge.diagnostics import Code, ConversionError, Location, Report, make_error
from wfbridge.tolerance import DEFAULT, Tolerance

__all__ = [
    "CAD_EXTENSIONS",
    "DEFAULT_COLOUR",
    "LINE_COLOUR",
    "MESH_EXTENSIONS",
    "Scene",
    "scene_of_document",
    "scene_of_file",
]

#: Read with OCP (XCAF for STEP and IGES, so that their colours come through).
CAD_EXTENSIONS = (".step", ".stp", ".iges", ".igs", ".brep", ".brp")
#: Read with pymeshlab (``converters.meshlab.load``).
MESH_EXTENSIONS = (".ply", ".stl", ".off", ".3mf")
#: Faces without a material colour (a light blue-grey) and curves without one.
DEFAULT_COLOUR = (0.70, 0.75, 0.82)
LINE_COLOUR = (0.10, 0.10, 0.12)


@dataclass
class Scene:
    """Geometry to draw, in model coordinates.

    Attributes:
        points: (n, 3) float64 vertex positions.
        triangles: (m, 3) int64 indices into ``points``.
        colours: (m, 3) float64 RGB in 0..1, one per triangle.
        lines: polylines, each (k, 3) float64, with ``line_colours`` (RGB each).
        dots: (p, 3) float64 positions of ``p`` points.
        up: ``"y"`` (OBJ and mesh files) or ``"z"`` (CAD files): the axis drawn upwards.
    """

    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    triangles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))
    colours: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    lines: list = field(default_factory=list)
    line_colours: list = field(default_factory=list)
    dots: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    up: str = "y"

    @property
    def empty(self) -> bool:
        return not len(self.triangles) and not self.lines and not len(self.dots)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of everything drawn."""
        parts = [self.points[np.unique(self.triangles)] if len(self.triangles) else
                 np.zeros((0, 3)), self.dots, *self.lines]
        allp = np.vstack([p for p in parts if len(p)] or [np.zeros((1, 3))])
        return allp.min(axis=0), allp.max(axis=0)


def _fan(sizes: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(t, 3) corner numbers of a fan over each polygon (vectorised; triangles stay as
    they are, polygons of fewer than three corners give none)."""
    sizes = np.asarray(sizes, dtype=np.int64)
    per = np.maximum(sizes - 2, 0)
    total = int(per.sum())
    if not total:
        return np.zeros((0, 3), dtype=np.int64)
    first = np.repeat(np.asarray(offsets[:-1], dtype=np.int64), per)
    # j = 1 .. n-2 within each polygon
    starts = np.cumsum(per) - per
    j = np.arange(total, dtype=np.int64) - np.repeat(starts, per) + 1
    return np.stack([first, first + j, first + j + 1], axis=1)


def _triangle_colours(mesh, tri_face: np.ndarray, corner_v: np.ndarray,
                      kd: dict[str, tuple[float, float, float]]) -> np.ndarray:
    """A colour per triangle: the material's Kd, else the mean vertex colour
    (``v x y z r g b``), else DEFAULT_COLOUR."""
    m = len(tri_face)
    out = np.tile(np.asarray(DEFAULT_COLOUR, dtype=float), (m, 1))
    if not m:
        return out
    vc = mesh.v_color[corner_v] if len(mesh.v_color) else np.full((m, 3, 3), np.nan)
    has_vc = np.isfinite(vc).all(axis=(1, 2))
    out[has_vc] = np.clip(vc[has_vc].mean(axis=1), 0.0, 1.0)
    state = mesh.faces.state[tri_face]
    for s in np.unique(state).tolist():
        mat = mesh.states[s].material
        if mat in kd:
            out[state == s] = np.clip(np.asarray(kd[mat], dtype=float), 0.0, 1.0)
    return out


def scene_of_document(doc, report: Report | None = None) -> Scene:
    """The scene of an OBJ document: free-form elements tessellated as the file asks
    (``converters.tessellate.tessellate``, polygons of more than three corners
    triangulated), materials coloured by the ``Kd`` of their ``.mtl`` library."""
    from ...mesh.tessellate import tessellate
    from ...mtl import material_colours

    report = report if report is not None else Report()
    kd = material_colours(doc, report)
    needs = bool(doc.surfaces or doc.curves) or bool((doc.faces.sizes > 3).any())
    mesh = tessellate(doc, triangulate=True, report=report) if needs else doc
    pts = np.asarray(mesh.v[:, :3], dtype=float)
    f = mesh.faces
    fan = _fan(f.sizes, f.offsets)
    corner_v = f.corners[:, 0][fan] if len(fan) else np.zeros((0, 3), dtype=np.int64)
    tri_face = np.searchsorted(f.offsets, fan[:, 0], side="right") - 1 if len(fan) else \
        np.zeros(0, dtype=np.int64)
    good: np.ndarray = np.asarray(((corner_v >= 0) & (corner_v < len(pts))).all(axis=1))
    good[good] = np.isfinite(pts[corner_v[good]]).all(axis=(1, 2))
    corner_v, tri_face = corner_v[good], tri_face[good]
    scene = Scene(points=pts, triangles=corner_v.astype(np.int64),
                  colours=_triangle_colours(mesh, tri_face, corner_v, kd), up="y")
    for k, poly in enumerate(mesh.lines):
        idx = poly[:, 0]
        idx = idx[(idx >= 0) & (idx < len(pts))]
        line = pts[idx]
        line = line[np.isfinite(line).all(axis=1)]
        if len(line) >= 2:
            mat = mesh.states[int(mesh.lines.state[k])].material
            scene.lines.append(line)
            scene.line_colours.append(tuple(kd.get(mat or "", LINE_COLOUR)))
    if len(mesh.points):
        idx = mesh.points.corners[:, 0]
        dots = pts[idx[(idx >= 0) & (idx < len(pts))]]
        scene.dots = dots[np.isfinite(dots).all(axis=1)]
    return scene


def _xcaf_of(path: str, ext: str):
    """An XCAF document of a STEP, IGES or BRep file (BRep: one uncoloured shape).
    STEP and IGES are read as the CAD import reads them (one reader for both)."""
    if ext not in (".brep", ".brp"):
        from ...cadimport.sources import read_xcaf

        return read_xcaf(path, "step" if ext in (".step", ".stp") else "iges")
    k = ocp()
    doc = k.TDocStd_Document(k.TCollection_ExtendedString("XmlOcaf"))
    k.XCAFApp_Application.GetApplication_s().InitDocument(doc)
    shape = k.TopoDS_Shape()
    if not k.BRepTools.Read_s(shape, path, k.BRep_Builder()) or shape.IsNull():
        raise OSError(f"OCCT cannot read the BRep file {path}")
    k.XCAFDoc_DocumentTool.ShapeTool_s(doc.Main()).AddShape(shape, False)
    return doc


def _mesh_xcaf(doc, tol: Tolerance) -> None:
    """BRepMesh every free shape at a deflection relative to its size."""
    k = ocp()
    tool = k.XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    labels = k.TDF_LabelSequence()
    tool.GetFreeShapes(labels)
    for i in range(1, labels.Length() + 1):
        shape = tool.GetShape_s(labels.Value(i))
        box = k.Bnd_Box()
        k.BRepBndLib.Add_s(shape, box)
        if box.IsVoid():
            continue
        x0, y0, z0, x1, y1, z1 = box.Get()
        diag = float(np.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2 + (z1 - z0) ** 2)) or 1.0
        k.BRepMesh_IncrementalMesh(shape, tol.render_deflection * diag, False,
                                 tol.render_angle, True)


def _scene_of_xcaf(doc) -> Scene:
    """Triangles and face colours of every leaf of the XCAF tree (RWMesh_FaceIterator,
    as OCCT's glTF and OBJ writers do)."""
    k = ocp()
    labels = k.TDF_LabelSequence()
    k.XCAFDoc_DocumentTool.ShapeTool_s(doc.Main()).GetFreeShapes(labels)
    pts: list[np.ndarray] = []
    tris: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    base = 0
    explorer = k.XCAFPrs_DocumentExplorer(doc, labels,
                                          k.XCAFPrs_DocumentExplorerFlags_OnlyLeafNodes)
    while explorer.More():
        node = explorer.Current()
        it = k.RWMesh_FaceIterator(node.RefLabel, node.Location, True, node.Style)
        while it.More():
            if not it.IsEmptyMesh():
                lo, hi = it.NodeLower(), it.NodeUpper()
                p = np.array([it.NodeTransformed(i).Coord() for i in range(lo, hi + 1)])
                t = np.array([it.TriangleOriented(i).Get()
                              for i in range(it.ElemLower(), it.ElemUpper() + 1)]) - lo
                rgb = DEFAULT_COLOUR
                if it.HasFaceColor():
                    rgb = it.FaceColor().GetRGB().Values(k.Quantity_TypeOfColor.Quantity_TOC_sRGB)
                pts.append(p)
                tris.append(t + base)
                cols.append(np.tile(np.asarray(rgb, dtype=float), (len(t), 1)))
                base += len(p)
            it.Next()
        explorer.Next()
    if not pts:
        return Scene(up="z")
    return Scene(points=np.vstack(pts), triangles=np.vstack(tris).astype(np.int64),
                 colours=np.vstack(cols), up="z")


def scene_of_file(path: str | os.PathLike, report: Report | None = None, *,
                  tol: Tolerance = DEFAULT) -> Scene:
    """The scene of a file, by extension: ``.obj`` (wfbridge, lenient read: its
    diagnostics go to ``report``), STEP/IGES/BRep (OCP, meshed with
    BRepMesh_IncrementalMesh), ``.ply .stl .off .3mf`` (pymeshlab).

    Raises:
        ObjFileError: FILE_UNREADABLE when the file is missing or not a regular file.
        ConversionError: RENDER_FAILED when the engine cannot read it.
        MissingExtraError: the engine is not installed.
    """
    import wfbridge
    from wfbridge.diagnostics import ObjFileError

    report = report if report is not None else Report()
    p = os.fspath(path)
    ext = os.path.splitext(p)[1].lower()
    loc = Location(p)
    if not os.path.isfile(p):
        raise make_error(Code.FILE_UNREADABLE, f"{p} is not a readable file", loc,
                         cls=ObjFileError)
    if ext == ".obj":
        doc, rep = wfbridge.read_lenient(p)
        report.extend(rep)
        if doc.legacy:  # 2.11 bzp, bsp, cdp, cdc: drawn as their 3.0 form
            wfbridge.upgrade(doc, report)
        return scene_of_document(doc, report)
    if ext in CAD_EXTENSIONS:
        ocp()  # MissingExtraError when OCP is not installed
        try:
            xdoc = _xcaf_of(p, ext)
            _mesh_xcaf(xdoc, tol)
            return _scene_of_xcaf(xdoc)
        except (OSError, ConversionError) as exc:
            why = exc.diagnostic.message if isinstance(exc, ConversionError) and \
                exc.diagnostic is not None else str(exc)
            raise make_error(Code.RENDER_FAILED, why, loc, cls=ConversionError) from exc
    if ext in MESH_EXTENSIONS:
        from ...mesh.meshlab import load

        try:
            doc = load(p)
        except (OSError, ConversionError) as exc:
            raise make_error(Code.RENDER_FAILED, f"cannot read {p}: {exc}", loc,
                             cls=ConversionError) from exc
        return scene_of_document(doc, report)
    raise make_error(Code.RENDER_FAILED, f"cannot render {p}: the extension {ext or '(none)'} "
                     f"is not one of .obj {' '.join(CAD_EXTENSIONS + MESH_EXTENSIONS)}", loc,
                     cls=ConversionError)
