"""`build/report/`: every executed notebook as HTML, and an index of every figure and table.

Markdown goes through markdown-it-py (CommonMark + tables), pages through the jinja2 templates
in `uwm/build/templates/`, and MathJax is copied next to the pages, so the report renders with no
network. Every link is relative to the report folder: the folder can be moved or zipped.
Each figure and table is named by the heading of the notebook section that writes it (the
paper's number and caption, "Fig. S2 · Collapse diagnostic on held-out data"), found in the
executed notebooks rather than typed here. Usage (the Makefile's `html` target):

    python -m uwm.build.htmlreport --executed build/executed --report build/report --figures figures
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import re
import shutil
from pathlib import Path
from urllib.parse import quote

import jinja2
from markdown_it import MarkdownIt

from ..provenance import atomic_write_text

log = logging.getLogger(__name__)

TEMPLATES = Path(__file__).with_name("templates")
MATHJAX_DIR = "mathjax"
# jupyter-server-mathjax ships the classic notebook's trimmed MathJax 2: the HTML-CSS output inside
# the combined config below (no CommonHTML, so not nbconvert's default TeX-AMS_CHTML-full, and no
# SVG jax) and a single web font, STIX-Web. Its defaults ask for the TeX fonts it lacks, so
# `local/uwm` (templates/mathjax_local.js.j2, written into the copy) points it at STIX-Web.
MATHJAX_FONT = "STIX-Web"
MATHJAX_LOCAL_CONFIG = "config/local/uwm.js"
MATHJAX_QUERY = "?config=TeX-AMS-MML_HTMLorMML-full,Safe,local/uwm"
_FIGURE_EXT = (".png", ".pdf", ".svg")
_WRITES = re.compile(r"""(?:save_figure\(\s*\w+\s*,|(?:write|show)_table\()\s*["']([\w.-]+)["']""")
_HEADING = re.compile(r"^#{1,3}\s+(.+?)\s*$", re.M)


class ReportError(Exception):
    """Something the report cannot be built without: one sentence for the user."""


def markdown() -> MarkdownIt:
    return MarkdownIt("commonmark", {"html": False}).enable("table")


def _href(target: Path, base: Path) -> str:
    return quote(Path(os.path.relpath(target, base)).as_posix())


def table_html(md: str) -> str:
    """One of our Markdown tables (bold caption line, then a pipe table) as HTML."""
    return markdown().render(md)


def executed_notebooks(executed_dir: Path) -> list[Path]:
    # Skip papermill's temp outputs (kept after a failed run for debugging).
    return sorted(p for p in Path(executed_dir).glob("*.ipynb") if ".tmp" not in p.name)


def _read_nb(path: Path) -> dict:
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def _notebook_info(nb: dict) -> tuple[dict, bool]:
    """(papermill parameters, failed?) of an executed notebook."""
    pm = (nb.get("metadata") or {}).get("papermill") or {}
    return dict(pm.get("parameters") or {}), bool(pm.get("exception"))


def _source(cell) -> str:
    s = cell.get("source", "")
    return "".join(s) if isinstance(s, list) else str(s)


def notebook_title(nb: dict, fallback: str) -> str:
    """The notebook's first heading ("02 · Collapse — Fig. S2, Table S1")."""
    for cell in nb.get("cells", []):
        if cell.get("cell_type") == "markdown":
            m = _HEADING.search(_source(cell))
            if m:
                return m.group(1)
    return fallback


def written_files(nb: dict) -> dict[str, str]:
    """{figure or table stem: heading of the section whose code writes it}."""
    out, heading = {}, ""
    for cell in nb.get("cells", []):
        src = _source(cell)
        if cell.get("cell_type") == "markdown":
            found = _HEADING.findall(src)
            heading = found[-1] if found else heading
        elif cell.get("cell_type") == "code":
            for stem in _WRITES.findall(src):
                out.setdefault(stem, heading)
    return out


def copy_mathjax(report_dir: Path) -> str:
    """Copy MathJax (from the jupyter-server-mathjax package) into the report, set up for the one
    font it ships (`local/uwm`); its URL."""
    try:
        import jupyter_server_mathjax
    except ImportError:
        raise ReportError("MathJax is not installed (package jupyter-server-mathjax); "
                          "run `make setup` to install requirements.lock")
    src = Path(jupyter_server_mathjax.__file__).with_name("static")
    font = [src / "jax/output/HTML-CSS/fonts" / MATHJAX_FONT / "fontdata.js", src / "fonts/HTML-CSS" / MATHJAX_FONT]
    if not all(f.exists() for f in font):
        raise ReportError(f"the MathJax of jupyter-server-mathjax ({src}) lacks its {MATHJAX_FONT} font, the only "
                          "one the report is set up for; reinstall requirements.lock with `make setup`")
    dst = Path(report_dir) / MATHJAX_DIR
    if not (dst / "MathJax.js").exists():
        shutil.copytree(src, dst, dirs_exist_ok=True)
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), autoescape=False,
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True)
    (dst / MATHJAX_LOCAL_CONFIG).parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(dst / MATHJAX_LOCAL_CONFIG, env.get_template("mathjax_local.js.j2").render(web_font=MATHJAX_FONT))
    return f"{MATHJAX_DIR}/MathJax.js{MATHJAX_QUERY}"


def render_notebook(nb_path: Path, report_dir: Path, mathjax_url: str) -> Path:
    """`report_dir/STEM.html`: the lab template with a link back to the index."""
    from nbconvert import HTMLExporter
    import nbformat

    quiet = logging.getLogger("uwm.build.htmlreport.nbconvert")
    quiet.setLevel(logging.ERROR)  # its per-page notes (e.g. images without alt text) are not news
    exporter = HTMLExporter(template_name="uwm_lab", extra_template_basedirs=[str(TEMPLATES / "nbconvert")],
                            mathjax_url=mathjax_url, log=quiet)
    body, _ = exporter.from_notebook_node(nbformat.read(str(nb_path), as_version=4),
                                          resources={"uwm_index_href": "index.html"})
    return atomic_write_text(Path(report_dir) / f"{Path(nb_path).stem}.html", body)


def _files(stem: str, figures_dir: Path, report_dir: Path, exts) -> list[dict]:
    return [{"ext": ext[1:].upper() if ext != ".tex" else "LaTeX", "href": _href(figures_dir / f"{stem}{ext}", report_dir)}
            for ext in exts if (figures_dir / f"{stem}{ext}").exists()]


def build_index(executed_dir: str | os.PathLike, report_dir: str | os.PathLike,
                figures_dir: str | os.PathLike, title: str = "uwm: notebooks, figures and tables",
                mathjax_url: str | None = None) -> Path:
    """Write `report_dir/index.html` and return its path."""
    executed_dir, report_dir, figures_dir = Path(executed_dir), Path(report_dir), Path(figures_dir)
    report_dir.mkdir(parents=True, exist_ok=True)

    notebooks, section_of, source_of = [], {}, {}
    for path in executed_notebooks(executed_dir):
        nb = _read_nb(path)
        params, failed = _notebook_info(nb)
        page = report_dir / f"{path.stem}.html"
        entry = {"title": notebook_title(nb, path.stem), "ipynb": _href(path, report_dir),
                 "page": _href(page, report_dir) if page.exists() else None, "failed": failed,
                 "params": ", ".join(f"{k}={v!r}" for k, v in params.items())}
        notebooks.append(entry)
        for stem, heading in written_files(nb).items():
            section_of.setdefault(stem, heading)
            source_of.setdefault(stem, {"title": entry["title"], "href": entry["page"] or entry["ipynb"]})

    md = markdown()
    stems = sorted({p.stem for p in figures_dir.glob("*")
                    if p.suffix in {*_FIGURE_EXT, ".md", ".tex"} and p.stem != "claims"})
    figures, tables = [], []
    for s in stems:
        base = {"stem": s, "title": section_of.get(s) or s, "notebook": source_of.get(s)}
        if any((figures_dir / f"{s}{ext}").exists() for ext in _FIGURE_EXT):
            png = figures_dir / f"{s}.png"
            figures.append({**base, "anchor": f"fig-{s}", "png": _href(png, report_dir) if png.exists() else None,
                            "files": _files(s, figures_dir, report_dir, (".pdf", ".png", ".svg"))})
        elif (figures_dir / f"{s}.md").exists():
            tables.append({**base, "anchor": f"tab-{s}",
                           "html": md.render((figures_dir / f"{s}.md").read_text(encoding="utf-8")),
                           "files": _files(s, figures_dir, report_dir, (".md", ".tex"))})
    claims = figures_dir / "claims.md"
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), autoescape=True,
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True)
    page = env.get_template("index.html.j2").render(
        title=title, notebooks=notebooks, figures=figures, tables=tables, mathjax_url=mathjax_url,
        claims=md.render(claims.read_text(encoding="utf-8")) if claims.exists() else "")
    return atomic_write_text(report_dir / "index.html", page)


def _copy_fresh(files, dst: Path) -> Path:
    """`dst` holding exactly copies of `files` (stale copies from an earlier build removed)."""
    if dst.exists():
        shutil.rmtree(dst)
    dst.mkdir(parents=True)
    for f in files:
        shutil.copy2(f, dst / f.name)
    return dst


def build_report(executed_dir, report_dir, figures_dir) -> Path:
    """A self-contained report folder: MathJax, copies of the figures and of the executed
    notebooks, every notebook's page, then the index; the index's path. Nothing links outside
    the folder, so it survives being moved, copied or zipped."""
    report_dir = Path(report_dir)
    report_dir.mkdir(parents=True, exist_ok=True)
    url = copy_mathjax(report_dir)
    figs = _copy_fresh(sorted(p for p in Path(figures_dir).glob("*")
                              if p.suffix in {*_FIGURE_EXT, ".md", ".tex", ".json"}), report_dir / "figures")
    nbs = _copy_fresh(executed_notebooks(Path(executed_dir)), report_dir / "notebooks")
    for nb in executed_notebooks(nbs):
        log.debug("html %s", render_notebook(nb, report_dir, url))
    return build_index(nbs, report_dir, figs, mathjax_url=url)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--executed", default="build/executed")
    ap.add_argument("--report", default="build/report")
    ap.add_argument("--figures", default="figures")
    ap.add_argument("-v", "--verbose", action="store_true", help="one line per page written")
    ap.add_argument("-q", "--quiet", action="store_true", help="errors only")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    log.setLevel(logging.DEBUG if args.verbose else logging.WARNING if args.quiet else logging.INFO)
    try:
        index = build_report(args.executed, args.report, args.figures)
    except ReportError as e:
        log.error("error: %s", e)
        return 2
    log.info("report: %s", index)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
