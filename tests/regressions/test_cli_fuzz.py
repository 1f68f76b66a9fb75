"""Issue 10: no traceback from anything a file can hold, over the reader path of every
command that reads OBJ (check, info, upgrade, and tessellate with a fixed coarse
technique). Mutated corpus files run in this process through ``cli.main``, which
must return an exit code of the rule (0, 1, 2) and never raise. Bounded: a few
dozen examples, small files, one coarse technique."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.helpers import SPEC
from wfbridge.cli import main

SEEDS = sorted(p for p in SPEC.glob("*.obj") if p.stat().st_size < 4000)
TOKENS = [b"\x00", b"\xff", b"\\\n", b" 1e999", b" nan", b" -0", b" 9" * 4400, b"\n",
          b" $1", b"call ", b"mtllib \x00x.mtl", b"\x1b[31m", b" -2147483649", b"\t"]


@st.composite
def mutated(draw) -> bytes:
    data = bytearray(SEEDS[draw(st.integers(0, len(SEEDS) - 1))].read_bytes())
    for _ in range(draw(st.integers(1, 6))):
        at = draw(st.integers(0, len(data)))
        kind = draw(st.integers(0, 2))
        if kind == 0:
            data[at:at] = draw(st.sampled_from(TOKENS))
        elif kind == 1:
            data[at:at + draw(st.integers(1, 20))] = b""
        else:
            data[at:at] = draw(st.binary(min_size=1, max_size=8))
    return bytes(data[:20000])


@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=mutated())
def test_every_reading_command_survives_mutated_files(tmp_path, capsys, data):
    src = tmp_path / "f.obj"
    src.write_bytes(data)
    for args in (["check", src], ["check", "--json", "-q", src], ["info", src],
                 ["upgrade", src, "-o", tmp_path / "u.obj"],
                 ["tessellate", "--stech", "cparma 1 1", "--ctech", "cparm 2", src,
                  tmp_path / "t.obj"]):
        rc = main([str(a) for a in args])
        assert rc in (0, 1, 2), (args, rc)
    capsys.readouterr()
