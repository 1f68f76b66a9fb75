"""converters.htmlreport: the batch page, read as HTML and opened in headless Chromium.

The browser test drives Chromium through the DevTools protocol over
``--remote-debugging-pipe`` (file descriptors 3 and 4, NUL-separated JSON), so it
needs nothing beyond the standard library and the Debian package ``chromium``
(``apt-get install -y chromium``); without it the test skips and says so.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import time
from html.parser import HTMLParser
from pathlib import Path

import pytest

from wfbridge.converters.pictures.htmlreport import html_report, html_text

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "corpus" / "spec"
DIAG = ROOT / "corpus" / "diagnostics"
PNG_1PX = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAIAAACQd1PeAAAADElEQVR4nGP4z8AAAAMBAQDJ/pLvAAAAAElFTkSuQmCC")


def _outcome(name, status, seconds, diags=(), details=None, code=None, error=None):
    return {"input": name, "output": None, "status": status, "error": error,
            "error_type": None, "code": code, "seconds": seconds, "details": details or {},
            "diagnostics": [{"path": name, "line": ln, "col": 1, "severity": sev,
                             "code": c, "name": n, "message": m}
                            for ln, sev, c, n, m in diags],
            "thumbnails": {"before": PNG_1PX}}


OUTCOMES = [
    _outcome("b.obj", "ok", 0.5, [(3, "fix", 603, "MESH_CLEAN_STEP", "merged 4 vertices")],
             {"steps": {"merge_close_vertices": "-4 vertices", "close_holes": "no change"},
              "manifold": True, "genus": 0, "volume": 8.0}),
    _outcome("a.obj", "failed", 2.25, [(21, "error", 402, "LOOP_GAP", "trim: gap <1.12> & more")],
             code=402, error="a.obj:21:1: error LOOP_GAP(402): trim: gap"),
    _outcome("c.obj", "skipped", 0.0),
    _outcome("d.obj", "ok", 1.0),
]


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.rows = 0
        self.srcs: list[str] = []
        self.in_summary = False
        self.meta: list[dict] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table" and a.get("id") == "summary":
            self.in_summary = True
        if tag == "tr" and self.in_summary and "data-n" in a:
            self.rows += 1
        if tag in ("img", "script", "link", "iframe"):
            self.srcs.append(a.get("src") or a.get("href") or "")
        if tag == "meta":
            self.meta.append(a)

    def handle_endtag(self, tag):
        if tag == "table":
            self.in_summary = False


def test_page_is_self_contained_with_one_row_per_file():
    text, summary = html_text(OUTCOMES, thumbnails=False)
    page = _Page()
    page.feed(text)
    assert page.rows == len(OUTCOMES) == summary.files
    assert summary.failed == 1 and summary.thumbnails == 4
    assert all(s == "" or s.startswith("data:image/png;base64,") for s in page.srcs)
    csp = [m["content"] for m in page.meta if m.get("http-equiv") == "Content-Security-Policy"]
    assert csp and "default-src 'none'" in csp[0]
    assert "gap &lt;1.12&gt; &amp; more" in text            # messages are escaped
    assert "merge_close_vertices" in text and "-4 vertices" in text and "genus" in text


def test_batch_result_with_rendered_thumbnails(tmp_path):
    pytest.importorskip("vtk", reason="thumbnails need VTK (the cad extra)")
    pytest.importorskip("pymeshlab", reason="the clean job needs pymeshlab (the mesh extra)")
    from wfbridge.converters.batch import run_batch

    src = tmp_path / "in"
    src.mkdir()
    for f in ("cube-materials.obj", "master.mtl"):
        shutil.copy(SPEC / f, src / f)
    shutil.copy(DIAG / "402-loop-gap.obj", src / "gap.obj")
    res = run_batch("clean", [str(src)], str(tmp_path / "out"), jobs=1,
                    report_path=str(tmp_path / "report.json"))
    s = html_report(str(tmp_path / "report.json"), tmp_path / "report.html")
    text = (tmp_path / "report.html").read_text()
    page = _Page()
    page.feed(text)
    assert page.rows == len(res.outcomes) == 2
    # before and after of the cube, before of the failed file (nothing after it)
    assert s.thumbnails == 3 == text.count('src="data:image/png;base64,')
    assert "no output" in text
    assert "remove_duplicate_vertices" in text     # clean-up per-step changes


# --------------------------------------------------------------------------- browser


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


class _DevTools:
    """Chromium's DevTools protocol over --remote-debugging-pipe."""

    def __init__(self, exe: str, workdir: Path):
        cmd_r, self._cmd_w = os.pipe()
        self._ev_r, ev_w = os.pipe()

        def fds():  # the pipe ends may be numbered 3 or 4 already: move them away first
            a = fcntl.fcntl(cmd_r, fcntl.F_DUPFD, 10)
            b = fcntl.fcntl(ev_w, fcntl.F_DUPFD, 10)
            os.dup2(a, 3)
            os.dup2(b, 4)

        self.proc = subprocess.Popen(
            [exe, "--headless", "--no-sandbox", "--disable-gpu", "--remote-debugging-pipe",
             "--no-first-run", f"--user-data-dir={workdir}", "about:blank"],
            preexec_fn=fds, close_fds=False, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL)
        os.close(cmd_r)
        os.close(ev_w)
        self._buf = b""
        self._id = 0
        self.events: list[dict] = []
        self.session: str | None = None

    def _read(self, timeout: float) -> dict | None:
        end = time.monotonic() + timeout
        while b"\0" not in self._buf:
            left = end - time.monotonic()
            if left <= 0 or not select.select([self._ev_r], [], [], left)[0]:
                return None
            chunk = os.read(self._ev_r, 1 << 16)
            if not chunk:
                return None
            self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)

    def call(self, method: str, timeout: float = 30.0, **params) -> dict:
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params}
        if self.session and not method.startswith("Target."):
            msg["sessionId"] = self.session
        os.write(self._cmd_w, json.dumps(msg).encode() + b"\0")
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            reply = self._read(end - time.monotonic())
            if reply is None:
                break
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)
        raise TimeoutError(f"no answer to {method}")

    def wait_event(self, method: str, timeout: float = 30.0) -> dict:
        for ev in self.events:
            if ev.get("method") == method:
                return ev
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            ev = self._read(end - time.monotonic())
            if ev is None:
                break
            self.events.append(ev)
            if ev.get("method") == method:
                return ev
        raise TimeoutError(f"no {method}")

    def js(self, expression: str):
        res = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in res:
            raise RuntimeError(res["exceptionDetails"])
        return res["result"].get("value")

    def errors(self) -> list[dict]:
        out = []
        for ev in self.events:
            m = ev.get("method")
            if m == "Runtime.exceptionThrown":
                out.append(ev)
            elif m == "Runtime.consoleAPICalled" and ev["params"].get("type") in ("error",
                                                                                   "assert"):
                out.append(ev)
            elif m == "Log.entryAdded" and ev["params"]["entry"].get("level") == "error":
                out.append(ev)
        return out

    def close(self) -> None:
        try:
            self.call("Browser.close", timeout=5)
        except (TimeoutError, RuntimeError, OSError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._cmd_w)
        os.close(self._ev_r)


@pytest.fixture
def browser(tmp_path):
    exe = _chromium()
    if exe is None:
        pytest.skip("headless browser test: Chromium is not installed "
                    "(Debian: apt-get install -y chromium)")
    dt = _DevTools(exe, tmp_path / "profile")
    try:
        target = dt.call("Target.createTarget", url="about:blank")["targetId"]
        dt.session = dt.call("Target.attachToTarget", targetId=target,
                             flatten=True)["sessionId"]
        for domain in ("Runtime", "Log", "Page"):
            dt.call(f"{domain}.enable")
        yield dt
    finally:
        dt.close()


def _open(dt: _DevTools, url: str) -> None:
    dt.events.clear()
    dt.call("Page.navigate", url=url)
    dt.wait_event("Page.loadEventFired")
    end = time.monotonic() + 60      # a safety net: the script ends within a second
    while not dt.js("document.body && document.body.getAttribute('data-ready') === '1'"):
        assert time.monotonic() < end, "the page's script did not finish"
        time.sleep(0.05)


ORDER = "Array.from(document.querySelectorAll('#summary tbody tr')).map(r => r.dataset.n)"
VISIBLE = ("Array.from(document.querySelectorAll('#summary tbody tr'))"
           ".filter(r => !r.hidden).map(r => r.dataset.n)")


def test_page_in_headless_chromium_sorts_and_filters(browser, tmp_path):
    out = tmp_path / "report.html"
    html_report(OUTCOMES, out, thumbnails=False)
    _open(browser, out.as_uri())
    assert browser.errors() == []
    assert browser.js("document.querySelectorAll('#summary tbody tr').length") == len(OUTCOMES)
    assert browser.js("document.images.length") == 4
    assert browser.js("Array.from(document.images).every(i => i.complete && i.naturalWidth)")
    assert browser.js(ORDER) == ["1", "2", "3", "4"]
    click = "document.querySelector('#summary th[data-key=\"seconds\"]').click()"
    browser.js(click)
    assert browser.js(ORDER) == ["3", "1", "4", "2"]            # 0.0, 0.5, 1.0, 2.25
    browser.js(click)
    assert browser.js(ORDER) == ["2", "4", "1", "3"]
    browser.js("document.querySelector('#summary th[data-key=\"file\"]').click()")
    assert browser.js(ORDER) == ["2", "1", "3", "4"]            # a, b, c, d
    browser.js("var s = document.getElementById('status'); s.value = 'ok';"
               "s.dispatchEvent(new Event('change'))")
    assert browser.js(VISIBLE) == ["1", "4"]
    browser.js("var q = document.getElementById('q'); q.value = 'gap';"
               "q.dispatchEvent(new Event('input'))")
    assert browser.js(VISIBLE) == []
    assert "status=ok" in browser.js("location.hash")
    assert browser.errors() == []


def test_sorted_filtered_view_from_the_address(browser, tmp_path):
    out = tmp_path / "report.html"
    html_report(OUTCOMES, out, thumbnails=False)
    _open(browser, out.as_uri() + "#sort=errors:desc&status=failed")
    assert browser.errors() == []
    assert browser.js(ORDER)[0] == "2"
    assert browser.js(VISIBLE) == ["2"]
    assert "1 of 4 shown" in browser.js("document.getElementById('shown').textContent")


def test_failed_trim_gets_its_diagram_inline(tmp_path):
    gap = tmp_path / "gap.obj"
    shutil.copy(DIAG / "402-loop-gap.obj", gap)
    o = _outcome(str(gap), "failed", 0.1, [(21, "error", 402, "LOOP_GAP", "trim: gap")],
                 code=402)
    text, _ = html_text([o, OUTCOMES[0]], thumbnails=False)
    assert text.count("<svg") == 1 and text.count('class="diagnostic error"') == 1
    ids = [m.split('"')[1] for m in text.split(' id="')[1:]]
    assert len(ids) == len(set(ids))
    assert "<svg" not in html_text([o], thumbnails=False, trim_diagrams=False)[0]


def test_trim_diagram_in_the_browser(browser, tmp_path):
    gap = tmp_path / "gap.obj"
    shutil.copy(DIAG / "402-loop-gap.obj", gap)
    o = _outcome(str(gap), "failed", 0.1, [(21, "error", 402, "LOOP_GAP", "trim: gap")],
                 code=402)
    out = tmp_path / "report.html"
    html_report([o], out, thumbnails=False)
    _open(browser, out.as_uri())
    assert browser.errors() == []
    assert browser.js("document.querySelectorAll('svg path.loop').length") == 1
    assert "LOOP_GAP(402)" in browser.js(
        "document.querySelector('svg g.diagnostic title').textContent")
    # the marker is drawn inside the page (a real box, not collapsed)
    assert browser.js("document.querySelector('svg g.diagnostic circle')"
                      ".getBoundingClientRect().width") > 5
