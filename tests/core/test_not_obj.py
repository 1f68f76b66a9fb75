"""Files that are not OBJ are recognised by content (FILE_NOT_OBJ 819) and a trailing
run of NUL bytes is a warning (FILE_TRAILING_NUL 820): docs/format.md, "Binary input"
and "Files that are not OBJ"; issue 24."""

import io
import struct
import zipfile

import pytest

import wfbridge
from tests.helpers import SPEC
from wfbridge import Code
from wfbridge.cli import main
from wfbridge.diagnostics import ObjFileError
from wfbridge.reader.formats import recognise, trailing_nuls

STEP = (b"ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('x'),'2;1');\n"
        b"FILE_SCHEMA(('AUTOMOTIVE_DESIGN'));\nENDSEC;\nDATA;\n"
        b"#1=CARTESIAN_POINT('',(0.,0.,0.));\nENDSEC;\nEND-ISO-10303-21;\n")


def _iges() -> bytes:
    def rec(data: str, letter: str, n: int) -> bytes:
        return f"{data:<72}{letter}{n:7d}\n".encode()
    return (rec("a part", "S", 1) + rec("1H,,1H;,4HPART,8Hpart.igs;", "G", 1)
            + rec("     110       1       0       0       0", "D", 1)
            + rec("110,0.,0.,0.,1.,0.,0.;", "P", 1) + rec("S      1G      1D      1P      1",
                                                          "T", 1))


def _stl_binary(header: bytes = b"binary stl") -> bytes:
    tri = struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0)
    return header.ljust(80, b"\0") + struct.pack("<I", 2) + tri * 2


def _glb() -> bytes:
    body = b'{"asset":{"version":"2.0"}}  '
    return b"glTF" + struct.pack("<II", 2, 12 + 8 + len(body)) + struct.pack(
        "<I", len(body)) + b"JSON" + body


def _3mf() -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("[Content_Types].xml", "<Types/>")
        z.writestr("3D/3dmodel.model", "<model/>")
    return buf.getvalue()


FILES = {
    "part.step": (STEP, "a STEP file", "wfbridge import part.step part.obj"),
    "part.igs": (_iges(), "an IGES file", "wfbridge import part.igs part.obj"),
    "part.brep": (b"DBRep_DrawableShape\n\nCASCADE Topology V1, (c) Matra-Datavision\n"
                  b"Locations 0\n", "an OCCT BRep file", "wfbridge import part.brep"),
    "bin.stl": (_stl_binary(), "a binary STL file", "`wfbridge clean bin.stl bin.obj`"),
    "solidhead.stl": (_stl_binary(b"solid made by a tool that writes binary"),
                      "a binary STL file", "wfbridge clean solidhead.stl"),
    "ascii.stl": (b"solid cube\n  facet normal 0 0 1\n    outer loop\n", "an ASCII STL file",
                  "wfbridge clean ascii.stl"),
    "m.ply": (b"ply\nformat ascii 1.0\nelement vertex 0\nend_header\n", "a PLY file",
              "`wfbridge clean m.ply m.obj`"),
    "m.glb": (_glb(), "a binary glTF (GLB) file", "glTF"),
    "m.gltf": (b'{\n  "asset": {"version": "2.0"},\n  "meshes": []\n}\n', "a glTF file",
               "glTF"),
    "m.3mf": (_3mf(), "a 3MF file", "wfbridge clean m.3mf"),
    "m.zip": (b"PK\x03\x04" + bytes(40), "a ZIP archive", "unpack"),
    "m.obj.gz": (b"\x1f\x8b\x08\x00" + bytes(20), "a gzip-compressed file", "gunzip"),
}


@pytest.mark.parametrize("name", sorted(FILES))
def test_recognised_by_content(tmp_path, name):
    data, kind, hint = FILES[name]
    found = recognise(data, name)
    assert found is not None and found.kind.startswith(kind) and hint in found.hint
    # the suffix plays no part: the same bytes named .obj are refused by every read
    f = tmp_path / "renamed.obj"
    f.write_bytes(data)
    for read in (wfbridge.read, wfbridge.read_lenient):
        with pytest.raises(ObjFileError) as err:
            read(f)
        assert err.value.diagnostic.code is Code.FILE_NOT_OBJ
        assert kind in err.value.diagnostic.message


def test_cad_file_named_obj_is_told_to_rename(tmp_path):
    found = recognise(STEP, "sub/p.obj")
    assert found is not None and found.cad
    assert found.hint == "rename it to sub/p.step and read it with " \
                         "`wfbridge import sub/p.step sub/p.obj`"
    # a mesh clean reads, under a name clean does not take by its suffix
    found = recognise(_stl_binary(), "scan.obj")
    assert found is not None and not found.cad
    assert found.hint.startswith("rename it to scan.stl; then `wfbridge clean scan.stl "
                                 "scan.obj`")


@pytest.mark.parametrize("text", [
    b"v 0 0 0\nf 1 1 1\n", b"# solid facet normal\nv 0 0 0\n", b"ply 1 2\n", b"{x\n",
    b"solid\nv 0 0 0\n", b"g ISO-10303-21;\n", b"",
])
def test_obj_files_are_not_recognised_as_something_else(text):
    assert recognise(text, "x.obj") is None


def test_obj_verbs_exit_2_with_one_message(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "part.step").write_bytes(STEP)
    (tmp_path / "out").mkdir()
    expected = ("part.step:0:0: error FILE_NOT_OBJ(820): part.step is a STEP file, not "
                "OBJ: read it with `wfbridge import part.step part.obj`")
    for argv in (["check", "part.step"], ["info", "part.step"],
                 ["upgrade", "part.step"], ["upgrade", "part.step", "-o", "x.obj"],
                 ["upgrade", "part.step", "-o", "out"], ["check", "--strict", "part.step"]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.splitlines() == [expected], argv
    assert not (tmp_path / "x.obj").exists() and not list((tmp_path / "out").iterdir())


def test_trailing_nul_run_is_a_warning(tmp_path, capsys):
    text = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
    for tail, count in ((b"\0", 1), (b"\0\0\0\n", 3), (b"\0\n\0", 2)):
        f = tmp_path / "zbrush.obj"
        f.write_bytes(text + tail)
        for read in (wfbridge.read_lenient, lambda p: (d := wfbridge.read(p), d.report)):
            doc, rep = read(f)
            assert len(doc.v) == 3 and len(doc.faces) == 1
            (w,) = list(rep)
            assert w.code is Code.FILE_TRAILING_NUL and (w.location.line, w.location.col) \
                == (5, 1) and f"{count} NUL" in w.message
        # written back without the NUL bytes
        assert b"\0" not in wfbridge.dumps(doc).encode()
    assert main(["check", "--strict", str(f)]) == 0
    assert "FILE_TRAILING_NUL(821)" in capsys.readouterr().out
    assert trailing_nuls(b"f 1 2 3\n") == 0 and trailing_nuls(b"v\0\n") == 2


@pytest.mark.parametrize("data", [
    b"v 0 0 0\n\0v 1 0 0\n",  # a NUL followed by text
    b"\0\0\0",  # nothing but NUL bytes
    b"v 0\0 0 0\nf 1 1 1\n\0",  # a NUL inside the text, whatever the end
])
def test_other_nul_bytes_still_refuse_the_file(tmp_path, data):
    f = tmp_path / "x.obj"
    f.write_bytes(data)
    with pytest.raises(ObjFileError) as err:
        wfbridge.read_lenient(f)
    assert err.value.diagnostic.code is Code.FILE_NOT_TEXT


def test_large_file_with_trailing_nul(tmp_path):
    # the padding is found at the end of a file larger than the text sniff (64 KiB)
    src = (SPEC / "cube.obj").read_bytes()
    f = tmp_path / "big.obj"
    f.write_bytes(b"# padding comment line\n" * 4000 + src + b"\0" * 5000)
    doc, rep = wfbridge.read_lenient(f)
    assert [d.code for d in rep] == [Code.FILE_TRAILING_NUL]
    assert len(doc.v) == len(wfbridge.read(SPEC / "cube.obj").v)
