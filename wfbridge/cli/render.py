"""``wfbridge render IN OUT``: a shaded picture (PNG) or a trim diagram (SVG).

    wfbridge render IN OUT.png [--view iso|front|top|right|back|left|bottom|AZ,EL]
                    [--size 800x600] [--background 1,1,1|#ffffff] [--up auto|y|z]
                    [--no-edges] [--wireframe]
    wfbridge render IN OUT.svg --domain [--surface N ...]

Exit codes: 0 written, 1 the picture could not be made (nothing to draw, no
offscreen OpenGL, an engine error), 2 usage error or unreadable input.
"""

from __future__ import annotations

import argparse
import sys

from wfbridge.diagnostics import (
    ConversionError,
    MissingExtraError,
    ObjFileError,
    Report,
    WfbridgeError,
)

from .command import (
    EXIT_OK,
    EXIT_PROBLEMS,
    EXIT_USAGE,
    Command,
    in_process,
    print_report,
    register,
    usage_error,
)

#: the named views (converters.render.offscreen.VIEWS; written here so that building
#: the parser imports no engine; tests/converters/test_render.py checks they agree)
VIEWS = ("iso", "front", "back", "left", "right", "top", "bottom")


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = text.lower().split("x")
        return int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must be WIDTHxHEIGHT, not {text!r}") from None


def parse_background(text: str) -> tuple[float, float, float]:
    t = text.strip()
    try:
        if t.startswith("#") and len(t) == 7:
            return tuple(int(t[i:i + 2], 16) / 255 for i in (1, 3, 5))  # type: ignore[return-value]
        r, g, b = (float(x) for x in t.split(","))
        return r, g, b
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"background must be R,G,B in 0..1 or #rrggbb, not {text!r}") from None


def parse_view(text: str):
    if "," in text:
        try:
            az, el = (float(x) for x in text.split(","))
            return az, el
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"view must be a name or AZIMUTH,ELEVATION, not {text!r}") from None
    return text


def _render(ns: argparse.Namespace, report: Report) -> object:
    """The picture and its summary (VTK and OCP at work)."""
    from wfbridge.converters.pictures.render import render

    return render(ns.input, ns.output, view=ns.view, size=ns.size,
                  background=ns.background, up=ns.up, edges=not ns.no_edges,
                  wireframe=ns.wireframe, report=report)


def _picture(ns: argparse.Namespace, report: Report) -> object:
    """Render through the engine boundary: in a supervised child process unless
    ``--in-process`` (:mod:`wfbridge.converters.engine`)."""
    from wfbridge.converters.engine import run_reported

    return run_reported(_render, ns, report=report, path=ns.input, what="render",
                        in_process=in_process(ns))


@register
class Render(Command):
    NAME = "render"
    HELP = "a shaded picture (PNG, JPEG) or, with --domain or an .svg output, trim diagrams"
    DESCRIPTION = ("A shaded picture (PNG; JPEG for a .jpg/.jpeg OUT) of an OBJ, "
                   "STEP/IGES/BRep or mesh file, offscreen; or, with --domain (or an "
                   ".svg OUT), the trim diagram of its surfaces' parameter domains with "
                   "every located diagnostic drawn where it applies. Pictures need the "
                   "cad extra (VTK); trim diagrams need none.")
    EXTRAS = ("needs: the cad extra for pictures (pip install 'wfbridge[cad]': VTK, OCP); "
              "nothing beyond the core for trim diagrams")
    ENGINE = True

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser) -> None:
        p.add_argument("input", metavar="IN")
        p.add_argument("output", metavar="OUT")
        p.add_argument("--view", type=parse_view, default="iso",
                       help=f"{', '.join(VIEWS)} or AZIMUTH,ELEVATION in degrees "
                            "(default iso)")
        p.add_argument("--size", type=parse_size, default=(800, 600),
                       help="WIDTHxHEIGHT in pixels (default 800x600)")
        p.add_argument("--background", type=parse_background, default=(1.0, 1.0, 1.0),
                       help="R,G,B in 0..1 or #rrggbb (default white)")
        p.add_argument("--up", choices=("auto", "y", "z"), default="auto",
                       help="the axis drawn upwards (default auto: y for OBJ and meshes, "
                            "z for CAD)")
        p.add_argument("--no-edges", action="store_true",
                       help="draw no boundary or feature edges (default: drawn)")
        p.add_argument("--wireframe", action="store_true",
                       help="draw every triangle's edges (default: shaded only)")
        p.add_argument("--domain", action="store_true",
                       help="the trim diagram as SVG (default: chosen by an .svg OUT)")
        p.add_argument("--surface", type=int, action="append", default=None, metavar="N",
                       help="with --domain: only surface N (from 1; repeatable; default: all)")

    def run(self, ns: argparse.Namespace) -> int:
        if ns.view not in VIEWS and not isinstance(ns.view, tuple):
            sys.stderr.write(f"wfbridge render: unknown view {ns.view!r}; use "
                             f"{', '.join(VIEWS)} or AZIMUTH,ELEVATION\n")
            return EXIT_USAGE
        if not (ns.domain or ns.output.lower().endswith(".svg")):
            from wfbridge.converters.pictures.render import picture_format

            try:  # a suffix it cannot write is refused before any work (exit 2)
                picture_format(ns.output)
            except ValueError as exc:
                return usage_error(self.NAME, exc)
        report = Report()
        summary: object
        try:
            if ns.domain or ns.output.lower().endswith(".svg"):
                from wfbridge.converters.pictures.domain import domain_svg

                summary = domain_svg(ns.input, ns.output, surface=ns.surface, report=report)
            else:
                summary = _picture(ns, report)
        except (ValueError, ObjFileError, MissingExtraError) as exc:
            print_report(report)
            sys.stderr.write(f"wfbridge render: {exc}\n")
            return EXIT_USAGE
        except (ConversionError, WfbridgeError) as exc:
            print_report(report)
            sys.stderr.write(f"wfbridge render: {exc}\n")
            return EXIT_PROBLEMS
        print_report(report)
        sys.stdout.write(f"{summary}\n")
        return EXIT_OK
