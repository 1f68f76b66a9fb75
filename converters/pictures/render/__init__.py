"""Pictures of models: a shaded PNG of an OBJ, STEP/IGES/BRep or mesh file, offscreen.

Public API::

    render(path_or_doc, out_png, *, view="iso", size=(800, 600), background=(1, 1, 1),
           up="auto", edges=True, wireframe=False, report=None) -> RenderSummary
    render_array(path_or_doc, *, ...) -> (height, width, 3) uint8
    VIEWS                                     # iso, front, right, back, left, top, bottom
    Scene, scene_of_document, scene_of_file   # what is drawn (numpy)
    write_png(pixels, path), read_png(path)   # PNG through VTK, written atomically

``wfbridge render`` is the command :mod:`wfbridge.cli.render`.

OBJ documents are tessellated as the file asks (``converters.tessellate``), with
``Kd`` colours from the ``.mtl`` libraries; CAD files are read with OCP and meshed
with ``BRepMesh_IncrementalMesh`` (colours through XCAF); ``.ply .stl .off .3mf``
through pymeshlab. VTK draws offscreen (see :mod:`.offscreen` and docs/render.md).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from wfbridge.atomic import atomic_path
from wfbridge.diagnostics import Code, ConversionError, Location, Report, make_error
from wfbridge.limits import DEFAULT_LIMITS, Limits
from wfbridge.tolerance import DEFAULT, Tolerance

from .offscreen import VIEWS
from .scene import CAD_EXTENSIONS, MESH_EXTENSIONS, Scene, scene_of_document, scene_of_file

__all__ = [
    "CAD_EXTENSIONS",
    "MESH_EXTENSIONS",
    "VIEWS",
    "RenderSummary",
    "Scene",
    "read_png",
    "render",
    "render_array",
    "scene_of_document",
    "scene_of_file",
    "write_png",
]


@dataclass
class RenderSummary:
    """What :func:`render` wrote; ``str()`` is one line."""

    output: str
    width: int
    height: int
    triangles: int
    lines: int
    backend: str
    report: Report = field(default_factory=Report)

    def __str__(self) -> str:
        return (f"{self.output}: {self.width}x{self.height}, {self.triangles} triangles, "
                f"{self.lines} polylines ({self.backend}); {len(self.report)} diagnostics")


def _check_options(size, background, limits: Limits) -> tuple[int, int, tuple]:
    try:
        w, h = (int(x) for x in size)
    except (TypeError, ValueError):
        raise ValueError(f"size must be (width, height), not {size!r}") from None
    if not (1 <= w <= limits.max_picture_side and 1 <= h <= limits.max_picture_side):
        raise ValueError(f"size {w}x{h}: each side must be 1..{limits.max_picture_side} "
                         "(Limits.max_picture_side)")
    bg = tuple(float(x) for x in background)
    if len(bg) != 3 or not all(0.0 <= x <= 1.0 for x in bg):
        raise ValueError(f"background must be (r, g, b) in 0..1, not {background!r}")
    return w, h, bg


def _scene(source, report: Report, tol: Tolerance) -> tuple[Scene, str]:
    if isinstance(source, Scene):
        return source, "<scene>"
    if isinstance(source, (str, os.PathLike)):
        return scene_of_file(source, report, tol=tol), os.fspath(source)
    return scene_of_document(source, report), getattr(source, "path", None) or "<document>"


def _draw(scene: Scene, *, view, size, background, up: str, edges: bool, wireframe: bool):
    """(pixels, backend class name) of a scene."""
    import vtk

    from .offscreen import camera_frame, fit_camera, render_window, scene_actors, snapshot

    w, h = size
    rw = render_window(w, h)
    try:
        ren = vtk.vtkRenderer()
        ren.SetBackground(*background)
        rw.AddRenderer(ren)
        for actor in scene_actors(scene, edges=edges, wireframe=wireframe):
            ren.AddActor(actor)
        direction, viewup = camera_frame(view, up)
        _lights(ren)
        lo, hi = scene.bounds()
        fit_camera(ren, lo, hi, direction, viewup, w / h)
        rw.Render()
        return snapshot(rw), rw.GetClassName()
    finally:
        rw.Finalize()


def _lights(renderer) -> None:
    """VTK's light kit (key, fill, back and head lights) with white lights, so that a
    face's colour stays proportional to its Kd at any brightness."""
    import vtk

    kit = vtk.vtkLightKit()
    for setter in (kit.SetKeyLightWarmth, kit.SetFillLightWarmth, kit.SetBackLightWarmth,
                   kit.SetHeadLightWarmth):
        setter(0.5)
    kit.SetKeyLightIntensity(0.85)
    kit.AddLightsToRenderer(renderer)


def render_array(path_or_doc, *, view="iso", size=(800, 600), background=(1, 1, 1),
                 up: str = "auto", edges: bool = True, wireframe: bool = False,
                 report: Report | None = None, tol: Tolerance = DEFAULT,
                 limits: Limits = DEFAULT_LIMITS) -> np.ndarray:
    """The picture :func:`render` writes, as a (height, width, 3) uint8 array."""
    return _render(path_or_doc, view=view, size=size, background=background, up=up,
                   edges=edges, wireframe=wireframe, report=report, tol=tol,
                   limits=limits)[0]


def _render(path_or_doc, *, view, size, background, up, edges, wireframe, report, tol,
            limits):
    report = report if report is not None else Report()
    w, h, bg = _check_options(size, background, limits)
    if up not in ("auto", "y", "z"):
        raise ValueError(f"up must be 'auto', 'y' or 'z', not {up!r}")
    from .offscreen import camera_frame

    camera_frame(view, "y")  # a bad view is a ValueError before any file is read
    from wfbridge.diagnostics import require

    require("vtk", "cad")
    scene, name = _scene(path_or_doc, report, tol)
    if scene.empty:
        raise make_error(Code.RENDER_EMPTY, f"{name}: nothing to draw (no faces, surfaces, "
                         "lines or points that could be tessellated)", Location(name),
                         cls=ConversionError)
    pixels, backend = _draw(scene, view=view, size=(w, h), background=bg,
                            up=scene.up if up == "auto" else up, edges=edges,
                            wireframe=wireframe)
    return pixels, backend, scene, report


def render(path_or_doc, out_png: str | os.PathLike, *, view="iso", size=(800, 600),
           background=(1, 1, 1), up: str = "auto", edges: bool = True,
           wireframe: bool = False, report: Report | None = None, tol: Tolerance = DEFAULT,
           limits: Limits = DEFAULT_LIMITS) -> RenderSummary:
    """Render a model to a PNG (a JPEG for ``.jpg``/``.jpeg``), offscreen, fitted to
    its bounding box.

    Args:
        path_or_doc: a file (``.obj``, STEP/IGES/BRep, ``.ply .stl .off .3mf``), a
            :class:`wfbridge.Document` or a :class:`Scene`.
        out_png: the picture, written atomically: ``.png``, ``.jpg`` or ``.jpeg``.
        view: ``"iso"`` (default), ``"front"``, ``"top"``, ``"right"``, ``"back"``,
            ``"left"``, ``"bottom"`` or ``(azimuth, elevation)`` in degrees.
        size: (width, height) in pixels.
        background: (r, g, b) in 0..1.
        up: ``"y"`` or ``"z"``, the axis drawn upwards; ``"auto"``: y for OBJ and mesh
            files (the Wavefront convention), z for CAD files.
        edges: draw boundary edges (red: holes, cracks) and feature edges.
        wireframe: draw every triangle's edges (to show a tessellation).
        report: receives the diagnostics of reading and tessellating.

    Raises:
        ValueError: a bad size, background, view or up; an output suffix other than
            .png, .jpg, .jpeg.
        ConversionError: RENDER_EMPTY (nothing to draw), RENDER_FAILED (no offscreen
            OpenGL, or the engine cannot read the file).
        ObjFileError: an unreadable input or unwritable output.
        MissingExtraError: VTK (or the file's engine) is missing.
    """
    picture_format(out_png)  # a suffix it cannot write is refused before any work
    pixels, backend, scene, report = _render(
        path_or_doc, view=view, size=size, background=background, up=up, edges=edges,
        wireframe=wireframe, report=report, tol=tol, limits=limits)
    write_png(pixels, out_png)
    return RenderSummary(os.fspath(out_png), pixels.shape[1], pixels.shape[0],
                         len(scene.triangles), len(scene.lines), backend, report)


#: picture formats by suffix: (VTK writer class, name)
PICTURE_SUFFIXES = {".png": ("vtkPNGWriter", "PNG"), ".jpg": ("vtkJPEGWriter", "JPEG"),
                    ".jpeg": ("vtkJPEGWriter", "JPEG")}


def picture_format(out: str | os.PathLike) -> tuple[str, str]:
    """(VTK writer class, format name) for the suffix of ``out``.

    Raises:
        ValueError: a suffix that is not .png, .jpg or .jpeg.
    """
    suffix = os.path.splitext(os.fspath(out))[1].lower()
    if suffix not in PICTURE_SUFFIXES:
        raise ValueError(f"{os.fspath(out)}: a picture is written as .png, .jpg or .jpeg "
                         f"(or a trim diagram as .svg), not {suffix or 'a name without a suffix'}")
    return PICTURE_SUFFIXES[suffix]


def write_png(pixels: np.ndarray, out_png: str | os.PathLike) -> None:
    """Write a (height, width, 3) uint8 array as PNG, or JPEG for a .jpg/.jpeg name
    (VTK's writers), atomically.

    Raises:
        ValueError: another suffix (:func:`picture_format`).
    """
    import vtk
    from vtkmodules.util.numpy_support import numpy_to_vtk

    cls, name = picture_format(out_png)

    h, w = pixels.shape[:2]
    img = vtk.vtkImageData()
    img.SetDimensions(w, h, 1)
    flat = np.ascontiguousarray(pixels[::-1].reshape(-1, pixels.shape[2]), dtype=np.uint8)
    img.GetPointData().SetScalars(numpy_to_vtk(flat, deep=True))
    with atomic_path(out_png) as tmp:
        writer = getattr(vtk, cls)()
        if name == "JPEG":
            writer.SetQuality(95)
        writer.SetFileName(tmp)
        writer.SetInputData(img)
        writer.Write()
        if writer.GetErrorCode():
            raise make_error(Code.RENDER_FAILED, f"cannot write the {name} {out_png}",
                             Location(os.fspath(out_png)), cls=ConversionError)


def read_png(path: str | os.PathLike) -> np.ndarray:
    """A PNG as a (height, width, channels) uint8 array, top row first (VTK's reader)."""
    import vtk
    from vtkmodules.util.numpy_support import vtk_to_numpy

    reader = vtk.vtkPNGReader()
    reader.SetFileName(os.fspath(path))
    reader.Update()
    img = reader.GetOutput()
    w, h, _ = img.GetDimensions()
    arr = vtk_to_numpy(img.GetPointData().GetScalars())
    return arr.reshape(h, w, -1)[::-1].copy()
