"""Property tests: random documents survive write/read; mutated files never crash."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import wfbridge
from tests.helpers import corpus_files
from wfbridge.diagnostics import WfbridgeError

floats = st.floats(allow_nan=False, allow_infinity=False, width=64)
names = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_0123456789", min_size=1, max_size=8)


@st.composite
def documents(draw):
    doc = wfbridge.Document()
    nv = draw(st.integers(3, 12))
    w = draw(st.booleans())
    pts = draw(st.lists(st.lists(floats, min_size=4, max_size=4), min_size=nv, max_size=nv))
    doc.add_vertices("v", np.array(pts)[:, :4 if w else 3])
    nt = draw(st.integers(0, 5))
    if nt:
        doc.add_vertices("vt", draw(st.lists(st.lists(floats, min_size=2, max_size=2),
                                             min_size=nt, max_size=nt)))
    for _ in range(draw(st.integers(0, 6))):
        action = draw(st.sampled_from(["face", "line", "points", "group", "material",
                                       "smooth", "comment", "curve"]))
        if action == "face":
            m = draw(st.integers(3, 6))
            v = draw(st.lists(st.integers(0, nv - 1), min_size=m, max_size=m))
            vt = draw(st.lists(st.integers(0, nt - 1), min_size=m, max_size=m)) if nt and \
                draw(st.booleans()) else None
            doc.add_face(v, vt)
        elif action == "line":
            doc.add_line(draw(st.lists(st.integers(0, nv - 1), min_size=2, max_size=5)))
        elif action == "points":
            doc.add_points(draw(st.lists(st.integers(0, nv - 1), min_size=1, max_size=4)))
        elif action == "group":
            doc.use(groups=draw(st.lists(names, min_size=1, max_size=3)))
        elif action == "material":
            doc.use(material=draw(names))
        elif action == "smooth":
            doc.use(smoothing=draw(st.integers(0, 5)))
        elif action == "comment":
            doc.comment(draw(st.text(alphabet="abc xyz=", max_size=10)))
        else:
            deg = draw(st.integers(1, 3))
            segs = draw(st.integers(1, 3))
            k = deg * segs + 1
            cv = draw(st.lists(st.integers(0, nv - 1), min_size=k, max_size=k))
            parm = np.cumsum([0.0] + draw(st.lists(st.floats(0.1, 10), min_size=segs,
                                                   max_size=segs)))
            doc.add_curve("bezier", deg, cv, parm, (parm[0], parm[-1]))
    return doc


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(documents())
def test_random_documents_survive_write_read(doc):
    text = doc.dumps()
    back = wfbridge.loads(text)
    assert back.equals(doc)
    assert back.dumps() == text


SEEDS = [p.read_bytes() for p in corpus_files()]
TOKENS = [b" ", b"\n", b"\\\n", b"/", b"-", b"0", b"1e999", b"#", b"end\n", b"surf", b"curv2 ",
          b"trim 0 1 ", b"call ", b"csh ", b"nan", b"\x00", b"\xff", b"-0", b"99999999999999999"]


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(range(len(SEEDS))), st.lists(st.tuples(
    st.integers(0, 10_000), st.integers(0, 3), st.sampled_from(TOKENS)), max_size=6))
def test_mutated_corpus_files_never_crash(k, edits):
    data = bytearray(SEEDS[k])
    for pos, n, tok in edits:
        pos %= len(data) + 1
        data[pos:pos + n] = tok
    text = data.decode("latin-1")
    try:
        doc, rep = wfbridge.loads_lenient(text)
        doc.dumps()
    except WfbridgeError:
        pass  # a clean error is allowed; anything else escaping is a bug
    try:
        wfbridge.loads(text)
    except WfbridgeError:
        pass
