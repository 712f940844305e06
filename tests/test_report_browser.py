"""The HTML report in a real browser (headless Chromium, network off): maths typeset, tables
rendered, links working, no console message. Skipped, with the reason, when no Chromium is
installed (Debian or Ubuntu: `apt-get install chromium`).

Fast: the report is built from two of the committed executed notebooks (notebooks/executed/:
00 has the maths, 05 the most tables) and the committed figures/, without running a kernel.
"""
from __future__ import annotations

import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

from uwm import htmlreport, paths

CHROMIUM = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
                 if shutil.which(n)), None)
READING = paths.NOTEBOOKS / "executed"
PAGES = ("00_theorem_check", "05_action_binding")

pytestmark = [
    pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine (Debian/Ubuntu: apt-get install chromium)"),
    pytest.mark.skipif(not all((READING / f"{p}.ipynb").exists() for p in PAGES),
                       reason="no executed notebooks in notebooks/executed/ (make figures)"),
]


def render(url: str, tmp_path: Path) -> tuple[str, list[str]]:
    """(DOM after scripts ran, console messages) of `url`; every network request is refused."""
    profile = tmp_path / f"profile-{abs(hash(url))}"
    profile.mkdir()
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={profile}",
           # network off: no proxy answers and no name resolves
           "--proxy-server=127.0.0.1:9", "--host-resolver-rules=MAP * ~NOTFOUND",
           "--enable-logging=stderr", "--log-level=0", "--virtual-time-budget=20000", "--dump-dom", url]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    console = [ln for ln in r.stderr.splitlines() if ":CONSOLE" in ln]
    return r.stdout, console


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
    moved = tmp / "elsewhere" / "report"  # links must survive moving the folder
    shutil.move(str(built), str(moved))
    return moved


def test_index_renders_tables_toc_and_links(report, tmp_path):
    page = report / "index.html"
    dom, console = render(page.as_uri(), tmp_path)
    assert not console, "console messages:\n" + "\n".join(console)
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
def test_notebook_page_typesets_maths_offline(report, tmp_path, name):
    page = report / f"{name}.html"
    dom, console = render(page.as_uri(), tmp_path)
    assert not console, "console messages:\n" + "\n".join(console)
    p = parse(dom)
    assert 'href="index.html"' in dom, "no link back to the index"
    assert not _broken_links(page, p), _broken_links(page, p)
    assert not re.search(r"^\s*\|.*\|\s*$", p.text, re.M), "raw Markdown table on the page"
    if name == "00_theorem_check":
        assert dom.count('class="MathJax"') > 10, "MathJax did not typeset"
    assert "$" not in p.text, "raw $: " + p.text[max(0, p.text.find("$") - 80):p.text.find("$") + 80]
