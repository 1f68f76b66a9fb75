"""call and csh are attack surfaces: files come from strangers."""

import os

import pytest

import wfbridge
from wfbridge import Code
from wfbridge.diagnostics import ObjFileError, ObjSecurityError


def test_call_escape_refused(tmp_path):
    (tmp_path / "a.obj").write_text("call ../../etc/passwd\ncall /etc/passwd\nv 0 0 0\n")
    doc, rep = wfbridge.read_lenient(tmp_path / "a.obj")
    assert [d.code for d in rep.errors] == [Code.CALL_OUTSIDE_ROOT] * 2
    assert len(doc.v) == 1 and all(not c.items for c in doc.iter_items()
                                    if isinstance(c, wfbridge.Call))
    with pytest.raises(ObjSecurityError):
        wfbridge.read(tmp_path / "a.obj")


def test_call_symlink_escape_refused(tmp_path):
    outside = tmp_path / "outside"
    inside = tmp_path / "inside"
    outside.mkdir(), inside.mkdir()
    (outside / "secret.obj").write_text("v 9 9 9\n")
    os.symlink(outside / "secret.obj", inside / "link.obj")
    (inside / "a.obj").write_text("call link.obj\n")
    _, rep = wfbridge.read_lenient(inside / "a.obj")
    assert rep.has(Code.CALL_OUTSIDE_ROOT)


def test_call_of_itself_and_mutual_cycle(tmp_path):
    (tmp_path / "self.obj").write_text("v 0 0 0\ncall self.obj\n")
    doc, rep = wfbridge.read_lenient(tmp_path / "self.obj")
    assert [d.code for d in rep.errors] == [Code.CALL_CYCLE] and len(doc.v) == 1
    (tmp_path / "a.obj").write_text("v 0 0 0\ncall b.obj\n")
    (tmp_path / "b.obj").write_text("v 1 0 0\ncall a.obj\n")
    doc, rep = wfbridge.read_lenient(tmp_path / "a.obj")
    assert [d.code for d in rep.errors] == [Code.CALL_CYCLE] and len(doc.v) == 2


def test_call_depth_bounded(tmp_path):
    for k in range(30):
        (tmp_path / f"f{k}.obj").write_text(f"v {k} 0 0\ncall f{k + 1}.obj\n")
    (tmp_path / "f30.obj").write_text("v 30 0 0\n")
    doc, rep = wfbridge.read_lenient(tmp_path / "f0.obj", max_call_depth=8)
    assert [d.code for d in rep.errors] == [Code.CALL_DEPTH]
    assert len(doc.v) == 9


def test_call_fan_out_bounded(tmp_path):
    from dataclasses import replace

    from wfbridge.limits import DEFAULT_LIMITS

    (tmp_path / "leaf.obj").write_text("v 0 0 0\n")
    (tmp_path / "mid.obj").write_text("call leaf.obj\n" * 10)
    (tmp_path / "top.obj").write_text("call mid.obj\n" * 10)
    limits = replace(DEFAULT_LIMITS, max_calls=50)
    doc, rep = wfbridge.read_lenient(tmp_path / "top.obj", limits=limits)
    assert rep.has(Code.LIMIT_EXCEEDED)
    assert len(doc.v) < 50


def test_call_mod_and_missing(tmp_path):
    (tmp_path / "a.obj").write_text("call x.mod\ncall nope.obj\n")
    _, rep = wfbridge.read_lenient(tmp_path / "a.obj")
    assert [d.code for d in rep.errors] == [Code.CALL_MOD_UNSUPPORTED, Code.CALL_NOT_FOUND]
    (tmp_path / "b.mod").write_bytes(b"\x00\x01")
    with pytest.raises(ObjFileError) as info:
        wfbridge.read(tmp_path / "b.mod")
    assert info.value.code == Code.CALL_MOD_UNSUPPORTED


def test_call_from_text_needs_root(tmp_path):
    (tmp_path / "p.obj").write_text("v 1 2 3\n")
    _, rep = wfbridge.loads_lenient("call p.obj\n")
    assert rep.has(Code.CALL_OUTSIDE_ROOT)
    doc = wfbridge.loads("call p.obj\n", root=tmp_path)
    assert doc.v[0, :3].tolist() == [1, 2, 3]


def test_call_arguments_substituted(tmp_path):
    (tmp_path / "p.obj").write_text("v $1 $2 $1\n")
    (tmp_path / "m.obj").write_text("call p.obj 4 5\ncall p.obj 6\n")
    doc, rep = wfbridge.read_lenient(tmp_path / "m.obj")
    assert doc.v[0, :3].tolist() == [4, 5, 4]
    assert rep.has(Code.CALL_ARGUMENT_MISSING) and rep.has(Code.BAD_NUMBER)
    err = next(d for d in rep.errors if d.code == Code.BAD_NUMBER)
    assert err.location.path.endswith("p.obj") and err.location.line == 1


def test_csh_never_runs_by_default(tmp_path):
    marker = tmp_path / "ran"
    (tmp_path / "a.obj").write_text(f"csh touch {marker}\ncsh rm -rf /\nv 0 0 0\n")
    doc, rep = wfbridge.read_lenient(tmp_path / "a.obj")
    assert not marker.exists()
    assert [d.code for d in rep.warnings] == [Code.CSH_NOT_RUN] * 2
    assert "csh rm -rf /\n" in doc.dumps()  # kept, reported, written back
    doc = wfbridge.read(tmp_path / "a.obj")  # strict read does not fail on it either
    assert not marker.exists()


def test_csh_runs_only_when_allowed(tmp_path):
    marker = tmp_path / "ran"
    (tmp_path / "a.obj").write_text(f"csh touch {marker}\ncsh false\ncsh -false\n")
    doc, rep = wfbridge.read_lenient(tmp_path / "a.obj", allow_csh=True)
    assert marker.exists()
    assert [d.code for d in rep.errors] == [Code.CSH_FAILED]  # '-false' ignores its error
    assert rep.has(Code.CSH_RAN)
