"""glTF 2.0 output (``.glb`` and ``.gltf``) of a polygon document, through pygltflib.

One glTF mesh per object (``o``; faces outside any object form the mesh ``default``),
named as the object, with one primitive per material (``usemtl``): its triangles
(polygons split by :func:`wfbridge.geometry.triangulate_polygon`), positions, and the
normals (``vn``) and texture coordinates (``vt``) where every corner of the primitive
has them. Each material becomes a glTF PBR material of its name whose base colour is
the MTL ``Kd`` and whose alpha is its ``d`` (opacity; blended below 1), metallic 0,
roughness 1 (a matte surface, as a Lambert ``Kd`` is). A corner keeps its own normal
and texture coordinate: vertices are shared only by corners that agree on all three
indices, so flat shading and UV seams stay as the file has them. ``.glb`` is one
binary file; ``.gltf`` is JSON with the buffer inside it (a data URI), so either is
one self-contained file. Lines and points are not written (glTF viewers draw
triangles); a document with free-form surfaces must be tessellated first.
"""

from __future__ import annotations

import os
from collections import defaultdict

import numpy as np

from wfbridge.atomic import atomic_path
from wfbridge.diagnostics import Code, ConversionError, Location, Report, make_error, require
from wfbridge.geometry import triangulate_polygon

from .formats import write_failed

__all__ = ["write_gltf"]

_FLOAT, _UINT = 5126, 5125  # glTF component types
_ARRAY, _ELEMENTS = 34962, 34963  # buffer view targets


def _groups(doc) -> dict[tuple[str, str | None], list[int]]:
    """Face indices by (object, material), in file order."""
    out: dict[tuple[str, str | None], list[int]] = defaultdict(list)
    states = doc.states
    for k, s in enumerate(doc.faces.state.tolist()):
        st = states[s]
        out[(st.object or "default", st.material)].append(k)
    return out


def _primitive_arrays(doc, faces: list[int]):
    """(positions, normals or None, uvs or None, triangle indices) of some faces."""
    fd = doc.faces
    corners, tris = [], []
    v = np.asarray(doc.v[:, :3], dtype=np.float64)
    base = 0
    for k in faces:
        c = fd.corners[fd.offsets[k]:fd.offsets[k + 1]]
        local = triangulate_polygon(v[c[:, 0]]) if len(c) > 3 else np.array([[0, 1, 2]])
        corners.append(c)
        tris.append(local + base)
        base += len(c)
    every = np.concatenate(corners)
    keys, inverse = np.unique(every, axis=0, return_inverse=True)
    triangles = inverse.reshape(-1)[np.concatenate(tris)].astype(np.uint32)
    pos = v[keys[:, 0]].astype(np.float32)
    normals = uvs = None
    if len(doc.vn) and np.all(keys[:, 2] >= 0):
        n = np.asarray(doc.vn[keys[:, 2]], dtype=np.float64)
        length = np.linalg.norm(n, axis=1, keepdims=True)
        normals = np.where(length > 0, n / np.where(length > 0, length, 1), 0).astype(np.float32)
    if len(doc.vt) and np.all(keys[:, 1] >= 0):
        t = np.asarray(doc.vt[keys[:, 1], :2], dtype=np.float32)
        uvs = np.stack([t[:, 0], 1.0 - t[:, 1]], axis=1).astype(np.float32)  # glTF v is down
    return pos, normals, uvs, triangles.reshape(-1, 3)


class _Blob:
    """The one buffer: its bytes, views and accessors."""

    def __init__(self, pg, g):
        self.pg, self.g = pg, g
        self.data = bytearray()

    def add(self, array: np.ndarray, target: int, vector: bool) -> int:
        pg, g = self.pg, self.g
        while len(self.data) % 4:
            self.data.append(0)
        raw = np.ascontiguousarray(array).tobytes()
        g.bufferViews.append(pg.BufferView(buffer=0, byteOffset=len(self.data),
                                          byteLength=len(raw), target=target))
        self.data += raw
        comp = _FLOAT if array.dtype == np.float32 else _UINT
        kind = {1: "SCALAR", 2: "VEC2", 3: "VEC3"}[array.shape[1] if vector else 1]
        acc = pg.Accessor(bufferView=len(g.bufferViews) - 1, componentType=comp,
                         count=len(array) if vector else array.size, type=kind)
        if vector and target == _ARRAY and array.shape[1] == 3:
            acc.min = [float(x) for x in array.min(axis=0)]
            acc.max = [float(x) for x in array.max(axis=0)]
        g.accessors.append(acc)
        return len(g.accessors) - 1


def _material(pg, name: str | None, materials: dict):
    m = materials.get(name) if name else None
    rgb = list(m.kd) if (m is not None and m.kd is not None) else [0.8, 0.8, 0.8]
    alpha = float(m.opacity) if m is not None else 1.0
    pbr = pg.PbrMetallicRoughness(baseColorFactor=[*map(float, rgb), alpha],
                                  metallicFactor=0.0, roughnessFactor=1.0)
    return pg.Material(name=name or "default", pbrMetallicRoughness=pbr,
                       alphaMode="BLEND" if alpha < 1.0 else "OPAQUE", doubleSided=True)


def gltf_document(doc, report: Report | None = None):
    """The :class:`pygltflib.GLTF2` of a polygon document (buffer not yet attached) and
    its binary buffer."""
    pg = require("pygltflib", "mesh")
    from ..mtl import used_materials

    if doc.surfaces or doc.curves:
        raise make_error(Code.MESH_TESSELLATION_FAILED,
                         "glTF holds triangles: tessellate the free-form first "
                         "(wfbridge tessellate IN OUT.glb does)",
                         Location(getattr(doc, "path", None) or "<document>"),
                         cls=ConversionError)
    materials = used_materials(doc, report) if doc.path else {}
    g = pg.GLTF2(asset=pg.Asset(generator="wfbridge", version="2.0"))
    blob = _Blob(pg, g)
    material_index: dict[str | None, int] = {}
    meshes: dict[str, list] = {}
    for (obj, mat), faces in _groups(doc).items():
        pos, normals, uvs, tris = _primitive_arrays(doc, faces)
        attrs = pg.Attributes(POSITION=blob.add(pos, _ARRAY, True))
        if normals is not None:
            attrs.NORMAL = blob.add(normals, _ARRAY, True)
        if uvs is not None:
            attrs.TEXCOORD_0 = blob.add(uvs, _ARRAY, True)
        if mat not in material_index:
            material_index[mat] = len(g.materials)
            g.materials.append(_material(pg, mat, materials))
        meshes.setdefault(obj, []).append(pg.Primitive(
            attributes=attrs, indices=blob.add(tris.reshape(-1), _ELEMENTS, False),
            material=material_index[mat]))
    for obj, prims in meshes.items():
        g.meshes.append(pg.Mesh(name=obj, primitives=prims))
        g.nodes.append(pg.Node(name=obj, mesh=len(g.meshes) - 1))
    g.scenes.append(pg.Scene(nodes=list(range(len(g.nodes)))))
    g.scene = 0
    g.buffers.append(pg.Buffer(byteLength=len(blob.data)))
    return g, bytes(blob.data)


def write_gltf(doc, path: str | os.PathLike, *, report: Report | None = None) -> None:
    """Write ``.glb`` or ``.gltf``, all or nothing.

    Raises:
        ConversionError: free-form left (MESH_TESSELLATION_FAILED), or the file cannot
            be written (MESH_WRITE_FAILED).
    """
    pg = require("pygltflib", "mesh")
    g, data = gltf_document(doc, report)
    try:
        with atomic_path(path) as tmp:
            g.set_binary_blob(data)
            if str(path).lower().endswith(".gltf"):
                g.convert_buffers(pg.BufferFormat.DATAURI)
                g.save_json(tmp)
            else:
                g.save_binary(tmp)
    except OSError as exc:
        if getattr(exc, "diagnostic", None) is not None:
            raise
        raise write_failed(str(path), exc, report) from exc
