"""``wfbridge import IN OUT.obj``: CAD (STEP, IGES, BRep) to exact OBJ 3.0 free-form."""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable

from .command import JobCommand, positive_float, register, usage_error

UNITS = ("mm", "cm", "m", "in", "ft")


@register
class Import(JobCommand):
    NAME = "import"
    HELP = "CAD (STEP, IGES, BRep) to exact OBJ 3.0 free-form (the mirror of export)"
    DESCRIPTION = ("Read a STEP (.step/.stp), IGES (.iges/.igs) or BRep (.brep) file and "
                   "write it as exact OBJ 3.0 free-form: every face a surf (B-spline and "
                   "Bezier surfaces as they are, analytic ones converted exactly by OCCT), "
                   "every wire a trim or hole of exact curv2, shared edges as con, each "
                   "shell a merging group, names as g/o and colours as usemtl with a .mtl "
                   "beside OUT. See docs/import.md.")
    EXTRAS = "needs: the cad extra (pip install 'wfbridge[cad]': OCP)"
    SUFFIX = ".obj"
    ENGINE = True
    EXTENSIONS = (".step", ".stp", ".iges", ".igs", ".brep", ".brp")

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser) -> None:
        p.add_argument("input", metavar="IN", help=".step/.stp, .iges/.igs or .brep")
        p.add_argument("output", metavar="OUT", help="the .obj to write")
        p.add_argument("--units", default=None, type=str.lower, choices=UNITS,
                       help="the unit the OBJ coordinates are written in (the OBJ "
                            "carries none; default mm, said in the first comment)")
        cls.add_job_options(p)

    @classmethod
    def add_job_options(cls, p) -> None:
        p.add_argument("--tolerance", type=positive_float, default=None, metavar="X",
                       help="the approximation tolerance in the OBJ's units, with "
                            "--approximate (default 1e-6 in the CAD model's units)")
        p.add_argument("--approximate", action="store_true", default=None,
                       help="approximate the surfaces that have no exact NURBS form "
                            "(default: off; they are left out with an error)")

    @classmethod
    def own_options(cls, ns: argparse.Namespace) -> dict:
        opts: dict = {}
        for key in ("units", "tolerance"):
            if getattr(ns, key, None) is not None:
                opts[key] = getattr(ns, key)
        if getattr(ns, "approximate", None):
            opts["approximate"] = True
        return opts

    @classmethod
    def job_function(cls) -> Callable[..., dict]:
        from wfbridge.converters.jobs import import_cad

        return import_cad

    @classmethod
    def validator(cls) -> Callable[..., None] | None:
        from wfbridge.converters.jobs import validate_import

        return validate_import

    def run(self, ns: argparse.Namespace) -> int:
        suffix = os.path.splitext(ns.input)[1].lower()
        if suffix not in self.EXTENSIONS:  # the reader is chosen by the suffix: usage
            return usage_error(self.NAME, f"{ns.input}: import reads STEP (.step, .stp), "
                                          f"IGES (.iges, .igs) and BRep (.brep, .brp) files, "
                                          f"told by the suffix{_content_hint(ns.input)}")
        return self.run_file(ns, ns.input, ns.output)


def _content_hint(path: str) -> str:
    """What the file is by its content (a STEP file under another name), or what to do
    with an .obj file."""
    from wfbridge.reader.formats import recognise

    try:
        with open(path, "rb") as fh:
            head = fh.read(4096)
    except OSError:
        return ""
    found = recognise(head, path)
    if found is not None and found.cad:
        return f"; {path} is {found.kind}: {found.hint.split(' and ')[0]}"
    if found is not None:
        return f"; {path} is {found.kind}"
    if os.path.splitext(path)[1].lower() == ".obj":
        return f"; an OBJ file needs no import: `wfbridge check {path}`"
    return ""
