"""One self-contained HTML page for a batch: summary table, then one section per file.

Public API::

    html_report(results, out_html, *, thumbnails=True, trim_diagrams=True, title=None)
    html_text(results, *, thumbnails=True, trim_diagrams=True, title=None) -> (text, summary)

``results`` is a :class:`converters.batch.BatchResult`, its ``as_dict()`` (the JSON
report ``--report`` writes, or the path of that file), or a list of per-file outcome
dicts as ``run_one`` makes them (``input``, ``output``, ``status``, ``error``,
``code``, ``diagnostics``, ``details``, ``seconds``). An outcome may carry
``thumbnails``: ``{"before": PNG path or bytes, "after": ...}``; with
``thumbnails=True`` the missing ones are rendered from ``input`` and ``output``
(:func:`converters.render.render_array`; a file that cannot be drawn gets a note).
An OBJ input with trimming diagnostics (4xx) also gets its trim diagram inline.

The page needs no server and no network: CSS, script and pictures are inline
(``data:`` URIs), and its Content-Security-Policy forbids loading anything else.
The summary table sorts by a click on a column heading and filters by text and
status; the state is kept in the address (``#sort=seconds:desc&status=failed&q=cube``),
so a sorted, filtered view can be bookmarked.
"""

from __future__ import annotations

import base64
import json
import os
import tempfile
from dataclasses import dataclass
from html import escape

from wfbridge.atomic import atomic_open
from wfbridge.diagnostics import WfbridgeError
from wfbridge.limits import DEFAULT_LIMITS, Limits

__all__ = ["HtmlSummary", "html_report", "html_text", "outcomes_of"]

THUMBNAIL_SIZE = (240, 180)

_CSS = """
body{font:14px/1.4 system-ui,sans-serif;margin:1.5em;color:#222}
h1{font-size:1.4em;margin:0 0 .3em} h2{font-size:1.1em;margin:1.6em 0 .4em}
table{border-collapse:collapse;margin:.4em 0} td,th{border:1px solid #ccc;padding:3px 7px;
text-align:left;vertical-align:top} th{background:#eef1f5}
#summary th{cursor:pointer;user-select:none}
#summary th[aria-sort=ascending]::after{content:" \\25B2"}
#summary th[aria-sort=descending]::after{content:" \\25BC"} td.num{text-align:right}
tr.failed td.status,span.failed{color:#b00;font-weight:bold} tr.ok td.status,span.ok{color:#070}
tr.skipped td.status,span.skipped{color:#777} .controls{margin:.6em 0}
.controls input,.controls select{font:inherit;padding:2px 4px;margin-right:1em}
.thumbs{display:flex;gap:1em;align-items:flex-start} figure{margin:0;width:240px}
figure p{margin:0} figcaption{font-size:.85em;color:#555}
.note{color:#777;font-style:italic} .error{color:#b00} .warning{color:#a60} .fix{color:#067}
section.file{border-top:1px solid #ddd;margin-top:1em}
"""

_JS = """
(function () {
  "use strict";
  var table = document.getElementById("summary");
  var body = table.tBodies[0];
  var heads = Array.prototype.slice.call(table.tHead.rows[0].cells);
  var q = document.getElementById("q"), st = document.getElementById("status");
  var state = {sort: "", dir: "asc"};
  function key(row, col, type) {
    var v = row.cells[col].getAttribute("data-v");
    if (v === null) { v = row.cells[col].textContent; }
    if (type === "num") { var n = parseFloat(v); return isNaN(n) ? -Infinity : n; }
    return v.toLowerCase();
  }
  function sortBy(name, dir) {
    var col = -1, type = "text";
    heads.forEach(function (th, i) {
      if (th.getAttribute("data-key") === name) { col = i; type = th.getAttribute("data-type"); }
      th.removeAttribute("aria-sort");
    });
    if (col < 0) { return; }
    var rows = Array.prototype.slice.call(body.rows);
    rows.sort(function (a, b) {
      var x = key(a, col, type), y = key(b, col, type);
      var c = x < y ? -1 : (x > y ? 1 : 0);
      if (c === 0) {  // ties keep the input order
        return parseInt(a.getAttribute("data-n"), 10) - parseInt(b.getAttribute("data-n"), 10);
      }
      return dir === "desc" ? -c : c;
    });
    rows.forEach(function (r) { body.appendChild(r); });
    heads[col].setAttribute("aria-sort", dir === "desc" ? "descending" : "ascending");
    state.sort = name; state.dir = dir;
  }
  function filter() {
    var text = q.value.toLowerCase(), want = st.value, shown = 0;
    Array.prototype.forEach.call(body.rows, function (r) {
      var ok = (!want || r.getAttribute("data-status") === want) &&
               (!text || r.getAttribute("data-text").indexOf(text) >= 0);
      r.hidden = !ok; if (ok) { shown += 1; }
    });
    document.getElementById("shown").textContent = shown + " of " + body.rows.length + " shown";
  }
  function save() {
    var parts = [];
    if (state.sort) { parts.push("sort=" + encodeURIComponent(state.sort + ":" + state.dir)); }
    if (st.value) { parts.push("status=" + encodeURIComponent(st.value)); }
    if (q.value) { parts.push("q=" + encodeURIComponent(q.value)); }
    var url = parts.length ? "#" + parts.join("&") : location.pathname;
    try { history.replaceState(null, "", url); }
    catch (e) { /* file: pages in some browsers refuse replaceState; the view still works */ }
  }
  function load() {
    var h = location.hash.replace(/^#/, "");
    if (!h) { return; }
    h.split("&").forEach(function (kv) {
      var i = kv.indexOf("="); if (i < 0) { return; }
      var k = kv.slice(0, i), v = decodeURIComponent(kv.slice(i + 1));
      if (k === "sort") { var p = v.split(":"); sortBy(p[0], p[1] === "desc" ? "desc" : "asc"); }
      else if (k === "status") { st.value = v; }
      else if (k === "q") { q.value = v; }
    });
  }
  heads.forEach(function (th) {
    th.addEventListener("click", function () {
      var name = th.getAttribute("data-key");
      sortBy(name, state.sort === name && state.dir === "asc" ? "desc" : "asc");
      save();
    });
  });
  q.addEventListener("input", function () { filter(); save(); });
  st.addEventListener("change", function () { filter(); save(); });
  load(); filter();
  document.body.setAttribute("data-ready", "1");
})();
"""

_COLUMNS = (("n", "#", "num"), ("file", "file", "text"), ("status", "status", "text"),
            ("seconds", "seconds", "num"), ("errors", "errors", "num"),
            ("warnings", "warnings", "num"), ("fixes", "fixes", "num"),
            ("code", "code", "num"), ("message", "first error", "text"))


@dataclass
class HtmlSummary:
    """What :func:`html_report` wrote; ``str()`` is one line."""

    output: str | None
    files: int
    thumbnails: int
    failed: int
    bytes: int = 0

    def __str__(self) -> str:
        return (f"{self.output or '<html>'}: {self.files} file(s), {self.failed} failed, "
                f"{self.thumbnails} thumbnail(s), {self.bytes} bytes")


def outcomes_of(results) -> tuple[list[dict], dict]:
    """(per-file outcomes, batch header) of any accepted ``results`` form."""
    if isinstance(results, (str, os.PathLike)):
        with open(results, encoding="utf-8") as fh:
            results = json.load(fh)
    if hasattr(results, "as_dict"):
        results = results.as_dict()
    if isinstance(results, dict):
        head = {k: v for k, v in results.items() if k != "files"}
        return list(results.get("files", [])), head
    return list(results), {}


def _counts(o: dict) -> dict[str, int]:
    c = {"error": 0, "warning": 0, "fix": 0}
    for d in o.get("diagnostics") or []:
        sev = d.get("severity")
        if sev in c:
            c[sev] += 1
    return c


def _png_bytes(source, size, in_process: bool = False) -> tuple[bytes | None, str]:
    """(PNG bytes, note) of a thumbnail given as bytes or a PNG path, or rendered from a
    model file."""
    if source is None:
        return None, "no file"
    if isinstance(source, (bytes, bytearray)):
        return bytes(source), ""
    p = os.fspath(source)
    if p.lower().endswith(".png"):
        try:
            with open(p, "rb") as fh:
                return fh.read(), ""
        except OSError as exc:
            return None, f"cannot read {p}: {exc.strerror or exc}"
    from ..engine import run
    from .render import render

    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "thumb.png")
        try:  # VTK and OCP on the file's data: a crash costs this picture only
            run(render, p, out, size=size, path=p, what="the thumbnail",
                in_process=in_process, reuse=True)
        except (WfbridgeError, ValueError, OSError) as exc:
            return None, (str(exc).splitlines() or [type(exc).__name__])[0][:200]
        with open(out, "rb") as fh:
            return fh.read(), ""


def _thumbs(o: dict, thumbnails: bool, size, in_process: bool = False
            ) -> list[tuple[str, bytes | None, str]]:
    given = o.get("thumbnails") or {}
    out: list[tuple[str, bytes | None, str]] = []
    for label, key, fallback in (("before", "before", o.get("input")),
                                 ("after", "after", o.get("output"))):
        src = given.get(key)
        if src is None and not thumbnails:
            continue
        if src is None and label == "after" and not fallback:
            out.append((label, None, "no output"))
            continue
        data, note = _png_bytes(src if src is not None else fallback, size, in_process)
        out.append((label, data, note))
    return out


def _base(outcomes: list[dict]) -> str:
    """The folder all inputs share (names are shown relative to it), or ''."""
    names = [os.path.abspath(str(o["input"])) for o in outcomes if o.get("input")]
    if not names:
        return ""
    try:
        base = os.path.commonpath([os.path.dirname(n) for n in names])
    except ValueError:  # different drives
        return ""
    return base if base != os.path.sep else ""


def _name(o: dict, base: str) -> str:
    name = str(o.get("input", ""))
    return os.path.relpath(os.path.abspath(name), base) if base and name else name


def _row(k: int, o: dict, base: str = "") -> str:
    c = _counts(o)
    status = str(o.get("status", ""))
    name = _name(o, base)
    msg = (o.get("error") or "").splitlines()[0][:160] if o.get("error") else ""
    text = " ".join([name, status, msg] + [str(d.get("message", ""))
                                           for d in o.get("diagnostics") or []]).lower()
    secs = o.get("seconds")
    code = o.get("code")
    cells = [
        f'<td class="num">{k}</td>',
        f'<td><a href="#file-{k}" title="{escape(str(o.get("input", "")))}">'
        f"{escape(name)}</a></td>",
        f'<td class="status">{escape(status)}</td>',
        f'<td class="num" data-v="{secs if secs is not None else ""}">'
        f'{"" if secs is None else f"{float(secs):.3f}"}</td>',
        f'<td class="num">{c["error"]}</td>', f'<td class="num">{c["warning"]}</td>',
        f'<td class="num">{c["fix"]}</td>',
        f'<td class="num">{"" if code is None else int(code)}</td>',
        f"<td>{escape(msg)}</td>",
    ]
    return (f'<tr class="{escape(status)}" data-n="{k}" data-status="{escape(status)}" '
            f'data-text="{escape(text)}">' + "".join(cells) + "</tr>")


def _diag_table(diags: list[dict], limits: Limits) -> str:
    if not diags:
        return '<p class="note">no diagnostics</p>'
    rows = ["<table class=\"diagnostics\"><thead><tr><th>line</th><th>col</th>"
            "<th>severity</th><th>code</th><th>message</th></tr></thead><tbody>"]
    for d in diags[:limits.max_report_diagnostics]:
        sev = escape(str(d.get("severity", "")))
        where = escape(str(d.get("element", "")))
        rows.append(f'<tr class="{sev}"><td class="num">{int(d.get("line") or 0)}</td>'
                    f'<td class="num">{int(d.get("col") or 0)}</td><td class="{sev}">{sev}</td>'
                    f'<td>{escape(str(d.get("name", "")))}({escape(str(d.get("code", "")))})'
                    f'</td><td>{escape(str(d.get("message", "")))}'
                    f'{f" <i>({where})</i>" if where else ""}</td></tr>')
    rows.append("</tbody></table>")
    more = len(diags) - limits.max_report_diagnostics
    if more > 0:
        rows.append(f'<p class="note">... and {more} more (Limits.max_report_diagnostics)</p>')
    return "".join(rows)


def _details(details: dict) -> str:
    """Clean-up steps as a table, the manifold figures, then any other detail."""
    if not details:
        return ""
    out = []
    steps = details.get("steps")
    if isinstance(steps, dict) and steps:
        out.append("<h3>clean-up steps</h3><table class=\"steps\"><thead><tr><th>step</th>"
                   "<th>change</th></tr></thead><tbody>")
        for name, change in steps.items():
            text = change if isinstance(change, str) else json.dumps(change, default=str)
            out.append(f"<tr><td>{escape(str(name))}</td><td>{escape(text)}</td></tr>")
        out.append("</tbody></table>")
    fig = [(k, details[k]) for k in ("manifold", "genus", "volume") if k in details]
    if fig:
        out.append("<h3>manifold</h3><table class=\"manifold\"><tbody>")
        for k, v in fig:
            val = f"{v:.6g}" if isinstance(v, float) else str(v)
            out.append(f"<tr><th>{escape(k)}</th><td>{escape(val)}</td></tr>")
        out.append("</tbody></table>")
    rest = [(k, v) for k, v in details.items() if k not in ("steps", "manifold", "genus",
                                                           "volume")]
    if rest:
        out.append("<table class=\"details\"><tbody>")
        for k, v in rest:
            val = v if isinstance(v, str) else json.dumps(v, default=str)
            out.append(f"<tr><th>{escape(str(k))}</th><td>{escape(val)}</td></tr>")
        out.append("</tbody></table>")
    return "".join(out)


def _trim_diagram(o: dict, k: int) -> str:
    """The inline SVG trim diagram of an OBJ input with trimming diagnostics (4xx), or ''."""
    name = str(o.get("input") or "")
    codes = [int(d.get("code") or 0) for d in o.get("diagnostics") or []]
    if not name.lower().endswith(".obj") or not any(400 <= c < 500 for c in codes):
        return ""
    from .domain import domain_svg_text

    try:
        svg, _ = domain_svg_text(name)
    except (WfbridgeError, ValueError, OSError) as exc:
        return f'<p class="note">no trim diagram ({escape(str(exc)[:200])})</p>'
    svg = svg.replace(' id="', f' id="file-{k}-')   # ids stay unique on the page
    return ('<details class="trim" open><summary>trim diagram (hover a marker for its '
            f"diagnostic)</summary>{svg}</details>")


def _section(k: int, o: dict, thumbs, limits: Limits, base: str = "",
             trims: bool = True) -> str:
    status = escape(str(o.get("status", "")))
    out = [f'<section class="file" id="file-{k}"><h2>{k}. {escape(_name(o, base))} '
           f'<span class="{status}">{status}</span></h2>',
           f'<p>output: {escape(str(o.get("output") or "none"))}; '
           f'{float(o.get("seconds") or 0):.3f} s</p>']
    if o.get("error"):
        out.append(f'<p class="error">{escape(str(o["error"]))}</p>')
    if thumbs:
        out.append('<div class="thumbs">')
        for label, data, note in thumbs:
            if data is not None:
                uri = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
                out.append(f'<figure><img alt="{label}" src="{uri}"><figcaption>{label}'
                           "</figcaption></figure>")
            else:
                out.append(f'<figure><p class="note">{label}: no picture '
                           f"({escape(note)})</p></figure>")
        out.append("</div>")
    out.append(_diag_table(list(o.get("diagnostics") or []), limits))
    if trims:
        out.append(_trim_diagram(o, k))
    out.append(_details(o.get("details") or {}))
    out.append("</section>")
    return "".join(out)


def html_text(results, *, thumbnails: bool = True, trim_diagrams: bool = True,
              title: str | None = None, size=THUMBNAIL_SIZE,
              limits: Limits = DEFAULT_LIMITS, in_process: bool = False
              ) -> tuple[str, HtmlSummary]:
    """The page as text (see :func:`html_report`)."""
    outcomes, head = outcomes_of(results)
    if thumbnails and not in_process:
        from ..engine import PRELOAD, preload

        preload(PRELOAD["render"])  # imported once, not in every thumbnail's child
    title = title or (f"wfbridge batch: {head['job']}" if head.get("job") else "wfbridge batch")
    rows, sections, nthumb = [], [], 0
    base = _base(outcomes)
    try:
        for k, o in enumerate(outcomes, start=1):
            thumbs = _thumbs(o, thumbnails, size, in_process)
            nthumb += sum(1 for _, data, _ in thumbs if data is not None)
            rows.append(_row(k, o, base))
            sections.append(_section(k, o, thumbs, limits, base, trim_diagrams))
    finally:
        if thumbnails and not in_process:
            from ..engine import stop_servers

            stop_servers()
    totals = {s: sum(1 for o in outcomes if o.get("status") == s)
              for s in ("ok", "failed", "skipped")}
    info = ", ".join(f"{v} {s}" for s, v in totals.items())
    extra = ""
    if head.get("seconds") is not None:
        extra = f" in {float(head['seconds']):.1f} s with {head.get('workers', 1)} worker(s)"
    heads = "".join(f'<th data-key="{key}" data-type="{typ}">{escape(label)}</th>'
                    for key, label, typ in _COLUMNS)
    options = "".join(f'<option value="{s}">{s}</option>' for s in ("ok", "failed", "skipped"))
    page = (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; "
        "img-src data:; style-src 'unsafe-inline'; script-src 'unsafe-inline'\">"
        f"<title>{escape(title)}</title><style>{_CSS}</style></head><body>"
        f"<h1>{escape(title)}</h1><p>{len(outcomes)} file(s): {info}{extra}"
        f"{f' (names relative to {escape(base)})' if base else ''}</p>"
        '<div class="controls"><label>filter <input id="q" type="search" '
        'placeholder="file or message"></label><label>status <select id="status">'
        f'<option value="">all</option>{options}</select></label>'
        '<span id="shown"></span></div>'
        f'<table id="summary"><thead><tr>{heads}</tr></thead><tbody>'
        + "".join(rows) + "</tbody></table>" + "".join(sections)
        + f"<script>{_JS}</script></body></html>\n")
    return page, HtmlSummary(None, len(outcomes), nthumb, totals["failed"], len(page))


def html_report(results, out_html: str | os.PathLike, *, thumbnails: bool = True,
                trim_diagrams: bool = True,
                title: str | None = None, size=THUMBNAIL_SIZE,
                limits: Limits = DEFAULT_LIMITS, in_process: bool = False) -> HtmlSummary:
    """Write the batch page, atomically.

    Args:
        results: a BatchResult, its ``as_dict()``, the path of its JSON report, or a
            list of outcome dicts.
        out_html: the page.
        thumbnails: render the before (``input``) and after (``output``) pictures an
            outcome does not carry (``outcome["thumbnails"]``); False: only those given.
        trim_diagrams: an OBJ input with trimming diagnostics (4xx) gets its trim
            diagram (``converters.domain``) inline, markers and all.
        title: the page's heading (default: the job).
        size: thumbnail (width, height) in pixels.
        in_process: render the thumbnails in this process, not each in a supervised
            child process (:mod:`wfbridge.converters.engine`; a crash in VTK or OCP on
            a file then ends this process).
    """
    page, summary = html_text(results, thumbnails=thumbnails, trim_diagrams=trim_diagrams,
                              title=title, size=size, limits=limits, in_process=in_process)
    with atomic_open(out_html, "w", encoding="utf-8") as fh:
        fh.write(page)
    summary.output = os.fspath(out_html)
    return summary
