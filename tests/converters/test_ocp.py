"""The one table of OCP names (wfbridge.converters.ocp): loaded on the first call of
``ocp()`` and not before, the same namespace for every job, the install command when
OCP is missing."""

from __future__ import annotations

import subprocess
import sys

import pytest

from wfbridge.converters import ocp as table
from wfbridge.diagnostics import MissingExtraError

pytest.importorskip("OCP")


def test_importing_the_converters_does_not_load_ocp():
    code = ("import sys, wfbridge.converters.ocp, wfbridge.converters.cadexport.brep, "
            "wfbridge.converters.cadexport.step, wfbridge.converters.cadexport.shapes, "
            "wfbridge.converters.cadexport.parallel, wfbridge.converters.cadimport, "
            "wfbridge.converters.cadimport.builder, wfbridge.converters.cadimport.sources, "
            "wfbridge.converters.pictures.render.scene, wfbridge.converters.engine, "
            "wfbridge.converters.jobs\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'OCP'))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"


def test_one_namespace_of_the_ocp_classes_for_every_job():
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopoDS import TopoDS_Face
    from OCP.XCAFDoc import XCAFDoc_DocumentTool

    from wfbridge.converters.cadexport import brep
    from wfbridge.converters.cadexport.brep import kernel
    from wfbridge.converters.cadimport import builder

    k = table.ocp()
    assert table.ocp() is k                      # loaded once
    assert brep.ocp is table.ocp and brep.occ is table.ocp and kernel.ocp is table.ocp
    assert builder.ocp is table.ocp
    assert k.TopoDS_Face is TopoDS_Face and k.TopAbs_FACE is TopAbs_FACE
    assert k.XCAFDoc_DocumentTool is XCAFDoc_DocumentTool
    assert brep.explore is table.explore and builder.explore is table.explore


def test_explore_walks_the_sub_shapes_in_order():
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox

    k = table.ocp()
    box = BRepPrimAPI_MakeBox(1.0, 2.0, 3.0).Shape()
    faces = table.explore(box, k.TopAbs_FACE)
    assert len(faces) == 6
    ex = k.TopExp_Explorer(box, k.TopAbs_EDGE)
    order = []
    while ex.More():
        order.append(ex.Current())
        ex.Next()
    edges = table.explore(box, k.TopAbs_EDGE)
    assert len(edges) == 24 and all(a.IsEqual(b) for a, b in zip(edges, order, strict=True))
    assert table.explore(box, k.TopAbs_VERTEX, k.TopAbs_EDGE) == []   # all inside edges


def test_missing_ocp_names_the_install_command(monkeypatch):
    table.ocp.cache_clear()
    monkeypatch.setitem(sys.modules, "OCP", None)
    try:
        with pytest.raises(MissingExtraError, match=r"pip install 'wfbridge\[cad\]'"):
            table.ocp()
        with pytest.raises(MissingExtraError, match=r"pip install 'wfbridge\[cad\]'"):
            table.explore(None, None)
    finally:
        monkeypatch.undo()
        table.ocp.cache_clear()
    assert table.ocp().TopoDS_Face is not None
