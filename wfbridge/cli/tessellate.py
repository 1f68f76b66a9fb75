"""``wfbridge tessellate IN OUT``: free-form to polylines and triangles."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from .command import JobCommand, add_reader_options, positive_float, positive_int, register


@register
class Tessellate(JobCommand):
    NAME = "tessellate"
    HELP = "free-form to polylines and triangles, as ctech/stech ask"
    DESCRIPTION = ("Tessellate free-form curves and surfaces as the file's ctech/stech "
                   "ask (or the overrides) and write .obj, .glb/.gltf or any format "
                   "pymeshlab writes. IN may also be a STEP, IGES or BRep file: it is "
                   "imported exactly in memory first, its colours becoming materials. "
                   "OUT is written atomically and never replaces IN.")
    EXTRAS = ("needs: nothing beyond the core for .obj output; the mesh extra "
              "(pip install 'wfbridge[mesh]': pymeshlab, pygltflib) for other formats; "
              "the cad extra for CAD input")
    ENGINE = True
    EXTENSIONS = (".obj", ".step", ".stp", ".iges", ".igs", ".brep", ".brp")

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser) -> None:
        p.add_argument("input", metavar="IN", help="the OBJ file, or a STEP, IGES or BRep file")
        p.add_argument("output", metavar="OUT",
                       help=".obj, .glb, .gltf, or any format pymeshlab writes")
        cls.add_job_options(p)
        add_reader_options(p)

    @classmethod
    def add_job_options(cls, p) -> None:
        p.add_argument("--stech", default=None,
                       help="override the file's surface technique, e.g. 'cparma 2 2' "
                            "(default: the file's stech)")
        p.add_argument("--ctech", default=None,
                       help="override the file's curve technique, e.g. 'cparm 4' "
                            "(default: the file's ctech)")
        p.add_argument("--max-points", type=positive_int, default=None, metavar="N",
                       help="mesh vertices the whole document may make (default 500000)")
        p.add_argument("--max-triangles", type=positive_int, default=None, metavar="N",
                       help="triangles the whole document may make (default 1000000)")
        p.add_argument("--max-seconds", type=positive_float, default=None, metavar="S",
                       help="seconds the whole document may take, in seconds (default "
                            "10; raise it for big files)")
        p.add_argument("--triangulate", action="store_true", default=None,
                       help="triangulate polygons too (default: off, polygons kept)")

    @classmethod
    def own_options(cls, ns: argparse.Namespace) -> dict:
        opts = {k: getattr(ns, k) for k in ("stech", "ctech", "max_points",
                                            "max_triangles", "max_seconds")
                if getattr(ns, k, None) is not None}
        if getattr(ns, "triangulate", None):
            opts["triangulate"] = True
        return opts

    @classmethod
    def job_function(cls) -> Callable[..., dict]:
        from wfbridge.converters.jobs import tessellate

        return tessellate

    @classmethod
    def validator(cls) -> Callable[..., None] | None:
        from wfbridge.converters.jobs import validate_tessellate

        return validate_tessellate

    def run(self, ns: argparse.Namespace) -> int:
        return self.run_file(ns, ns.input, ns.output)
