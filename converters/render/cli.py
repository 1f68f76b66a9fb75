"""``wfbridge render``: the argument parser and the command (the CLI wires it in).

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

__all__ = ["main_render", "parse_background", "parse_size", "parse_view", "render_parser"]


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


def render_parser() -> argparse.ArgumentParser:
    """The argument parser of ``wfbridge render``."""
    from .offscreen import VIEWS

    p = argparse.ArgumentParser(prog="wfbridge render", description=(
        "A shaded picture (PNG) of an OBJ, STEP/IGES/BRep or mesh file, offscreen; or, "
        "with --domain, the trim diagram (SVG) of its surfaces' parameter domains."))
    p.add_argument("input", metavar="IN")
    p.add_argument("output", metavar="OUT")
    p.add_argument("--view", type=parse_view, default="iso",
                   help=f"{', '.join(VIEWS)} or AZIMUTH,ELEVATION in degrees (default iso)")
    p.add_argument("--size", type=parse_size, default=(800, 600), help="WxH (default 800x600)")
    p.add_argument("--background", type=parse_background, default=(1.0, 1.0, 1.0),
                   help="R,G,B in 0..1 or #rrggbb (default white)")
    p.add_argument("--up", choices=("auto", "y", "z"), default="auto",
                   help="the axis drawn upwards (auto: y for OBJ and meshes, z for CAD)")
    p.add_argument("--no-edges", action="store_true", help="no boundary or feature edges")
    p.add_argument("--wireframe", action="store_true", help="draw every triangle's edges")
    p.add_argument("--domain", action="store_true",
                   help="the trim diagram as SVG (also chosen by an .svg output)")
    p.add_argument("--surface", type=int, action="append", default=None, metavar="N",
                   help="--domain: only surface N (from 1; repeatable)")
    return p


def main_render(ns) -> int:
    """``wfbridge render``: ``ns.rest`` holds the arguments (as for clean and batch).
    Prints the diagnostics to stderr and the summary line to stdout."""
    from wfbridge.diagnostics import (
        ConversionError,
        MissingExtraError,
        ObjFileError,
        Report,
        WfbridgeError,
    )

    argv = list(getattr(ns, "rest", None) or [])
    try:
        a = render_parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    report = Report()
    summary: object
    try:
        if a.domain or a.output.lower().endswith(".svg"):
            from ..domain import domain_svg

            summary = domain_svg(a.input, a.output, surface=a.surface, report=report)
        else:
            from . import render

            summary = render(a.input, a.output, view=a.view, size=a.size,
                             background=a.background, up=a.up, edges=not a.no_edges,
                             wireframe=a.wireframe, report=report)
    except (ValueError, ObjFileError, MissingExtraError) as exc:
        sys.stderr.write(f"wfbridge render: {exc}\n")
        return 2
    except (ConversionError, WfbridgeError) as exc:
        for d in report:
            sys.stderr.write(f"{d}\n")
        sys.stderr.write(f"wfbridge render: {exc}\n")
        return 1
    for d in report:
        sys.stderr.write(f"{d}\n")
    sys.stdout.write(f"{summary}\n")
    return 0
