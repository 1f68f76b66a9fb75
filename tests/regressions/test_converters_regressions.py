"""Independent review of the engine bridges (export, tessellate, clean, batch).

Each test names the promise it checks. Every test here failed when written:
they are bug reports, not regression tests of existing behaviour.

Resource tests run the CLI in a subprocess with a 4 GiB address-space limit and
a timeout, so that a runaway loop or allocation fails the test instead of the
machine. The timeout is a safety net only: ``tessellate`` runs with its time budget
out of reach (``--max-seconds 600``), so what bounds the work is the counted budgets
(points, leaves, curve points) and never the machine's speed.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

import wfbridge
from wfbridge.cli import main

pytest.importorskip("OCP")
pytest.importorskip("pymeshlab")

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "corpus" / "spec"

LIMIT = 4 << 30  # bytes of address space a single CLI run may use
# seconds a single CLI run may take: a safety net. These runs took 1-2.7 s alone and
# 4-12 s with the suite running beside them on this 2-core machine (pytest
# --durations; the slowest, export with `mtllib /dev/zero`, loads OCP): 10 times that.
TIMEOUT = 120
NO_DEADLINE = ("--max-seconds", "600")  # tessellate's time budget cannot decide


# --------------------------------------------------------------------------- helpers


def _limit() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (LIMIT, LIMIT))


def run_cli(*args, timeout: float = TIMEOUT, cwd=None):
    """(returncode, stdout, stderr) of ``python -m wfbridge ARGS`` under the limits;
    a run that does not finish in ``timeout`` seconds fails the test."""
    try:
        p = subprocess.run([sys.executable, "-m", "wfbridge", *map(str, args)],
                           capture_output=True, text=True, timeout=timeout,
                           preexec_fn=_limit, cwd=cwd)
    except subprocess.TimeoutExpired:
        pytest.fail(f"wfbridge {' '.join(map(str, args))} did not finish in {timeout} s "
                    "(unbounded work)")
    return p.returncode, p.stdout, p.stderr


def assert_clean_exit(rc, err, allowed=(0, 1, 2)):
    """The CLI promise: no traceback, exit code 0/1/2."""
    assert "Traceback" not in err, err[-1500:]
    assert rc in allowed, (rc, err[-1500:])


SQUARE = """\
v 0 0 0
v 1 0 0
v 0 1 0
v 1 1 0
cstype bezier
deg 1 1
surf 0 1 0 1 1 2 3 4
parm u 0 1
parm v 0 1
end
"""


def square(tech: str = "") -> str:
    """A flat untrimmed bilinear unit square, with a technique in front."""
    return f"{tech}\n{SQUARE}"


def trimmed_square(vps=("0.1 0.1", "0.9 0.1", "0.9 0.9", "0.1 0.9"),
                   vertices="v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0", rat=False,
                   tech: str = "") -> str:
    """A bilinear unit square trimmed by a polygonal curv2 through four vp."""
    vp = "\n".join(f"vp {p}" for p in vps)
    return f"""{tech}
{vertices}
{vp}
cstype bezier
deg 1
curv2 -4 -3 -2 -1 -4
parm u 0 1 2 3 4
end
cstype {'rat ' if rat else ''}bezier
deg 1 1
surf 0 1 0 1 1 2 3 4
parm u 0 1
parm v 0 1
trim 0 4 1
end
"""


def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


# --------------------------------------------------------------------------- CLI: usage


def test_export_unknown_extension_is_a_usage_error(tmp_path, capsys):
    # promise: no traceback ever reaches the user; a usage error exits 2.
    # step.export raises ValueError for the extension; cmd_export does not catch it.
    rc = main(["export", str(SPEC / "cube.obj"), str(tmp_path / "cube.xyz")])
    assert rc == 2


def test_export_unknown_units_is_a_usage_error(tmp_path, capsys):
    # promise: no traceback; a bad --units is a usage error (exit 2).
    rc = main(["export", str(SPEC / "cube.obj"), str(tmp_path / "cube.step"),
               "--units", "furlong"])
    assert rc == 2


def test_batch_bad_export_option_is_a_usage_error(tmp_path):
    # promise: batch exits 2 on a usage error; a bad --units is not a per-file failure.
    rc = main(["batch", "export", str(SPEC / "cube.obj"), "-o", str(tmp_path / "out"),
               "--jobs", "1", "--no-progress", "--units", "furlong"])
    assert rc == 2


# --------------------------------------------------------------------------- bounded resources


def test_tessellate_stech_cparma_1e9_is_bounded(tmp_path):
    # promise: huge tessellation parameters from a file are bounded with a diagnostic.
    # _cparma_lines allocates np.arange(round(1e9 * degree)) before any limit check.
    src = write(tmp_path, "a.obj", square("stech cparma 1e9 1e9"))
    rc, _, err = run_cli("tessellate", src, tmp_path / "out.obj", *NO_DEADLINE)
    assert_clean_exit(rc, err)
    assert "MESH_TESSELLATION_FAILED" in err


def test_tessellate_stech_cparmb_1e9_is_bounded(tmp_path):
    # promise: bounded resources. `stech cparmb 1e9` gives the trim curve the default
    # ctech ('cparm', 1e9) (_ctech_from_stech) -> _sample allocates 4 x 1e9 floats
    # (MemoryError after ~1 min); untrimmed it runs > 60 s.
    src = write(tmp_path, "a.obj", trimmed_square(tech="stech cparmb 1e9"))
    rc, _, err = run_cli("tessellate", src, tmp_path / "out.obj", *NO_DEADLINE)
    assert_clean_exit(rc, err)
    assert "MESH_TESSELLATION_FAILED" in err


def test_tessellate_ctech_cparm_1e9_is_bounded(tmp_path):
    # promise: bounded resources; `ctech cparm 1e9` from the file.
    # _sample allocates np.arange(1, round(1e9 * degree)) (MAX_CURVE_POINTS is only
    # checked in the adaptive loop).
    src = write(tmp_path, "a.obj", square("ctech cparm 1e9"))
    rc, _, err = run_cli("tessellate", src, tmp_path / "out.obj", *NO_DEADLINE)
    assert_clean_exit(rc, err)
    assert "MESH_TESSELLATION_FAILED" in err


def test_tessellate_stech_cspace_1e_300_is_bounded_in_time(tmp_path):
    # promise: `stech cspace 1e-300` is bounded, never an endless loop.
    # A flat 4-point square ran > 9 minutes: the quadtree stops only at 2M leaves,
    # then _leaf_graph / _in_domain / CDT / 10 refinement passes work on millions of
    # points.
    src = write(tmp_path, "a.obj", square("stech cspace 1e-300"))
    rc, _, err = run_cli("tessellate", src, tmp_path / "out.obj", *NO_DEADLINE)
    assert_clean_exit(rc, err)


def test_tessellate_ctech_cspace_1e_12_is_bounded_in_time(tmp_path):
    # promise: `ctech cspace 1e-12` is bounded. Every range side is sampled to
    # MAX_CURVE_POINTS (200k), then _inside_loop is O(grid points x 800k) (> 9 min).
    src = write(tmp_path, "a.obj", square("ctech cspace 1e-12"))
    rc, _, err = run_cli("tessellate", src, tmp_path / "out.obj", *NO_DEADLINE)
    assert_clean_exit(rc, err)


def test_tessellate_negative_weights_is_bounded_in_time(tmp_path):
    # promise: bounded resources whatever the input; weights 0 or negative.
    # The audit only warns (WEIGHT_NONPOSITIVE); the default `curv` quadtree then
    # refines around the pole (NaN/inf deviations) to the size limit (> 60 s).
    text = trimmed_square(vertices="v 0 0 0 -1\nv 1 0 0 1\nv 0 1 0 -2\nv 1 1 0 1", rat=True)
    src = write(tmp_path, "a.obj", text)
    rc, _, err = run_cli("tessellate", src, tmp_path / "out.obj", *NO_DEADLINE)
    assert_clean_exit(rc, err)


def test_tessellate_trim_far_outside_range_is_bounded(tmp_path):
    # promise: a loop that leaves the range gives a diagnostic; bounded resources.
    # trimmed-nurbs.obj with one trim vp moved to u = 1e6: the reader reports
    # LOOP_OUTSIDE_RANGE, but tessellate_surface triangulates the loop anyway (the
    # surface extrapolated far outside its range) and does not finish (> 120 s).
    text = (SPEC / "trimmed-nurbs.obj").read_text().replace("vp 2.485 -1.030",
                                                            "vp 1e6 -1.030")
    src = write(tmp_path, "a.obj", text)
    rc, _, err = run_cli("tessellate", src, tmp_path / "out.obj", *NO_DEADLINE)
    assert_clean_exit(rc, err)
    assert "MESH_TRIM_FAILED" in err


def test_tessellate_trim_outside_range_is_not_meshed(tmp_path, capsys):
    # promise: a loop that leaves the range gives a diagnostic naming it (as export's
    # BREP_TRIM_FAILED does). tessellate meshes the unit square out to x = 1e6
    # (extrapolated surface), no MESH_TRIM_FAILED.
    text = trimmed_square(vps=("0.1 0.1", "1e6 0.1", "0.9 0.9", "0.1 0.9"))
    src = write(tmp_path, "a.obj", text)
    out = tmp_path / "out.obj"
    main(["tessellate", str(src), str(out)])
    err = capsys.readouterr().err
    if out.exists():
        v = wfbridge.read(out).v
        assert len(v) == 0 or v[:, 0].max() <= 1.0 + 1e-9, v[:, :3].max(axis=0)
    assert "MESH_TRIM_FAILED" in err, err


def test_export_mtllib_device_file_is_bounded(tmp_path):
    # promise: bounded resources / no traceback; an `mtllib` naming a device.
    # mtl.read_mtl does fh.read() of whatever the name points at (no regular-file
    # check, no size cap, no --root check): /dev/zero -> MemoryError traceback.
    src = write(tmp_path, "a.obj", "mtllib /dev/zero\nusemtl red\n"
                + (SPEC / "cube.obj").read_text())
    rc, _, err = run_cli("export", src, tmp_path / "a.step")
    assert_clean_exit(rc, err)
    assert "BREP_MATERIAL_LIBRARY" in err


# --------------------------------------------------------------------------- diagnostics


def test_tessellate_zero_weights_writes_no_nan(tmp_path):
    # promise: a surface that cannot be tessellated is left out with an error
    # (MESH_TESSELLATION_FAILED); the output must be readable OBJ.
    # Actual: `v nan nan nan` rows are written and the exit code is 0.
    text = trimmed_square(vertices="v 0 0 0 0\nv 1 0 0 0\nv 0 1 0 0\nv 1 1 0 0", rat=True)
    src = write(tmp_path, "a.obj", text)
    out = tmp_path / "out.obj"
    rc, _, err = run_cli("tessellate", src, out, *NO_DEADLINE)
    assert_clean_exit(rc, err)
    if out.exists():
        assert "nan" not in out.read_text().lower()
    assert rc == 1 and "MESH_" in err


def test_export_nan_vp_gives_located_diagnostic_and_rest_converts(tmp_path, capsys):
    # promise: diagnostics with PATH:LINE:COL; problems of single elements never stop
    # the rest of the file. A non-finite vp (lenient read keeps it as NaN) makes
    # audit.piece call curv2.geometry(), whose FreeformError escapes read_lenient:
    # "wfbridge: control points must be finite", nothing written.
    text = trimmed_square(vps=("nan 0.1", "0.9 0.1", "0.9 0.9", "0.1 0.9")) + """
v 2 0 0
v 3 0 0
v 2 1 0
v 3 1 0
cstype bezier
deg 1 1
surf 0 1 0 1 -4 -3 -2 -1
parm u 0 1
parm v 0 1
end
"""
    src = write(tmp_path, "a.obj", text)
    out = tmp_path / "a.step"
    rc = main(["export", str(src), str(out)])
    err = capsys.readouterr().err
    assert rc == 1
    assert out.exists(), err                      # the second surface still converts
    assert f"{src}:6:" in err, err                # located at the bad vp / its trim


CURV2_WITHOUT_PARM = """\
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vp 0 0
vp 1 0
vp 1 1
cstype bezier
deg 1
curv2 1 2 3
end
deg 1 1
surf 0 1 0 1 1 2 4 3
parm u 0 1
parm v 0 1
trim 0 2 1
end
surf 0 1 0 1 1 2 4 3
parm u 0 1
parm v 0 1
end
"""


@pytest.mark.parametrize("out", ["a.step", "b.obj"])  # a.obj is the input (issue 10: refused)
def test_curv2_without_parm_is_a_diagnostic(tmp_path, out, capsys):
    # promise: no traceback; a loop that cannot be built is a diagnostic and the rest
    # of the file (the second, untrimmed surf) still converts.
    # curv2 with no `parm u` (MISSING_PARM in the lenient read): model.geometry() ->
    # basis.valid_range() raises IndexError on the empty parm; brep.context.BuildContext.curve2d
    # catches only FreeformError/ConversionError, tessellate._geometry_or_fail only
    # WfbridgeError, so IndexError escapes both.
    src = write(tmp_path, "in.obj", CURV2_WITHOUT_PARM)   # not the output: that is refused
    cmd = "export" if out.endswith(".step") else "tessellate"
    rc = main([cmd, str(src), str(tmp_path / out)])
    err = capsys.readouterr().err
    assert rc == 1
    assert (tmp_path / out).exists(), err


def test_tessellate_invalid_file_stech_with_con_is_a_diagnostic(tmp_path, capsys):
    # promise: no traceback. `stech curv 0 0` alone gives MESH_TESSELLATION_FAILED,
    # but with a `con` in the file _con_forced calls parse_technique outside the
    # per-surface try, and its ValueError escapes tessellate_document.
    text = "stech curv 0 0\n" + (SPEC / "connectivity.obj").read_text()
    src = write(tmp_path, "a.obj", text)
    rc = main(["tessellate", str(src), str(tmp_path / "out.obj")])
    err = capsys.readouterr().err
    assert rc == 1 and "MESH_TESSELLATION_FAILED" in err, err


def test_export_huge_merge_resolution_does_not_drop_faces_silently(tmp_path, capsys):
    # promise: problems of single elements are diagnostics, the rest is written.
    # `mg 1 1e6` (larger than the part): sewing collapses every face, the STEP has
    # 0 faces, and there is not a single diagnostic; exit 0.
    text = (SPEC / "merge-group.obj").read_text().replace("mg 1 0.500000", "mg 1 1e6")
    src = write(tmp_path, "mg.obj", text)
    out = tmp_path / "mg.step"
    rc = main(["export", str(src), str(out)])
    cap = capsys.readouterr()
    faces = int(cap.out.split(": ", 1)[1].split(" faces")[0])
    assert faces == 2 or ("BREP_SEW" in cap.err and rc == 1), cap.out + cap.err


def test_export_write_failure_still_prints_element_diagnostics(tmp_path, capsys):
    # promise: every problem is a PATH:LINE:COL diagnostic. When the writer fails,
    # cmd_export lets ConversionError reach main(), and the element diagnostics
    # already in the report (here the open loop at line 20) are never printed.
    text = trimmed_square(vps=("0.1 0.1", "0.9 0.1", "0.9 0.9", "0.3 0.9")).replace(
        "curv2 -4 -3 -2 -1 -4", "curv2 -4 -3 -2 -1")
    text = text.replace("parm u 0 1 2 3 4", "parm u 0 1 2 3").replace("trim 0 4 1", "trim 0 3 1")
    src = write(tmp_path, "a.obj", text)
    # issue 10: a missing output folder is refused before any work, exit 2 everywhere
    rc = main(["export", str(src), str(tmp_path / "missing-dir" / "a.step")])
    err = capsys.readouterr().err
    assert rc == 2 and "FILE_UNWRITABLE" in err, err
    rc = main(["export", str(src), str(tmp_path / "a.step")])
    err = capsys.readouterr().err
    assert rc == 1
    # issue 11: with its only region skipped the file has no geometry: BREP_EMPTY,
    # raised before any writer runs, and the element diagnostics are still printed
    assert "BREP_EMPTY" in err, err
    assert "BREP_TRIM_FAILED" in err, err


def test_tessellate_huge_coordinates_default_technique(tmp_path, capsys):
    # promise: the [wfbridge] default technique works for any finite file.
    # _diag uses np.linalg.norm, which overflows for 1e300 coordinates: the default
    # stech becomes ('curv', inf, 10) and the surface is left out with
    # "stech curv: values must be finite" -- a technique the file never wrote.
    text = trimmed_square(vertices="v 0 0 0\nv 1e300 0 0\nv 0 1e300 0\nv 1e300 1e300 0")
    src = write(tmp_path, "a.obj", text)
    rc = main(["tessellate", str(src), str(tmp_path / "out.obj")])
    err = capsys.readouterr().err
    assert "values must be finite" not in err, err
    assert rc == 0, err


def test_clean_empty_input_has_no_traceback(tmp_path):
    # promise: no Python traceback for a bad file (`clean IN OUT`).
    # to_meshset builds pymeshlab.Mesh from an empty vertex matrix and the
    # PyMeshLabException escaped main_clean (it only caught OSError/WfbridgeError).
    src = write(tmp_path, "empty.obj", "# nothing\n")
    rc, _, err = run_cli("clean", src, tmp_path / "out.obj")
    assert_clean_exit(rc, err)


def test_clean_all_surfaces_failed_has_no_traceback(tmp_path):
    # promise: no traceback; a free-form file whose only trim encloses no area.
    text = trimmed_square(vps=("0.5 0.5", "0.5 0.5", "0.5 0.5", "0.5 0.5"))
    src = write(tmp_path, "a.obj", text)
    rc, _, err = run_cli("clean", src, tmp_path / "out.obj")
    assert_clean_exit(rc, err)


@pytest.mark.parametrize("name", ["missing.ply", "."])
def test_clean_unreadable_input_exits_2(tmp_path, name, capsys):
    # promise (docs/cli.md, docs/mesh.md): exit 2 for unreadable input.
    # load() wraps pymeshlab's failure into ConversionError, which main_clean mapped to 1.
    rc = main(["clean", str(tmp_path / name), str(tmp_path / "out.obj")])
    assert rc == 2


# --------------------------------------------------------------------------- batch


def test_batch_skip_existing_does_not_skip_a_failed_file(tmp_path):
    # promise: `--skip-existing` skips finished files; exit 1 when any file failed.
    # A failed tessellation still writes its (partial) output (the good surface); the
    # next run with --skip-existing must not count it as done.
    # (A capped technique such as `stech cparma 1e6 1e6` is only a warning now, so the
    # failing file here has an inconsistent second surface instead.)
    inp = tmp_path / "in"
    inp.mkdir()
    write(inp, "half.obj", square("") + "surf 0 1 0 1 1 2 3\nparm u 0 1\nparm v 0 1\nend\n")
    out = tmp_path / "out"
    args = ["batch", "tessellate", str(inp), "-o", str(out), "--jobs", "1", "--no-progress"]
    assert main(args) == 1
    assert main(args + ["--skip-existing"]) == 1


def test_batch_folder_reports_unreadable_entries(tmp_path, capsys):
    # promise: unreadable files are reported (and make the batch exit 1).
    # expand_inputs filters a folder with Path.is_file(), so a dangling .obj link is
    # dropped silently: 1 file, exit 0.
    inp = tmp_path / "in"
    inp.mkdir()
    (inp / "good.obj").write_text((SPEC / "cube.obj").read_text())
    os.symlink(tmp_path / "gone.obj", inp / "broken.obj")
    rc = main(["batch", "upgrade", str(inp), "-o", str(tmp_path / "out"), "--jobs", "1",
               "--no-progress"])
    out = capsys.readouterr().out
    assert "2 file(s)" in out, out
    assert rc == 1


JOB_MODULE = """\
import os
import time


def copy_job(in_path, out_path, options):
    if "die" in os.path.basename(in_path):
        os._exit(9)          # what an OOM kill or a segfault in OCCT/CDT/pymeshlab does
    time.sleep(0.2)          # the other files are still queued when "die" runs
    with open(out_path, "w") as fh:
        fh.write(open(in_path).read())
    return {}
"""


def test_register_job_works_with_worker_processes(tmp_path, monkeypatch):
    # promise (docs/mesh.md): register_job(name, func, suffix) adds a job; jobs=N runs
    # it in worker processes. run_one looks the *name* up in the worker's own JOBS,
    # which a spawned worker never registered: every file fails "unknown job".
    from wfbridge.converters import batch

    write(tmp_path, "reviewjobs.py", JOB_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    import reviewjobs

    monkeypatch.setitem(batch.JOBS, "review-copy",
                        batch.Job("review-copy", reviewjobs.copy_job, ".obj"))
    src = write(tmp_path, "a.obj", "v 0 0 0\n")
    res = batch.run_batch("review-copy", [str(src)], tmp_path / "out", jobs=2)
    assert res.exit_code == 0, res.outcomes


@pytest.mark.parametrize("in_process, code", [(False, "ENGINE_CRASHED"),
                                               (True, "WORKER_FAILED")])
def test_batch_worker_death_does_not_fail_the_other_files(tmp_path, in_process, code):
    # promise: a failing file never stops the others. When the work of one file dies
    # (os._exit here; an OOM kill or a native crash in practice) only that file fails:
    # through the engine boundary (the default) its child process died (701); with
    # in_process=True its worker did, the ProcessPoolExecutor broke, and the files it
    # lost were run again one at a time (814 for the one that kills its worker).
    write(tmp_path, "reviewjobs.py", JOB_MODULE)
    for name in ("a", "b", "c", "die", "d", "e", "f", "g"):
        write(tmp_path, f"{name}.obj", "v 0 0 0\n")
    script = write(tmp_path, "run.py", f"""\
import glob, json, sys
sys.path.insert(0, {str(tmp_path)!r})
from wfbridge.converters.batch import register_job, run_batch
import reviewjobs
register_job("review-copy", reviewjobs.copy_job)
if __name__ == "__main__":
    files = sorted(glob.glob({str(tmp_path / "*.obj")!r}))
    res = run_batch("review-copy", files, {str(tmp_path / "out")!r}, jobs=2,
                    in_process={in_process!r})
    print(json.dumps([o["code"] for o in res.failed]))
    print(json.dumps([o["input"] for o in res.failed]))
""")
    p = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                       timeout=120, preexec_fn=_limit)
    assert p.returncode == 0, p.stderr[-1500:]
    failed = [os.path.basename(x) for x in __import__("json").loads(p.stdout.splitlines()[-1])]
    assert failed == ["die.obj"]
    codes = __import__("json").loads(p.stdout.splitlines()[-2])
    assert codes == [int(wfbridge.Code[code])]


# --------------------------------------------------------------------------- OCCT global state


def test_export_leaves_no_xcaf_document_open(tmp_path):
    # promise: OCCT process-wide state is unchanged after an export.
    # make_xcaf opens a document in the process-wide XCAFApp_Application and nobody
    # closes it: NbDocuments() grows by one per STEP/IGES export (a leak in long-lived
    # batch / dask workers), failed writes included.
    from OCP.XCAFApp import XCAFApp_Application

    from wfbridge.converters.cadexport import step

    app = XCAFApp_Application.GetApplication_s()
    before = app.NbDocuments()
    step.export(SPEC / "cube-materials.obj", tmp_path / "a.step")
    step.export(SPEC / "cube-materials.obj", tmp_path / "a.iges")
    # issue 11: outputs go through wfbridge.atomic, a missing folder is FILE_UNWRITABLE
    with pytest.raises(wfbridge.diagnostics.WfbridgeError):
        step.export(SPEC / "cube-materials.obj", tmp_path / "nodir" / "a.step")
    assert app.NbDocuments() == before
