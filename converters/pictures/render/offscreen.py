"""Offscreen VTK: a render window that needs no display, a camera fitted to a box,
and the scene as VTK actors.

The PyPI wheel of VTK (9.4 and later) carries three OpenGL window classes: X
(``vtkXOpenGLRenderWindow``), EGL (``vtkEGLRenderWindow``) and OSMesa
(``vtkOSOpenGLRenderWindow``). :func:`render_window` asks for EGL first (it
renders without any X server, on Mesa's llvmpipe where there is no GPU; the
system's ``libEGL.so.1`` and Mesa's EGL driver are needed), then OSMesa (needs the
system's ``libOSMesa``), then X where ``DISPLAY`` is set. ``VTK_DEFAULT_OPENGL_WINDOW``
in the environment overrides the order. docs/render.md gives the measurements
behind the choice.
"""

from __future__ import annotations

import math
import os
from contextlib import contextmanager

import numpy as np

from wfbridge.diagnostics import Code, ConversionError, Location, make_error
from wfbridge.tolerance import DEFAULT

__all__ = ["BACKENDS", "VIEWS", "camera_frame", "render_window", "scene_actors", "snapshot"]

#: The window classes tried, in order, when VTK_DEFAULT_OPENGL_WINDOW is not set.
BACKENDS = ("vtkEGLRenderWindow", "vtkOSOpenGLRenderWindow", "vtkXOpenGLRenderWindow")

#: Named views as (azimuth, elevation) in degrees: azimuth turns from the front
#: towards the right about the up axis, elevation lifts towards the top.
VIEWS = {
    "iso": (45.0, math.degrees(math.atan(1 / math.sqrt(2)))),
    "front": (0.0, 0.0),
    "right": (90.0, 0.0),
    "back": (180.0, 0.0),
    "left": (-90.0, 0.0),
    "top": (0.0, 90.0),
    "bottom": (0.0, -90.0),
}

# (front, right, up) unit vectors for the two conventions: OBJ (y up, the viewer
# in front on +z) and CAD (z up, the front view looking along +y).
_FRAMES = {
    "y": (np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])),
    "z": (np.array([0.0, -1.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])),
}


@contextmanager
def _quiet_vtk():
    """VTK's warnings off (the X attempt of a window would print one) for a block."""
    import vtk

    old = vtk.vtkObject.GetGlobalWarningDisplay()
    vtk.vtkObject.GlobalWarningDisplayOff()
    verbosity = vtk.vtkLogger.GetCurrentVerbosityCutoff()
    vtk.vtkLogger.SetStderrVerbosity(vtk.vtkLogger.VERBOSITY_OFF)
    try:
        yield
    finally:
        vtk.vtkLogger.SetStderrVerbosity(verbosity)
        vtk.vtkObject.SetGlobalWarningDisplay(old)


def _try_window(cls_name: str | None):
    """A render window of that class that can draw, or None."""
    import vtk

    key = "VTK_DEFAULT_OPENGL_WINDOW"
    old = os.environ.get(key)
    try:
        if cls_name is not None:
            os.environ[key] = cls_name
        with _quiet_vtk():
            rw = vtk.vtkRenderWindow()
            if cls_name is not None and rw.GetClassName() != cls_name:
                return None
            if cls_name == "vtkXOpenGLRenderWindow" and not os.environ.get("DISPLAY"):
                return None
            rw.SetOffScreenRendering(1)
            rw.SetSize(8, 8)
            rw.Render()
            if not rw.SupportsOpenGL():
                return None
        return rw
    finally:
        if old is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = old


def render_window(width: int, height: int):
    """An offscreen ``vtkRenderWindow`` of that size (see the module's note for the
    backend order).

    Raises:
        ConversionError: RENDER_FAILED when no backend can draw here.
    """
    chosen = os.environ.get("VTK_DEFAULT_OPENGL_WINDOW")
    for cls_name in ((chosen,) if chosen else BACKENDS):
        rw = _try_window(cls_name)
        if rw is not None:
            rw.SetSize(int(width), int(height))
            return rw
    raise make_error(Code.RENDER_FAILED,
                     "no offscreen OpenGL here: VTK could open none of "
                     f"{', '.join((chosen,) if chosen else BACKENDS)} (EGL needs the "
                     "system packages libegl1 and libegl-mesa0; see docs/render.md)",
                     Location(), cls=ConversionError)


def camera_frame(view, up: str) -> tuple[np.ndarray, np.ndarray]:
    """(direction from the object to the camera, view-up vector), unit vectors.

    ``view`` is a name of :data:`VIEWS` or an ``(azimuth, elevation)`` pair in degrees.
    """
    if isinstance(view, str):
        if view not in VIEWS:
            raise ValueError(f"unknown view {view!r}; one of {', '.join(VIEWS)} or "
                             "(azimuth, elevation)")
        az, el = VIEWS[view]
    else:
        az, el = (float(x) for x in view)
    front, right, upv = _FRAMES[up]
    a, e = math.radians(az), math.radians(el)
    horiz = math.cos(a) * front + math.sin(a) * right
    direction = math.cos(e) * horiz + math.sin(e) * upv
    viewup = -math.sin(e) * horiz + math.cos(e) * upv
    return direction / np.linalg.norm(direction), viewup / np.linalg.norm(viewup)


def _polydata(points: np.ndarray, cells: list[np.ndarray], kind: str):
    """vtkPolyData with ``points`` and polygon (``"polys"``) or polyline cells."""
    import vtk
    from vtkmodules.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray

    pd = vtk.vtkPolyData()
    vp = vtk.vtkPoints()
    vp.SetData(numpy_to_vtk(np.ascontiguousarray(points, dtype=float), deep=True))
    pd.SetPoints(vp)
    sizes = np.array([len(c) for c in cells], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    conn = np.concatenate(cells).astype(np.int64) if cells else np.zeros(0, np.int64)
    ca = vtk.vtkCellArray()
    ca.SetData(numpy_to_vtkIdTypeArray(offsets, deep=True),
               numpy_to_vtkIdTypeArray(conn, deep=True))
    if kind == "polys":
        pd.SetPolys(ca)
    else:
        pd.SetLines(ca)
    return pd


def _colour_array(colours: np.ndarray):
    from vtkmodules.util.numpy_support import numpy_to_vtk

    rgb = np.clip(np.round(np.asarray(colours, dtype=float) * 255), 0, 255).astype(np.uint8)
    arr = numpy_to_vtk(np.ascontiguousarray(rgb), deep=True)
    arr.SetName("colours")
    return arr


def scene_actors(scene, *, edges: bool = True, wireframe: bool = False) -> list:
    """VTK actors of a :class:`Scene`: flat-shaded triangles coloured per triangle,
    and (with ``edges``) their boundary edges in red and feature edges (over 30
    degrees) in dark grey; with ``wireframe`` every triangle edge too; polylines and
    points in their colours."""
    import vtk

    actors = []
    if len(scene.triangles):
        pd = _polydata(scene.points, list(scene.triangles), "polys")
        pd.GetCellData().SetScalars(_colour_array(scene.colours))
        mapper = vtk.vtkPolyDataMapper()
        mapper.SetInputData(pd)
        mapper.SetScalarModeToUseCellData()
        mapper.SetColorModeToDirectScalars()
        mapper.SetResolveCoincidentTopologyToPolygonOffset()
        actor = vtk.vtkActor()
        actor.SetMapper(mapper)
        prop = actor.GetProperty()
        prop.SetInterpolationToFlat()
        prop.SetAmbient(0.2)
        prop.SetDiffuse(0.8)
        prop.SetSpecular(0.0)
        prop.BackfaceCullingOff()
        if wireframe:
            prop.EdgeVisibilityOn()
            prop.SetEdgeColor(0.25, 0.27, 0.32)
            prop.SetLineWidth(0.6)
        actors.append(actor)
        if edges:
            actors.extend(_edge_actors(pd))
    if scene.lines:
        pts = np.vstack(scene.lines)
        starts = np.cumsum([0] + [len(p) for p in scene.lines[:-1]])
        cells = [s + np.arange(len(p)) for s, p in zip(starts, scene.lines, strict=True)]
        pd = _polydata(pts, cells, "lines")
        pd.GetCellData().SetScalars(_colour_array(np.asarray(scene.line_colours)))
        actors.append(_line_actor(pd, width=2.0, cell_colours=True))
    if len(scene.dots):
        pd = _polydata(scene.dots, [], "lines")
        verts = vtk.vtkVertexGlyphFilter()
        verts.SetInputData(pd)
        verts.Update()
        actor = _line_actor(verts.GetOutput(), width=1.0, cell_colours=False)
        actor.GetProperty().SetPointSize(6.0)
        actors.append(actor)
    return actors


def _line_actor(pd, *, width: float, cell_colours: bool, rgb=(0.1, 0.1, 0.12)):
    import vtk

    mapper = vtk.vtkPolyDataMapper()
    mapper.SetInputData(pd)
    if cell_colours:
        mapper.SetScalarModeToUseCellData()
        mapper.SetColorModeToDirectScalars()
    else:
        mapper.ScalarVisibilityOff()
    actor = vtk.vtkActor()
    actor.SetMapper(mapper)
    prop = actor.GetProperty()
    prop.SetLineWidth(width)
    prop.SetColor(*rgb)
    prop.LightingOff()
    return actor


def _edge_actors(pd) -> list:
    import vtk

    out = []
    merged = vtk.vtkCleanPolyData()   # faces meshed apart (CAD) share their edge nodes
    merged.SetInputData(pd)
    merged.PointMergingOn()
    merged.SetTolerance(0.0)
    merged.Update()
    for boundary, rgb, width in ((True, (0.85, 0.05, 0.05), 2.5), (False, (0.15, 0.15, 0.18),
                                                                    1.0)):
        fe = vtk.vtkFeatureEdges()
        fe.SetInputData(merged.GetOutput())
        fe.SetBoundaryEdges(boundary)
        fe.SetNonManifoldEdges(boundary)
        fe.SetFeatureEdges(not boundary)
        fe.SetFeatureAngle(30.0)
        fe.SetManifoldEdges(False)
        fe.ColoringOff()
        fe.Update()
        if fe.GetOutput().GetNumberOfCells():
            out.append(_line_actor(fe.GetOutput(), width=width, cell_colours=False, rgb=rgb))
    return out


def fit_camera(renderer, lo: np.ndarray, hi: np.ndarray, direction: np.ndarray,
               viewup: np.ndarray, aspect: float, margin: float = 1.08) -> None:
    """A parallel projection that shows the whole box [lo, hi] seen from ``direction``
    (the box's corners projected on the screen axes), with a small margin."""
    centre = (lo + hi) / 2
    diag = float(np.linalg.norm(hi - lo)) or 1.0
    right = np.cross(-direction, viewup)
    right /= np.linalg.norm(right) or 1.0
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])]) - centre
    half_w = float(np.abs(corners @ right).max())
    half_h = float(np.abs(corners @ viewup).max())
    scale = max(half_h, half_w / aspect, DEFAULT.picture_scale * diag,
                np.finfo(float).tiny) * margin
    cam = renderer.GetActiveCamera()
    cam.ParallelProjectionOn()
    cam.SetFocalPoint(*centre)
    cam.SetPosition(*(centre + direction * 2.0 * diag))
    cam.SetViewUp(*viewup)
    cam.SetParallelScale(scale)
    renderer.ResetCameraClippingRange()


def snapshot(rw) -> np.ndarray:
    """(height, width, 3) uint8 of the window, top row first."""
    import vtk
    from vtkmodules.util.numpy_support import vtk_to_numpy

    w2i = vtk.vtkWindowToImageFilter()
    w2i.SetInput(rw)
    w2i.SetInputBufferTypeToRGB()
    w2i.ReadFrontBufferOff()
    w2i.Update()
    img = w2i.GetOutput()
    w, h, _ = img.GetDimensions()
    arr = vtk_to_numpy(img.GetPointData().GetScalars()).reshape(h, w, -1)[:, :, :3]
    return arr[::-1].copy()
