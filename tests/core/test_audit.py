import json

import pytest

import wfbridge
from tests.helpers import CORPUS, SPEC
from wfbridge import Code

MANIFEST = json.loads((CORPUS / "manifest.json").read_text())

# codes that need a setting or a file system state no corpus file can carry:
# each is triggered by the test named here (checked below)
ELSEWHERE = {
    Code.CALL_DEPTH: "test_security.test_call_depth_bounded",
    Code.CSH_FAILED: "test_security.test_csh_runs_only_when_allowed",
    Code.CSH_RAN: "test_security.test_csh_runs_only_when_allowed",
    Code.LIMIT_EXCEEDED: "test_security.test_call_fan_out_bounded",
    Code.FILE_UNREADABLE: "test_reader.test_unreadable_file_is_obj_file_error",
    Code.FILE_UNWRITABLE: "test_atomic.test_missing_folder_and_folder_target",
    Code.OUTPUT_IS_INPUT: "test_atomic.test_refuse_overwrite_of_input",
    Code.FILE_NOT_TEXT: "test_issue10_core.test_binary_input_is_refused",
    Code.FILE_NOT_OBJ: "test_not_obj.test_recognised_by_content",
    Code.FILE_TRAILING_NUL: "test_not_obj.test_trailing_nul_run_is_a_warning",
    Code.FILE_EMPTY: "test_codes_and_paths.test_upgrade_of_an_empty_file_writes_nothing",
    # the command line and the batch runner (codes of options and workers, not of files)
    Code.OPTION_INVALID: "test_batch.test_batch_missing_input_and_unknown_job",
    Code.EXTRA_MISSING: "test_batch.test_batch_scheduler_without_dask_is_extra_missing",
    Code.WORKER_FAILED: ("test_converters_regressions."
                         "test_batch_worker_death_does_not_fail_the_other_files"),
    Code.FILE_NOT_COPIED: "test_cli_regressions.test_batch_copies_mtl_and_texture_maps",
    Code.INPUT_OUTSIDE_ROOT: ("test_nothing_lost."
                              "test_a_file_found_through_a_link_out_of_the_folder_is_not_read"),
}


def corpus_codes() -> set[int]:
    out = set()
    for entry in MANIFEST["files"].values():
        out |= {int(c.split()[1]) for c in entry["result"]["codes"]}
    return out


@pytest.mark.parametrize("code", [c for c in Code if c.value // 100 in (1, 2, 3, 4, 8)],
                         ids=lambda c: c.name)
def test_every_core_code_is_triggered(code):
    assert code.value in corpus_codes() or code in ELSEWHERE, (
        f"no corpus file produces {code.name}")


@pytest.mark.parametrize("rel", sorted(
    k for k in MANIFEST["files"]
    if k.startswith("diagnostics/") and k[:3].isdigit() is False
    and k.split("/")[1][:3].isdigit()))
def test_diagnostic_file_produces_its_code(rel):
    code = int(rel.split("/")[1][:3])
    _, rep = wfbridge.read_lenient(CORPUS / rel)
    assert code in {int(d.code) for d in rep}


def test_corpus_against_manifest():
    from tests.helpers import corpus_mismatches as mismatches

    assert mismatches() == []


def test_check_built_document_polygons():
    doc = wfbridge.Document()
    doc.add_vertices("v", [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    doc.add_face([0, 1, 5])
    doc.add_face([0, 1])
    rep = wfbridge.check(doc)
    assert [d.code for d in rep.errors] == [Code.REF_OUT_OF_RANGE, Code.ARG_COUNT]


def test_spec_examples_are_clean():
    for path in sorted(SPEC.glob("*.obj")):
        _, rep = wfbridge.read_lenient(path)
        if path.name == "connectivity-as-printed.obj":
            assert {d.code for d in rep.errors} == {Code.CON_EMPTY_RANGE, Code.CON_MISMATCH}
        else:
            assert rep.ok, (path.name, [str(d) for d in rep.errors])


def test_connectivity_fixed_example_meets():
    doc = wfbridge.read(SPEC / "connectivity.obj")
    assert len(doc.connections) == 1 and doc.report.ok


def test_check_built_document_weights_and_loops():
    doc = wfbridge.Document()
    doc.add_vertices("v", [[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, -2], [1, 1, 0, 1]])
    doc.add_vertices("vp", [[0.1, 0.1], [0.9, 0.9], [0.9, 0.1], [0.1, 0.9]])
    doc.add_curve2d("bezier", 1, [0, 1, 2, 3, 0], [0, 1, 2, 3, 4])
    doc.add_surface("bezier", (1, 1), [0, 1, 2, 3], [0, 1], [0, 1], (0, 1, 0, 1), rational=True,
                    trims=[wfbridge.Loop("trim", [wfbridge.Piece(0.0, 4.0, 0)])])
    rep = wfbridge.check(doc)
    assert [d.code for d in rep.warnings] == [Code.WEIGHT_NONPOSITIVE] * 2 + [
        Code.LOOP_SELF_INTERSECTS]


def test_clean_loops_are_not_flagged():
    # circles and squares sampled densely: no false self-intersections
    for path in ("trimmed-nurbs.obj", "two-trim-regions.obj", "trim-special-curve.obj"):
        _, rep = wfbridge.read_lenient(SPEC / path)
        assert not rep.has(Code.LOOP_SELF_INTERSECTS)


@pytest.mark.parametrize("code", sorted(ELSEWHERE), ids=lambda c: c.name)
def test_the_tests_named_for_codes_exist(code):
    module, _, func = ELSEWHERE[code].partition(".")
    files = list((CORPUS.parent / "tests").rglob(f"{module}.py"))
    assert files, f"{ELSEWHERE[code]}: no tests/**/{module}.py"
    text = files[0].read_text()
    assert f"def {func}(" in text, f"{ELSEWHERE[code]}: no such test"
    assert f"Code.{code.name}" in text or str(int(code)) in text, (
        f"{ELSEWHERE[code]} does not mention {code.name}")
