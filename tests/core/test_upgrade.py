import numpy as np

import wfbridge
from tests.helpers import CORPUS, SPEC
from wfbridge import Code
from wfbridge.upgrade import PATCH_ORDER


def test_bezier_patch_equals_spec_30_version():
    old = wfbridge.read(SPEC / "legacy-bezier-patch-211.obj")
    rep = wfbridge.upgrade(old)
    new = wfbridge.read(SPEC / "legacy-bezier-patch-30.obj")
    assert old.equals(new, comments=False)
    assert [d.code for d in rep.fixes] == [Code.SUPERSEDED]
    # the reordering rule, stated independently: 3.0 point (i, j) = 2.11 point 4 (3 - j) + i
    assert (PATCH_ORDER + 1).tolist() == [13, 14, 15, 16, 9, 10, 11, 12, 5, 6, 7, 8, 1, 2, 3, 4]
    # and the geometry is the same surface
    np.testing.assert_allclose(old.surfaces[0].evaluate([0.3], [0.7]),
                               new.surfaces[0].evaluate([0.3], [0.7]))


def test_cardinal_curve_equals_spec_30_version():
    old = wfbridge.read(SPEC / "legacy-cardinal-curve-211.obj")
    wfbridge.upgrade(old)
    new = wfbridge.read(SPEC / "legacy-cardinal-curve-30.obj")
    assert old.equals(new, comments=False)
    text = old.dumps()
    assert "cstype cardinal\ndeg 3\ncurv 0 3 1 2 3 4 5 6\nparm u 0 1 2 3\nend\n" in text
    assert "cdc" not in text


def test_upgrade_written_form_reads_back_equal():
    doc, _ = wfbridge.read_lenient(CORPUS / "diagnostics/114-superseded.obj")
    wfbridge.upgrade(doc)
    text = doc.dumps()
    assert "fo " not in text and "bzp" not in text and "res" not in text and "cdc" not in text
    back, rep = wfbridge.loads_lenient(text)
    assert back.equals(doc)
    assert not rep.has(Code.SUPERSEDED)
    assert "stech cparma 1.3333333333333333 1.3333333333333333" in text


def test_state_restored_for_later_30_statements():
    text = """v 0 0 0
v 1 0 0
v 2 0 0
v 3 0 0
cstype bspline
deg 1
g legacy
usemtl red
bsp 1 2 3 4 1 2 3 4 1 2 3 4 1 2 3 4
g later
curv 0 1 1 2 3
parm u 0 0 0.5 1 1
end
"""
    doc = wfbridge.loads(text)
    assert wfbridge.check(doc).ok
    wfbridge.upgrade(doc)
    out = doc.dumps()
    back = wfbridge.loads(out)
    assert back.equals(doc)
    surf, curve = back.surfaces[0], back.curves[0]
    assert surf.cstype == "bspline" and surf.degree == (3, 3)
    assert surf.state.groups == ("legacy",) and surf.state.material == "red"
    assert surf.parm("u").tolist() == [-3, -2, -1, 0, 1, 2, 3, 4]
    assert curve.cstype == "bspline" and curve.degree == (1,)  # restored
    assert wfbridge.check(back).ok


def test_con_renumbered_when_patches_add_surfaces():
    base = "".join(f"v {x} {y} 0\n" for y in range(4) for x in range(4))
    text = base + """vp 0 0
vp 1 0
cstype bezier
deg 1
curv2 1 2
parm u 0 1
end
bzp 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16
deg 1 1
surf 0 1 0 1 1 2 5 6
parm u 0 1
parm v 0 1
end
surf 0 1 0 1 2 3 6 7
parm u 0 1
parm v 0 1
end
con 1 0 1 1 2 0 1 1
"""
    doc, _ = wfbridge.loads_lenient(text)
    first = doc.connections[0]
    assert (first.surf1, first.surf2) == (0, 1)
    wfbridge.upgrade(doc)
    con = doc.connections[0]
    assert (con.surf1, con.surf2) == (1, 2)  # the patch became surface 1
    assert "con 2 0 1 1 3 0 1 1" in doc.dumps()


def test_upgrade_writes_latin1_lines_back_as_their_bytes(tmp_path):
    # to a file, to standard output and in place: a line that is not UTF-8 is written
    # back as the bytes it was read from (not re-encoded as UTF-8)
    import subprocess
    import sys

    data = b"g caf\xe9\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
    src = tmp_path / "a.obj"
    src.write_bytes(data)
    run = [sys.executable, "-m", "wfbridge", "upgrade"]
    out = tmp_path / "b.obj"
    assert subprocess.run([*run, str(src), "-o", str(out)], capture_output=True).returncode == 0
    assert out.read_bytes() == data
    res = subprocess.run([*run, str(src)], capture_output=True)
    assert res.returncode == 0 and res.stdout == data
    res = subprocess.run([*run, str(src), "--in-place"], capture_output=True)
    assert res.returncode == 0, res.stderr
    # nothing to upgrade: the file is left as it was, without a backup
    assert src.read_bytes() == data and not (tmp_path / "a.obj.bak").exists()
    src.write_bytes(data.replace(b"v 0 0 0", b"v  0 0 0"))  # rewritten: Latin-1 kept
    res = subprocess.run([*run, str(src), "--in-place"], capture_output=True)
    assert res.returncode == 0, res.stderr
    assert src.read_bytes() == data
    assert (tmp_path / "a.obj.bak").read_bytes() == data.replace(b"v 0 0 0", b"v  0 0 0")
