"""The HTML report in a real browser (headless Chromium, network off), moved to another folder
first as a user would: maths typeset with no MathJax message or error box, no request for a
file the report folder lacks, tables rendered, links working, no console message.

Chromium is driven through the DevTools protocol over a pipe (`--remote-debugging-pipe`,
stdlib only), so every request the page makes is seen, not only the DOM at the end: a missing
font file or MathJax component fails the test even when MathJax recovers from it.

Skipped, with the install hint, when no Chromium is installed (Debian or Ubuntu:
`apt-get install chromium`), unless UWM_REQUIRE_BROWSER=1 (set by `.ci/run`): then a missing
Chromium is a failure, so CI never passes without opening the report.

Fast: the report is built from two of the committed executed notebooks (notebooks/executed/:
00 has the maths, 05 the most tables) and the committed figures/, without running a kernel.
"""
from __future__ import annotations

import fcntl
import json
import os
import re
import select
import shutil
import subprocess
import time
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

from uwm import paths
from uwm.build import htmlreport

CHROMIUM = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
                 if shutil.which(n)), None)
READING = paths.NOTEBOOKS / "executed"
PAGES = ("00_theorem_check", "05_action_binding")
REQUIRE = os.environ.get("UWM_REQUIRE_BROWSER", "") not in ("", "0")
INSTALL_HINT = "no Chromium on this machine (Debian/Ubuntu: apt-get install chromium)"

if CHROMIUM is None and REQUIRE:
    pytest.fail(f"UWM_REQUIRE_BROWSER is set but there is {INSTALL_HINT}", pytrace=False)

pytestmark = [
    pytest.mark.skipif(CHROMIUM is None, reason=INSTALL_HINT),
    pytest.mark.skipif(not all((READING / f"{p}.ipynb").exists() for p in PAGES),
                       reason="no executed notebooks in notebooks/executed/ (make figures)"),
]

# What MathJax 2 says when it cannot load a file or typeset a formula; its messages come and go
# (a load failure shows for two seconds), so every text the page ever shows is recorded.
MATHJAX_TROUBLE = re.compile(r"failed to load|math processing error|math input error", re.I)
_WATCH_TEXT = r"""
window.__uwmSeen = [];
new MutationObserver(function (records) {
  records.forEach(function (r) {
    var nodes = r.type === "characterData" ? [r.target] : Array.prototype.slice.call(r.addedNodes);
    nodes.forEach(function (n) {
      var t = n.textContent || "";
      if (/failed to load|math processing error|math input error/i.test(t)) window.__uwmSeen.push(t.slice(0, 300));
    });
  });
}).observe(document, {childList: true, subtree: true, characterData: true});
"""
# Resolves once MathJax has finished everything queued at startup (the first typeset included).
_MATHJAX_DONE = r"""
new Promise(function (resolve) {
  var t0 = Date.now();
  (function poll() {
    if (window.MathJax && MathJax.Hub && MathJax.Hub.Register) {
      MathJax.Hub.Register.StartupHook("End", function () { MathJax.Hub.Queue(function () { resolve("done"); }); });
    } else if (!document.querySelector("script[src*='MathJax.js']")) { resolve("no MathJax");
    } else if (Date.now() - t0 > %d) { resolve("MathJax did not start");
    } else { setTimeout(poll, 50); }
  })();
})
"""
# MathJax 2's error boxes in the typeset page: a TeX error (an merror, shown by the noErrors
# extension as its source in a box), an undefined macro (noUndefined: its name in red), a
# processing error (MathJax_Error); and the TeX of every formula MathJax flagged (texError).
_ERROR_BOX = re.compile(r"""<merror\b|class="[^"]*\b(noError|MathJax_Error|merror)\b|<mtext mathcolor="red">\\""")
_TEX_ERRORS = """(window.MathJax && MathJax.Hub && MathJax.Hub.getAllJax ? MathJax.Hub.getAllJax() : [])
  .filter(function (j) { return j.texError; }).map(function (j) { return j.originalText; })"""


class DevToolsError(Exception):
    pass


class Browser:
    """Headless Chromium over the DevTools protocol on a pipe: one page, every event kept."""

    def __init__(self, profile: Path, timeout: float = 90.0):
        self.timeout, self.events, self._id, self._buf = timeout, [], 0, b""
        cmd_r, self._cmd_w = os.pipe()  # Chromium reads commands on its fd 3
        self._evt_r, evt_w = os.pipe()  # and writes answers and events on its fd 4
        args = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--disable-extensions", "--hide-scrollbars", "--window-size=1200,900", f"--user-data-dir={profile}",
                # network off: no proxy answers and no name resolves
                "--proxy-server=127.0.0.1:9", "--host-resolver-rules=MAP * ~NOTFOUND",
                "--remote-debugging-pipe", "about:blank"]

        def pipes_on_3_and_4():  # in the child, before exec: our pipe ends become its fds 3 and 4
            r, w = fcntl.fcntl(cmd_r, fcntl.F_DUPFD, 10), fcntl.fcntl(evt_w, fcntl.F_DUPFD, 10)
            os.dup2(r, 3), os.dup2(w, 4)  # inheritable, unlike every other fd Python opened

        self._log = open(profile.parent / f"{profile.name}.stderr", "wb")
        self.proc = subprocess.Popen(args, close_fds=False, preexec_fn=pipes_on_3_and_4, stdin=subprocess.DEVNULL,
                                     stdout=self._log, stderr=self._log)
        os.close(cmd_r), os.close(evt_w)
        target = self.send("Target.createTarget", url="about:blank")["targetId"]
        self.session = self.send("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        for domain in ("Page", "Network", "Runtime", "Log"):
            self.send(f"{domain}.enable", session=True)
        self.send("Page.addScriptToEvaluateOnNewDocument", source=_WATCH_TEXT, session=True)

    def close(self):
        try:
            self.send("Browser.close")
        except (DevToolsError, OSError):
            pass
        try:
            self.proc.wait(20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._cmd_w), os.close(self._evt_r)
        self._log.close()

    def _next(self, deadline: float) -> dict:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._evt_r], [], [], left)[0]:
                raise DevToolsError(f"Chromium did not answer within {self.timeout:.0f} s")
            chunk = os.read(self._evt_r, 1 << 20)
            if not chunk:
                raise DevToolsError(f"Chromium exited (status {self.proc.poll()})")
            self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)

    def send(self, method: str, session: bool = False, **params) -> dict:
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params}
        if session:
            msg["sessionId"] = self.session
        os.write(self._cmd_w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + self.timeout
        while True:
            got = self._next(deadline)
            if got.get("id") == self._id:
                if "error" in got:
                    raise DevToolsError(f"{method}: {got['error']}")
                return got.get("result", {})
            self.events.append(got)

    def wait_for(self, method: str):
        deadline = time.monotonic() + self.timeout
        while not any(e.get("method") == method for e in self.events):
            self.events.append(self._next(deadline))

    def evaluate(self, expression: str):
        r = self.send("Runtime.evaluate", session=True, expression=expression, awaitPromise=True, returnByValue=True)
        if "exceptionDetails" in r:
            raise DevToolsError(f"{expression[:60]}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def open(self, url: str) -> str:
        """Load `url`, wait for MathJax to finish; what MathJax did ("done", "no MathJax")."""
        self.events.clear()
        self.send("Page.navigate", session=True, url=url)
        self.wait_for("Page.loadEventFired")
        return self.evaluate(_MATHJAX_DONE % (self.timeout * 500))

    def problems(self, folder: Path) -> list[str]:
        """Everything a user would call broken: a request for a file absent from `folder` or
        outside it, a network request, a console message or exception, a MathJax message."""
        urls, bad = {}, []
        for e in self.events:
            m, p = e.get("method"), e.get("params", {})
            if m == "Network.requestWillBeSent":
                url = urls[p["requestId"]] = p["request"]["url"]
                u = urlparse(url)
                if u.scheme == "file":
                    f = Path(unquote(u.path))
                    if not f.is_relative_to(folder):
                        bad.append(f"request outside the report folder: {url}")
                    elif not f.exists():
                        bad.append(f"request for a file absent from the report: {f.relative_to(folder)}")
                elif u.scheme not in ("data", "blob", "about"):
                    bad.append(f"network request: {url}")
            elif m == "Network.loadingFailed" and not p.get("canceled"):
                bad.append(f"failed to load: {urls.get(p['requestId'], p['requestId'])} ({p.get('errorText')})")
            elif m == "Runtime.consoleAPICalled":
                bad.append("console." + p["type"] + ": " + " ".join(str(a.get("value", a.get("description", "")))
                                                                    for a in p.get("args", [])))
            elif m == "Runtime.exceptionThrown":
                d = p["exceptionDetails"]
                bad.append(f"exception: {(d.get('exception') or {}).get('description') or d.get('text')}")
            elif m == "Log.entryAdded":
                bad.append(f"log ({p['entry']['source']}): {p['entry']['text']}")
        bad += [f"MathJax said: {t}" for t in self.evaluate("window.__uwmSeen || []")]
        return list(dict.fromkeys(bad))


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    b = Browser(tmp_path_factory.mktemp("chromium") / "profile")
    yield b
    b.close()


def render(browser: Browser, page: Path, folder: Path) -> tuple[str, str]:
    """(DOM after MathJax ran, what MathJax did); fails on any problem of `Browser.problems`."""
    mathjax = browser.open(page.as_uri())
    dom = browser.evaluate("document.documentElement.outerHTML")
    problems = browser.problems(folder)
    problems += [f"TeX error in ${tex}$" for tex in browser.evaluate(_TEX_ERRORS)]
    problems += [f"MathJax error box: {m.group(0)}" for m in _ERROR_BOX.finditer(dom)]
    problems += [f"MathJax text in the page: {m.group(0)}" for m in MATHJAX_TROUBLE.finditer(parse(dom).text)]
    assert not problems, f"{page.name}, opened from {page.parent.name}/:\n" + "\n".join(problems)
    return dom, mathjax


class _Text(HTMLParser):
    """Visible text (no script, style, code or pre), ids, and every link and image source."""

    SKIP = {"script", "style", "pre", "code", "textarea"}

    def __init__(self):
        super().__init__()
        self.depth, self.text, self.ids, self.links = 0, [], set(), []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag in self.SKIP:
            self.depth += 1
        if a.get("id"):
            self.ids.add(a["id"])
        for key in ("href", "src"):
            if a.get(key) and tag in ("a", "img", "script", "link"):
                self.links.append(a[key])

    def handle_endtag(self, tag):
        if tag in self.SKIP:
            self.depth = max(0, self.depth - 1)

    def handle_data(self, data):
        if not self.depth:
            self.text.append(data)


def parse(dom: str) -> _Text:
    p = _Text()
    p.feed(dom)
    p.text = "".join(p.text)
    return p


def _broken_links(page: Path, parsed: _Text) -> list[str]:
    bad = []
    for link in parsed.links:
        u = urlparse(link)
        if u.scheme in ("http", "https", "data", "mailto", "javascript"):
            if u.scheme in ("http", "https"):
                bad.append(f"{link} (network)")
            continue
        if u.scheme == "file":
            bad.append(f"{link} (absolute)")
            continue
        if not u.path:  # "#anchor" on the same page
            if u.fragment and u.fragment not in parsed.ids:
                bad.append(link)
            continue
        if not (page.parent / unquote(u.path)).exists():
            bad.append(link)
    return bad


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    executed = tmp / "executed"
    executed.mkdir()
    for p in PAGES:
        shutil.copy(READING / f"{p}.ipynb", executed)
    built = tmp / "build" / "report"
    htmlreport.build_report(executed, built, paths.FIGURES)
    moved = tmp / "elsewhere" / "report"  # as a user would: links and MathJax must survive the move
    shutil.move(str(built), str(moved))
    return moved


def test_index_renders_tables_toc_and_links(report, browser):
    page = report / "index.html"
    dom, _ = render(browser, page, report)
    p = parse(dom)
    assert "<table" in dom and "<th>" in dom
    assert not re.search(r"^\s*\|.*\|\s*$", p.text, re.M), "raw Markdown table in the index"
    assert "|---" not in p.text and "**" not in p.text
    assert not _broken_links(page, p), _broken_links(page, p)
    assert "Fig. 2" in p.text and "Table 1" in p.text  # entries named by the paper's numbers
    assert 'href="#contents"' in dom and any(x.startswith("fig-") for x in p.ids)
    for nb in PAGES:
        assert f'href="{nb}.html"' in dom


@pytest.mark.parametrize("name", PAGES)
def test_notebook_page_typesets_maths_offline(report, browser, name):
    page = report / f"{name}.html"
    dom, mathjax = render(browser, page, report)
    assert mathjax == "done", mathjax
    p = parse(dom)
    assert 'href="index.html"' in dom, "no link back to the index"
    assert not _broken_links(page, p), _broken_links(page, p)
    assert not re.search(r"^\s*\|.*\|\s*$", p.text, re.M), "raw Markdown table on the page"
    if name == "00_theorem_check":
        assert dom.count('class="MathJax"') > 10, "MathJax did not typeset"
    assert "$" not in p.text, "raw $: " + p.text[max(0, p.text.find("$") - 80):p.text.find("$") + 80]
