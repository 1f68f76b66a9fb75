"""``wfbridge clean IN [OUT]``: the pymeshlab clean-up pipeline, step by step."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable

from wfbridge.diagnostics import Code, ConversionError, Report, WfbridgeError

from .command import (
    EXIT_OK,
    EXIT_PROBLEMS,
    EXIT_USAGE,
    JobCommand,
    add_reader_options,
    positive_float,
    positive_int,
    register,
    usage_error,
)

#: The clean-up steps, in order (as ``wfbridge.converters.mesh.meshlab.STEP_NAMES``; written
#: out here so that building the parser imports no converter; a test keeps them equal).
STEP_NAMES = (
    "remove_duplicate_vertices",
    "merge_close_vertices",
    "remove_duplicate_faces",
    "remove_zero_area_faces",
    "remove_unreferenced_vertices",
    "repair_non_manifold_edges",
    "repair_non_manifold_vertices",
    "close_holes",
)

_METHODS = {"remove": "Remove Faces", "split": "Split Vertices"}


def _step_list(value: str) -> list[str]:
    return [s.strip() for s in value.split(",") if s.strip()]


def clean_step(value: str) -> str:
    """An argparse type: one clean-up step name."""
    name = value.strip()
    if name not in STEP_NAMES:
        raise argparse.ArgumentTypeError(f"unknown clean step {value!r}; steps are "
                                         f"{', '.join(STEP_NAMES)}")
    return name


def clean_steps(value: str) -> str:
    """An argparse type: comma-separated clean-up step names (at least one)."""
    names = _step_list(value)
    if not names:
        raise argparse.ArgumentTypeError("name at least one clean step")
    for name in names:
        clean_step(name)
    return value


@register
class Clean(JobCommand):
    NAME = "clean"
    HELP = "mesh clean-up through pymeshlab"
    DESCRIPTION = ("Clean a mesh with pymeshlab and report what each step changed. OBJ "
                   "input is read strictly (free-form is tessellated); other formats "
                   "are read by pymeshlab. Without OUT nothing is written; OUT is "
                   "written atomically and never replaces IN.")
    EXTRAS = "needs: the mesh extra (pip install 'wfbridge[mesh]': pymeshlab)"
    EXTENSIONS = (".obj", ".ply", ".stl", ".off", ".3mf")
    ENGINE = True

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser) -> None:
        p.add_argument("input", metavar="IN", help="OBJ (free-form is tessellated) or any "
                       "format pymeshlab reads")
        p.add_argument("output", metavar="OUT", nargs="?", default=None,
                       help=".obj (groups and materials kept) or .ply/.stl/.off/.3mf ...")
        cls.add_job_options(p)
        p.add_argument("--json", action="store_true",
                       help="print the result as JSON (default: a text summary)")
        p.add_argument("--no-progress", dest="quiet_progress", action="store_true",
                       help="no progress line per step on standard error (default: one "
                            "line before each step)")
        add_reader_options(p, strict=False)

    @classmethod
    def add_job_options(cls, p) -> None:
        p.add_argument("--skip-clean-step", action="append", dest="skip_clean_step",
                       default=None, metavar="STEP", type=clean_step,
                       help="a clean-up step to leave out (repeatable; default: none); steps: "
                            + ", ".join(STEP_NAMES))
        p.add_argument("--only-clean-steps", dest="only_clean_steps", default=None,
                       metavar="STEP,STEP", type=clean_steps,
                       help="comma-separated steps to run, the others left out (default: "
                            "every step)")
        # the old spellings, kept working: --no-<step>, --only (clean), --skip-step (batch)
        for name in STEP_NAMES:
            p.add_argument(f"--no-{name.replace('_', '-')}", dest="skip_clean_step",
                           action="append_const", const=name, help=argparse.SUPPRESS)
        p.add_argument("--only", dest="only_clean_steps", type=clean_steps,
                       help=argparse.SUPPRESS)
        p.add_argument("--skip-step", action="append", dest="skip_clean_step",
                       type=clean_step, help=argparse.SUPPRESS)
        p.add_argument("--merge-tolerance", type=positive_float, default=None, metavar="X",
                       help="merge_close_vertices distance, above 0, in the file's units "
                            "(default 1e-6 x bounding-box diagonal)")
        p.add_argument("--max-hole-size", type=positive_int, default=None, metavar="N",
                       help="close holes of at most N edges (default 30)")
        p.add_argument("--non-manifold", choices=sorted(_METHODS), default=None,
                       help="repair non-manifold edges by removing faces (default) or "
                            "splitting vertices")

    @classmethod
    def own_options(cls, ns: argparse.Namespace) -> dict:
        opts: dict = {}
        if getattr(ns, "skip_clean_step", None):
            opts["skip"] = list(ns.skip_clean_step)
        if getattr(ns, "only_clean_steps", None):
            opts["steps"] = _step_list(ns.only_clean_steps)
        for key in ("merge_tolerance", "max_hole_size"):
            if getattr(ns, key, None) is not None:
                opts[key] = getattr(ns, key)
        if getattr(ns, "non_manifold", None):
            opts["non_manifold_method"] = _METHODS[ns.non_manifold]
        return opts

    @classmethod
    def job_function(cls) -> Callable[..., dict]:
        from wfbridge.converters.jobs import clean

        return clean

    @classmethod
    def validator(cls) -> Callable[..., None] | None:
        from wfbridge.converters.jobs import validate_clean

        return validate_clean

    @classmethod
    def job_options(cls, ns: argparse.Namespace) -> dict:
        opts = super().job_options(ns)
        if not getattr(ns, "quiet_progress", False):
            def progress(step: str, vertices: int, faces: int) -> None:
                sys.stderr.write(f"wfbridge clean: {step} ({vertices} vertices, "
                                 f"{faces} faces)\n")
                sys.stderr.flush()

            opts["progress"] = progress
        return opts

    def run(self, ns: argparse.Namespace) -> int:
        return self.run_file(ns, ns.input, ns.output)

    def failed(self, ns: argparse.Namespace, exc: Exception, report: Report) -> int:
        if isinstance(exc, ValueError):
            return usage_error(self.NAME, exc)
        if isinstance(exc, (OSError, WfbridgeError)):
            sys.stderr.write(f"{getattr(exc, 'diagnostic', None) or exc}\n")
            # an input pymeshlab cannot read is unreadable input (exit 2), as for OBJ
            unreadable = getattr(exc, "code", None) is Code.FILE_UNREADABLE
            return (EXIT_PROBLEMS if isinstance(exc, ConversionError) and not unreadable
                    else EXIT_USAGE)
        return super().failed(ns, exc, report)

    def report(self, ns: argparse.Namespace, res: dict, report: Report) -> int:
        r = res["result"]
        if ns.json:
            sys.stdout.write(self.final_names(json.dumps(r.as_dict(), indent=1,
                                                         default=str)) + "\n")
        else:
            sys.stdout.write(self.final_names(r.summary()) + "\n")
            for d in report:
                if d.severity.value != "fix":
                    sys.stderr.write(f"{d}\n")
        failed = any(s.error for s in r.steps) or bool(report.errors)
        return EXIT_PROBLEMS if failed else EXIT_OK
