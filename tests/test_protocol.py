"""docs/protocol.md is the package's own account of the paper; everything cites it, not an
internal document that does not ship."""
from __future__ import annotations

import re

from uwm import paths

PROTOCOL = paths.ROOT / "docs" / "protocol.md"


def _shipped():
    files = [paths.README, paths.ROOT / "CONTRIBUTING.md", *paths.NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"),
             *(paths.ROOT / "tests").glob("**/*.py"), *(paths.ROOT / "uwm").glob("**/*.py"),
             *(paths.ROOT / "docs").glob("*.md"), paths.ROOT / "Makefile", paths.DATA / "paper_reported.json"]
    return [f for f in files if f.exists()]


def _sections() -> set[str]:
    return set(re.findall(r"^#{2,3} (\d+b?)\. ", PROTOCOL.read_text(encoding="utf-8"), re.M))


def test_protocol_keeps_the_numbering():
    """Code and notebooks cite sections by number: a section is never renumbered or removed,
    and a new one is appended after the last (so 1–10 with 5b, then 11, 12, ... in order)."""
    found = re.findall(r"^#{2,3} (\d+b?)\. ", PROTOCOL.read_text(encoding="utf-8"), re.M)
    cited_since_the_first_release = ["1", "2", "3", "4", "5", "5b", "6", "7", "8", "9", "10"]
    assert found[:len(cited_since_the_first_release)] == cited_since_the_first_release
    appended = found[len(cited_since_the_first_release):]
    assert appended == [str(n) for n in range(11, 11 + len(appended))], appended


def test_nothing_cites_the_internal_spec():
    bad = [f"{f.relative_to(paths.ROOT)}: {m.group(0)}" for f in _shipped()
           for m in re.finditer(r"\bSPEC\b(?:\.md| §\w+|'s)?", f.read_text(encoding="utf-8"))
           if f.name != "test_protocol.py"]
    assert not bad, bad


def test_every_protocol_reference_exists():
    secs = _sections()
    cited = {(f.name, m.group(1)) for f in _shipped() for m in re.finditer(r"protocol §(\d+b?)", f.read_text(encoding="utf-8"))}
    assert cited, "nothing cites the protocol"
    assert all(s in secs for _, s in cited), sorted(x for x in cited if x[1] not in secs)
