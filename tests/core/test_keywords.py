"""The core's single tables and names: keywords, cstypes, limits, aliases."""

from dataclasses import replace

import pytest

import wfbridge
from wfbridge import keywords, model, reader
from wfbridge.diagnostics import Code, ObjSecurityError
from wfbridge.freeform import basis
from wfbridge.limits import DEFAULT_LIMITS

TEXT = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 2 2 0\nv 3 3 0\nf 1 2 3 4 5 6\nf 1 2 3\n"


def test_one_keyword_table_drives_model_and_reader():
    assert model.ATTRIBUTES == keywords.ATTRIBUTE_KEYWORDS
    assert set(reader.attributes.VALIDATORS) == set(keywords.ATTRIBUTE_KEYWORDS)
    assert {row.kind for row in keywords.KEYWORDS.values()} == set(reader.HANDLERS)
    stop = keywords.scanner_stop_keywords(reader.scan.FAST_KEYWORDS)
    assert "fo" in stop and "curv" in stop and "call" in stop
    assert "g" not in stop and "f" not in stop
    assert keywords.kind_of("vw") is None


def test_one_cstype_tuple():
    assert model.CSTYPES is basis.CSTYPES


def test_code_aliases_keep_numbers_and_printed_names():
    assert Code.BMAT_STEP_MISSING is Code.MISSING_STEP
    assert Code.MIXED_REFERENCE_FORMS == 105
    assert Code.CONTROL_POINT_COUNT.name == "COUNT_MISMATCH"
    assert "BMAT_STEP_INVALID" not in [c.name for c in Code]


def test_old_class_names_are_aliases():
    assert model.Element is model.FreeformElement
    assert model.Raw is model.RawStatement
    assert model.Legacy is model.SupersededElement
    assert model.Connect is model.Connection
    assert reader.apply_attribute is model.apply_attribute
    from wfbridge.writer import fmt, format_float
    assert fmt is format_float


@pytest.mark.parametrize("fast", ["0", "1"])
def test_statement_argument_limit_is_enforced(monkeypatch, fast):
    monkeypatch.setenv("WFBRIDGE_FASTPATH", fast)
    limits = replace(DEFAULT_LIMITS, max_statement_args=5)
    doc, rep = wfbridge.loads_lenient(TEXT, limits=limits)
    assert [d.code for d in rep.errors] == [Code.LIMIT_EXCEEDED]
    assert rep.errors[0].location.line == 7
    assert len(doc.faces) == 2  # reported, still read
    with pytest.raises(ObjSecurityError):
        wfbridge.loads(TEXT, limits=limits)
    _, rep = wfbridge.loads_lenient("g a b c d e f\n", limits=limits)
    assert [d.code for d in rep.errors] == [Code.LIMIT_EXCEEDED]
    assert not wfbridge.loads_lenient(TEXT)[1].errors


def test_builder_resume_and_use_state():
    doc = wfbridge.loads("g part\nusemtl red\nv 0 0 0\n")
    assert doc.current_state.groups == ("part",)
    out = model.Document()
    out.use_state(doc.current_state)
    assert [(a.keyword, a.values) for a in out.items] == [("g", ("part",)),
                                                           ("usemtl", ("red",))]
    out.resume(model.DEFAULT_STATE, model.FreeformAttrs())
    assert out.current_state == model.DEFAULT_STATE
