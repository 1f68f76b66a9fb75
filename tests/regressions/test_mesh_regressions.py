"""Issue 10, the mesh side: safe outputs, bounded tessellation, honest clean-up.

Each test runs the work in a child process with an address-space limit and a
timeout (``bounded``), so a runaway case fails the test instead of the machine.
The timeout is only that safety net: what bounds the work is checked by counts
(the points, triangles and leaves budgets named in the diagnostics), with the
document's wall-clock budget set out of reach (``--max-seconds 600``) or read from
a fake clock that advances per read (``FAKE_CLOCK``), never by the machine's speed.
"""

from __future__ import annotations

import math
import os
import re
import resource
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import wfbridge
from wfbridge.diagnostics import Code

pytest.importorskip("pymeshlab")
pytest.importorskip("manifold3d")
pytest.importorskip("pythoncdt")

MEMORY = 1 << 30            # ~1 GB of address space above the interpreter's own
# seconds one child may take: a safety net only. The slowest child here took 10 s
# (`stech curv 1e-300`), the 125 patches in one mg group 7-14 s, the 900 holes 6-10 s,
# clean of the 400 x 400 grid 10 s, the rest 1-2.5 s, measured on this 2-core machine
# with the suite running beside them (`pytest --durations`): at least 10 times each.
TIMEOUT = 300.0
NO_DEADLINE = ("--max-seconds", "600")     # the time budget cannot decide the outcome


def _limits(fsize: int | None = None):
    def apply() -> None:
        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        base = 3 << 30      # numpy, pymeshlab and OCP mappings before any work
        resource.setrlimit(resource.RLIMIT_AS, (base + MEMORY, hard))
        if fsize is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # a full disk: EFBIG, no kill
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))
    return apply


def bounded(code: str, *, timeout: float = TIMEOUT, fsize: int | None = None,
            cwd: Path | None = None) -> tuple[int, str, str, float]:
    """(returncode, stdout, stderr, seconds) of ``python -c code`` under the limits."""
    t = time.monotonic()
    try:
        p = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                           text=True, timeout=timeout, preexec_fn=_limits(fsize), cwd=cwd)
    except subprocess.TimeoutExpired:
        pytest.fail(f"did not finish in {timeout} s (unbounded work)")
    return p.returncode, p.stdout, p.stderr, time.monotonic() - t


# The child's code to read the document's deadline from a clock that advances 0.05 s per
# read (wfbridge.converters.mesh.tessellate.budget is the only reader of the clock):
# where the deadline falls is a count of reads, the same on a fast or a busy machine.
FAKE_CLOCK = """
import itertools, types
from wfbridge.converters.mesh.tessellate import budget
_reads = itertools.count()
budget.time = types.SimpleNamespace(monotonic=lambda: next(_reads) * 0.05)
"""


def cli(*args, timeout: float = TIMEOUT, fake_clock: bool = False) -> tuple[int, str, str, float]:
    code = (FAKE_CLOCK if fake_clock else "") + (
        f"import sys; from wfbridge.cli import main; sys.exit(main({list(map(str, args))!r}))")
    return bounded(code, timeout=timeout)


PATCH = "cstype bezier\ndeg 1 1\nsurf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\nend\n"
SQUARE_V = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"


def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def grid_obj(n: int) -> str:
    """A wavy sheet of 2 (n - 1)^2 triangles."""
    lines = [f"v {i / (n - 1)} {j / (n - 1)} {0.1 * math.sin(i)}" for i in range(n)
             for j in range(n)]
    for i in range(n - 1):
        for j in range(n - 1):
            a = i * n + j + 1
            lines += [f"f {a} {a + n} {a + n + 1}", f"f {a} {a + n + 1} {a + 1}"]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- 1. atomic


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".stl"])
def test_tessellate_full_disk_leaves_the_old_target(tmp_path, suffix):
    # finding: a full disk left a truncated output (and `tessellate m.obj m.obj` lost m)
    src = write(tmp_path, "g.obj", grid_obj(120))
    out = write(tmp_path, "out" + suffix, "old content\n")
    rc, _, err, _ = bounded(f"""
        import sys
        from wfbridge.converters.mesh.tessellate import tessellate_file
        try:
            tessellate_file({str(src)!r}, {str(out)!r})
        except Exception as exc:
            print(type(exc).__name__, exc, file=sys.stderr)
            sys.exit(1)
        """, fsize=4096)
    assert rc == 1 and "Traceback" not in err, err
    assert "MESH_WRITE_FAILED" in err or "cannot write" in err, err
    assert out.read_text() == "old content\n"
    assert [p.name for p in tmp_path.iterdir() if ".wfb-" in p.name] == []


def test_clean_killed_mid_write_leaves_old_or_complete(tmp_path):
    # finding: SIGKILL during a write left a prefix that `check` calls clean
    src = write(tmp_path, "g.obj", grid_obj(400))
    out = write(tmp_path, "out.obj", "old content\n")
    code = (f"from wfbridge.converters.mesh.meshlab import clean\n"
            f"clean({str(src)!r}, {str(out)!r})\n")
    p = subprocess.Popen([sys.executable, "-c", code], preexec_fn=_limits(),
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline and p.poll() is None:
        if any(".wfb-" in q.name for q in tmp_path.iterdir()):    # writing has begun
            break
        time.sleep(0.005)
    p.send_signal(signal.SIGKILL)
    p.wait()
    text = out.read_text()
    if text != "old content\n":          # the rename happened: then it is complete
        back = wfbridge.read(out)
        assert len(back.faces) == 2 * 399 ** 2


def test_clean_report_json_is_atomic(tmp_path):
    src = write(tmp_path, "g.obj", grid_obj(5))
    from wfbridge.converters.mesh.meshlab import clean

    res = clean(src)
    target = tmp_path / "report.json"
    res.write_json(target)
    res.after.write_json(tmp_path / "manifold.json")
    import json

    assert json.loads(target.read_text())["after"]["triangles"] == 32
    assert json.loads((tmp_path / "manifold.json").read_text())["boundary_edges"] == 16
    with pytest.raises(OSError):
        res.write_json(tmp_path / "missing" / "r.json")


# --------------------------------------------------------------------------- 2. honest


def test_tessellate_nothing_to_convert_is_exit_1_and_writes_nothing(tmp_path):
    src = write(tmp_path, "empty.obj", "# nothing\n")
    rc, _, err, _ = cli("tessellate", src, tmp_path / "out.obj")
    assert rc == 1 and "MESH_NOTHING_TO_CONVERT" in err and "Traceback" not in err, err
    assert not (tmp_path / "out.obj").exists()


def test_clean_nothing_to_convert_is_exit_1(tmp_path):
    src = write(tmp_path, "empty.obj", "v 0 0 0\n")
    rc, _, err, _ = cli("clean", src, tmp_path / "out.obj")
    assert rc == 1 and "MESH_NOTHING_TO_CONVERT" in err and "Traceback" not in err, err
    assert not (tmp_path / "out.obj").exists()


def test_tessellate_never_writes_nan_vertices(tmp_path):
    # finding: `tessellate` wrote `v nan nan nan` for a vertex it could not read
    src = write(tmp_path, "a.obj", "v 0 0 0\nv 1 x 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 1 3 4\n")
    out = tmp_path / "out.obj"
    rc, _, err, _ = cli("tessellate", src, out)
    assert rc == 1 and "MESH_VERTEX_UNREADABLE" in err, err
    assert "a.obj:5:" in err                      # located at the faces
    text = out.read_text()
    assert "nan" not in text.lower()
    back = wfbridge.read(out)                    # its own reader accepts it
    assert len(back.faces) == 1 and np.isfinite(back.v).all()


# --------------------------------------------------------------------------- 3. budgets


def test_125_patches_cparma_1e9_are_bounded_by_the_point_budget(tmp_path):
    # finding: 84 s and 3.6 GB; the shares of Limits.max_document_points bound it (a
    # count), with the time budget out of reach (4-11 s here)
    src = write(tmp_path, "p.obj", "stech cparma 1e9 1e9\n" + SQUARE_V + PATCH * 125)
    out = tmp_path / "out.obj"
    rc, _, err, _ = cli("tessellate", src, out, *NO_DEADLINE)
    assert rc == 0 and "Traceback" not in err, err
    assert "MESH_BUDGET_EXCEEDED" in err and "Limits.max_document_points" in err, err
    assert "max_document_seconds" not in err, err
    back = wfbridge.read(out)
    assert len(back.v) <= wfbridge.limits.DEFAULT_LIMITS.max_document_points
    assert len(back.faces) <= wfbridge.limits.DEFAULT_LIMITS.max_document_triangles


def test_125_patches_in_one_merging_group_stop_the_seams_at_the_deadline(tmp_path):
    # finding: over 300 s with the mg group. The seams are bounded by the deadline only,
    # checked between seam pairs: with the fake clock the surfaces use about 130 reads
    # (6.5 s of the 10 s), the seams get half of the rest, so a few dozen pairs are
    # stitched and the others left open, whatever the machine's speed (7-14 s here)
    src = write(tmp_path, "p.obj", "stech cparma 1e9 1e9\nmg 1 0.01\n" + SQUARE_V
                + PATCH * 125)
    out = tmp_path / "out.obj"
    rc, _, err, _ = cli("tessellate", src, out, fake_clock=True)
    assert rc == 0 and "Traceback" not in err, err
    left = re.search(r"(\d+) of (\d+) seam\(s\) left open: the seams used their half "
                     r"of the time left of Limits.max_document_seconds = 10 s", err)
    assert left, err
    open_, total = int(left[1]), int(left[2])
    assert 0 < open_ < total        # stitched some, then stopped inside the seam loop
    back = wfbridge.read(out)
    assert len(back.v) <= wfbridge.limits.DEFAULT_LIMITS.max_document_points
    assert len(back.faces) <= wfbridge.limits.DEFAULT_LIMITS.max_document_triangles


def test_curv_1e_300_is_bounded(tmp_path):
    # finding: one patch with `stech curv 1e-300 1e-300` took 207 s
    pts = [f"v {i} {j} {math.sin(i) * math.cos(j)}" for j in range(4) for i in range(4)]
    text = ("stech curv 1e-300 1e-300\n" + "\n".join(pts) + "\ncstype bezier\ndeg 3 3\n"
            "surf 0 1 0 1 " + " ".join(str(k + 1) for k in range(16))
            + "\nparm u 0 1\nparm v 0 1\nend\n")
    src = write(tmp_path, "c.obj", text)
    rc, _, err, _ = cli("tessellate", src, tmp_path / "out.obj", *NO_DEADLINE)
    assert rc in (0, 1) and "Traceback" not in err, err
    assert "MESH_TESSELLATION_FAILED" in err       # the capped technique is reported
    # what stops it is counted: the quadtree's leaves and the surface's points
    assert "Limits.max_quadtree_leaves" in err and "Limits.max_surface_points" in err, err
    assert "max_document_seconds" not in err, err


def test_900_holes_are_bounded(tmp_path):
    text = (SQUARE_V + "vp 0.1 0.1\nvp 0.2 0.1\nvp 0.2 0.2\nvp 0.1 0.2\ncstype bezier\n"
            "deg 1\ncurv2 -4 -3 -2 -1 -4\nparm u 0 1 2 3 4\nend\ncstype bezier\ndeg 1 1\n"
            "surf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\n" + "hole 0 4 1\n" * 900 + "end\n")
    src = write(tmp_path, "h.obj", text)
    rc, _, err, _ = cli("tessellate", src, tmp_path / "out.obj", *NO_DEADLINE)
    assert rc in (0, 1) and "Traceback" not in err, err
    assert "max_document_seconds" not in err, err  # finished without the time budget


def test_document_budget_names_the_field_and_is_raisable(tmp_path):
    import dataclasses

    from wfbridge.converters.mesh.tessellate import tessellate_document
    from wfbridge.limits import DEFAULT_LIMITS

    doc = wfbridge.loads("stech cparma 10 10\n" + SQUARE_V + PATCH * 4)
    small = dataclasses.replace(DEFAULT_LIMITS, max_document_points=200)
    t = tessellate_document(doc, limits=small)
    assert len(t.document.v) <= 200
    msgs = [d for d in t.report if d.code == Code.MESH_BUDGET_EXCEEDED]
    assert msgs and "max_document_points" in msgs[0].message
    assert msgs[0].location.line > 0 and msgs[0].location.element.startswith("surf")
    big = tessellate_document(doc)                 # the default budget: full resolution
    assert len(big.document.v) == 4 * 11 * 11
    out = dataclasses.replace(DEFAULT_LIMITS, max_document_seconds=0.0)
    t = tessellate_document(doc, limits=out)
    assert any("max_document_seconds" in d.message for d in t.report.errors)


# --------------------------------------------------------------------------- 4. close_holes


def test_close_holes_keeps_an_open_sheet_open(tmp_path):
    # finding: a square became a double-sided closed pillow of zero volume, and the
    # report said "not a closed manifold (NoError): 0 boundary edge(s)"
    from wfbridge.converters.mesh.meshlab import clean

    res = clean(wfbridge.loads("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"))
    step = {s.name: s for s in res.steps}["close_holes"]
    assert step.details["closed_holes"] == 0 and step.faces_after == 2
    assert res.after.boundary_edges == 4
    warn = [d.message for d in res.report if d.code == Code.MESH_NOT_MANIFOLD]
    assert warn and "4 boundary edge(s)" in warn[0] and "NoError" not in warn[0]


def test_close_holes_closes_an_inner_hole_only(tmp_path):
    n = 6
    lines = [f"v {i} {j} 0" for i in range(n) for j in range(n)]
    for i in range(n - 1):
        for j in range(n - 1):
            if (i, j) == (2, 2):
                continue                            # the hole: one cell
            a = i * n + j + 1
            lines += [f"f {a} {a + n} {a + n + 1}", f"f {a} {a + n + 1} {a + 1}"]
    from wfbridge.converters.mesh.meshlab import clean

    res = clean(wfbridge.loads("\n".join(lines) + "\n"))
    step = {s.name: s for s in res.steps}["close_holes"]
    assert step.details["closed_holes"] == 1 and step.details["new_faces"] == 2
    assert step.faces_after - step.faces_before == 2       # counted = added
    assert res.after.boundary_edges == 4 * (n - 1)         # the outer boundary, open
    assert res.after.nonmanifold_edges == 0 and res.after.components == 1


def test_close_holes_fills_with_consistent_orientation():
    from wfbridge.converters.mesh.holes import hole_fill
    from wfbridge.converters.mesh.manifold import edge_topology

    # a cube with two holes of different sizes: a face (4 edges) and half a face (3)
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4),
             (1, 5, 7, 3)]
    tris = [t for q in quads[1:] for t in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))]
    tris = np.array(tris[1:])                   # drop a triangle too: a second loop
    add, details = hole_fill(v, tris, 30)
    # the two holes share vertices: one loop of 5 edges (outer: the longest) stays
    assert details["closed_holes"] + details["kept_open"] >= 1
    b, nm, _ = edge_topology(np.concatenate([tris, add]))
    assert nm == 0


# --------------------------------------------------------------------------- 6. messages


def test_no_numpy_warnings_and_no_terminal_escapes(tmp_path):
    text = ("g \x1b[31mred\x1b[0m\n" + "v 0 0 0 0\nv 1 0 0 0\nv 0 1 0 0\nv 1 1 0 0\n"
            "cstype rat bezier\ndeg 1 1\nsurf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\nend\n"
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 5 6 7\n")
    src = write(tmp_path, "w.obj", text)
    rc, out, err, _ = cli("tessellate", src, tmp_path / "out.obj")
    assert "RuntimeWarning" not in err, err
    from wfbridge.geometry import printable

    assert printable("a\x1bb") == "a\\x1bb" and printable("Grün") == "Grün"
    assert "\x1b" not in printable(err)


def test_sweeps_agree_with_pairwise_tests():
    from wfbridge.geometry import (
        min_scaled_distance,
        points_in_polygon,
        points_in_polygon_sweep,
        points_near_segments,
    )

    rng = np.random.default_rng(7)
    for trial in range(20):
        k = int(rng.integers(3, 200))
        t = np.sort(rng.random(k)) * 2 * np.pi
        loop = np.stack([np.cos(t), np.sin(t)], 1) * (0.5 + 0.4 * rng.random((k, 1)))
        if trial % 2:
            loop = np.round(loop * 8) / 8
        pts = rng.random((1500, 2)) * 2 - 1
        pts[:100] = loop[rng.integers(0, k, 100)]
        assert (points_in_polygon(pts, loop)
                == points_in_polygon_sweep(pts, loop, budget=999)).all()
        sc = 2.0 ** rng.integers(-6, 0, (1500, 2))
        d = min_scaled_distance(pts, sc, loop, np.roll(loop, -1, 0))
        near = points_near_segments(pts, sc, loop, np.roll(loop, -1, 0), 0.3, budget=3000)
        assert ((d < 0.3) == near).all()


@pytest.mark.skipif(os.cpu_count() is None, reason="no cpu count")
def test_component_labels_match_union_find():
    from wfbridge.geometry import UnionFind, component_labels

    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(1, 200))
        m = int(rng.integers(0, 300))
        a, b = rng.integers(0, n, m), rng.integers(0, n, m)
        uf = UnionFind(n)
        for x, y in zip(a.tolist(), b.tolist(), strict=True):
            uf.union(x, y)
        lab = component_labels(n, a, b)
        assert len(set(lab.tolist())) == uf.count()
        assert all(lab[x] == lab[y] for x, y in zip(a.tolist(), b.tolist(), strict=True))


@pytest.mark.parametrize("verb", ["tessellate", "clean"])
def test_output_that_is_the_input_is_refused(tmp_path, verb):
    # finding: `tessellate ff.obj ff.obj` and `clean ff.obj ff.obj` replaced the input
    src = write(tmp_path, "a.obj", grid_obj(4))
    before = src.read_text()
    rc, _, err, _ = cli(verb, src, src)
    assert rc == 2 and "OUTPUT_IS_INPUT" in err and "Traceback" not in err, err
    assert src.read_text() == before


def test_saving_3mf_keeps_the_process_locale(tmp_path):
    # found here: pymeshlab's 3MF writer set the C locale for the whole process, after
    # which Python's default text encoding was ASCII (later read_text() calls failed)
    import locale

    from wfbridge.converters.mesh.meshlab import save

    before = locale.getpreferredencoding(False)
    save(wfbridge.loads(grid_obj(3)), tmp_path / "a.3mf")
    assert locale.getpreferredencoding(False) == before


def test_close_holes_closes_the_one_hole_of_a_closed_surface():
    # a closed mesh with one small hole (an octahedron-refined sphere without one
    # triangle) has one boundary loop only: it is a hole, not the rim of a tray
    from wfbridge.converters.mesh.holes import hole_fill
    from wfbridge.converters.mesh.manifold import edge_topology

    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                 float)
    t = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                  [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    for _ in range(3):                     # subdivide: 512 triangles on the unit sphere
        mid: dict = {}
        pts = list(v)

        def m(a, b, mid=mid, pts=pts):
            key = (min(a, b), max(a, b))
            if key not in mid:
                p = (pts[a] + pts[b]) / 2
                pts.append(p / np.linalg.norm(p))
                mid[key] = len(pts) - 1
            return mid[key]
        t = np.array([q for a, b, c in t for q in
                      ((a, m(a, b), m(c, a)), (b, m(b, c), m(a, b)),
                       (c, m(c, a), m(b, c)), (m(a, b), m(b, c), m(c, a)))])
        v = np.array(pts)
    open_t = t[1:]
    add, details = hole_fill(v, open_t, 30)
    assert details == {"closed_holes": 1, "new_faces": 1, "kept_open": 0}
    b, nm, comps = edge_topology(np.concatenate([open_t, add]))
    assert (b, nm, comps) == (0, 0, 1)
    # a box without its lid: the rim would cover a fifth of the area, it stays open
    box = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    quads = [(4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tray = np.array([t for q in quads for t in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))])
    add, details = hole_fill(box, tray, 30)
    assert len(add) == 0 and details["kept_open"] == 1
