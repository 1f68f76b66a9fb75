"""The README's install command installs every feature: nothing may be skipped for a missing extra.

Other test modules use ``pytest.importorskip`` so that a core-only install can
still run the core tests; this test makes such a skip visible as a failure in
a full install (CI runs the README's full install).
"""

import importlib
import os

import pytest

EXTRAS = {
    "OCP": "cad", "build123d": "cad", "cadquery": "cad",
    "pymeshlab": "mesh", "manifold3d": "mesh", "pythoncdt": "mesh",
    "distributed": "cluster",
}


@pytest.mark.skipif(os.environ.get("WFBRIDGE_CORE_ONLY") == "1",
                    reason="WFBRIDGE_CORE_ONLY=1: testing a core-only install on purpose")
@pytest.mark.parametrize("module", sorted(EXTRAS))
def test_extra_installed(module):
    try:
        importlib.import_module(module)
    except ImportError as exc:  # pragma: no cover - environment problem
        pytest.fail(f"{module} missing: pip install 'wfbridge[{EXTRAS[module]}]' ({exc})")


def test_build123d_and_cadquery_share_one_ocp():
    import build123d
    import cadquery
    import OCP

    box = build123d.Box(1, 2, 3)
    as_cq = cadquery.Shape.cast(box.wrapped)
    assert abs(as_cq.Volume() - 6.0) < 1e-9
    back = build123d.Shape.cast(cadquery.Workplane().box(1, 1, 1).val().wrapped)
    assert abs(back.volume - 1.0) < 1e-9
    assert OCP.__file__  # one OCP module serves both


def test_core_imports_no_engine():
    """check/upgrade work without the CAD or mesh stack: the core never imports them."""
    import subprocess
    import sys

    code = (
        "import sys, wfbridge, wfbridge.cli, wfbridge.freeform\n"
        "from wfbridge.cli import main\n"
        "main(['check', '-q', 'corpus/spec/trimmed-nurbs.obj'])\n"
        "main(['upgrade', 'corpus/spec/legacy-bezier-patch-211.obj', '-o', '/dev/null'])\n"
        "heavy = {'OCP', 'build123d', 'cadquery', 'pymeshlab', 'manifold3d', 'pythoncdt',"
        " 'scipy', 'dask', 'distributed'}\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in heavy))\n"
    )
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root,
                         check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"


@pytest.mark.skipif(os.environ.get("WFBRIDGE_NO_NATIVE") == "1", reason="fallback forced")
def test_native_fast_path_built():
    """setup.py builds the extension optionally; a full install here must have it."""
    try:
        importlib.import_module("wfbridge._fastobj")
    except ImportError as exc:  # pragma: no cover - environment problem
        pytest.fail(f"the native fast path was not built (no C compiler?): {exc}")
