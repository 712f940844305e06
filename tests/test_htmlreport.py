import json
import re

from uwm import style
from uwm.build import htmlreport


def executed_nb(path, params, exception=False):
    nb = {"cells": [], "nbformat": 4, "nbformat_minor": 5,
          "metadata": {"papermill": {"parameters": params, "exception": exception}}}
    path.write_text(json.dumps(nb))


def test_index_links_everything_relative(tmp_path):
    ex, rep, figs = tmp_path / "build/executed", tmp_path / "build/report", tmp_path / "figures"
    for d in (ex, rep, figs):
        d.mkdir(parents=True)
    executed_nb(ex / "00_theorem_check.ipynb", {"PROFILE": "paper"})
    executed_nb(ex / "02_collapse.ipynb", {"PROFILE": "paper"}, exception=True)
    (ex / "03_x.ipynb.tmp.ipynb").write_text("{}")  # a failed run's leftover: not listed
    (rep / "00_theorem_check.html").write_text("<html></html>")
    (figs / "fig1 orbit.png").write_bytes(b"\x89PNG")
    (figs / "fig1 orbit.pdf").write_bytes(b"%PDF")
    (figs / "fig3.pdf").write_bytes(b"%PDF")
    style.write_table("tab1", ["model", "R² <b>"], [["uwm", "0.9 ± 0.1"]], figs, caption="A & B")
    (figs / "odd.md").write_text("not a table <script>")

    index = htmlreport.build_index(ex, rep, figs)
    page = index.read_text()
    assert index == rep / "index.html"
    assert 'href="00_theorem_check.html"' in page
    assert 'href="../executed/00_theorem_check.ipynb"' in page
    assert "02_collapse" in page and 'class="fail"' in page
    assert ".tmp" not in page
    assert '<img src="../../figures/fig1%20orbit.png"' in page
    assert 'href="../../figures/fig1%20orbit.pdf"' in page and 'href="../../figures/fig3.pdf"' in page
    # Markdown through a real parser: the caption line bold, the pipe table a <table>, all escaped
    assert "<strong>A &amp; B</strong>" in page and "<th>R² &lt;b&gt;</th>" in page
    assert "<td>0.9 ± 0.1</td>" in page
    assert "not a table &lt;script&gt;" in page and "<script>" not in page
    assert 'href="../../figures/tab1.tex"' in page
    assert str(tmp_path) not in page  # opens from disk wherever the folder is moved


def test_escaped_pipes_and_tables_render(tmp_path):
    figs = tmp_path / "figures"
    figs.mkdir()
    style.write_table("ours_table_x", ["a|b", "R²"], [["x | y", "0.5"]], figs, caption="|numerical − closed| ok")
    html = htmlreport.table_html((figs / "ours_table_x.md").read_text())
    assert "\\|" not in html and "|numerical − closed| ok" in html
    assert "<th>a|b</th>" in html and "<td>x | y</td>" in html


def _nb(path, cells):
    path.write_text(json.dumps({"cells": cells, "nbformat": 4, "nbformat_minor": 5, "metadata": {}}))


def test_entries_are_named_by_the_notebook_sections_that_write_them(tmp_path):
    ex, rep, figs = tmp_path / "executed", tmp_path / "report", tmp_path / "figures"
    for d in (ex, rep, figs):
        d.mkdir()
    _nb(ex / "05_x.ipynb", [
        {"cell_type": "markdown", "metadata": {}, "source": "# 05 · Action binding"},
        {"cell_type": "markdown", "metadata": {}, "source": "## Fig. 2 · Action-binding evidence"},
        {"cell_type": "code", "metadata": {}, "outputs": [], "execution_count": 1,
         "source": 'pdf, png = style.save_figure(fig, "fig2_action_binding", d)'},
        {"cell_type": "markdown", "metadata": {}, "source": "## Table 1 · Action perturbation controls"},
        {"cell_type": "code", "metadata": {}, "outputs": [], "execution_count": 2,
         "source": 'style.write_table("table1_action_controls", header, rows, d, caption)'}])
    (figs / "fig2_action_binding.png").write_bytes(b"\x89PNG")
    style.write_table("table1_action_controls", ["a"], [["1"]], figs)
    page = htmlreport.build_index(ex, rep, figs).read_text()
    assert '<h3 id="fig-fig2_action_binding">Fig. 2 · Action-binding evidence</h3>' in page
    assert '<h3 id="tab-table1_action_controls">Table 1 · Action perturbation controls</h3>' in page
    assert '<a href="#fig-fig2_action_binding">Fig. 2 · Action-binding evidence</a>' in page  # contents
    assert "05 · Action binding" in page  # the notebook by its title


def test_report_is_self_contained_with_offline_mathjax(tmp_path):
    ex, figs = tmp_path / "executed", tmp_path / "figures"
    ex.mkdir(), figs.mkdir()
    _nb(ex / "00_t.ipynb", [{"cell_type": "markdown", "id": "c0", "metadata": {}, "source": "# 00 · T\n\n$\\rho$"}])
    (figs / "fig1.png").write_bytes(b"\x89PNG")
    index = htmlreport.build_report(ex, tmp_path / "report", figs)
    rep = index.parent
    assert (rep / "mathjax" / "MathJax.js").exists()
    page = (rep / "00_t.html").read_text()
    head = page.split("<body")[0]
    assert 'src="mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full,Safe,local/uwm"' in head and not re.search(r"(src|href)=\"https?:", page)
    assert 'href="index.html"' in page  # back to the index
    text = index.read_text()
    assert 'src="figures/fig1.png"' in text and 'href="notebooks/00_t.ipynb"' in text
    assert (rep / "figures" / "fig1.png").exists() and (rep / "notebooks" / "00_t.ipynb").exists()


def test_mathjax_asks_only_for_files_the_copy_ships(tmp_path):
    # Every config the URL names is in the copy, and the fonts it is set up for are there: the
    # copy ships STIX-Web only, and MathJax's defaults (TeX fonts, image fonts) fail to load
    # offline (tests/test_report_browser.py sees the requests in a browser).
    url = htmlreport.copy_mathjax(tmp_path)
    mj = tmp_path / htmlreport.MATHJAX_DIR
    configs = url.split("?config=")[1].split(",")
    assert "local/uwm" in configs
    for name in configs:
        assert (mj / "config" / f"{name}.js").exists(), name
    local = (mj / "config/local/uwm.js").read_text()
    assert local.rstrip().endswith('MathJax.Ajax.loadComplete("[MathJax]/config/local/uwm.js");')
    font = re.search(r'webFont: "([\w-]+)"', local).group(1)
    assert font == htmlreport.MATHJAX_FONT
    assert (mj / "jax/output/HTML-CSS/fonts" / font / "fontdata.js").exists()
    assert list((mj / "fonts/HTML-CSS" / font).rglob("*.woff"))
    assert "imageFont: null" in local and "availableFonts: []" in local and "about:blank" not in local.split("*/")[-1]
    assert not (mj / "jax/output/HTML-CSS/fonts/TeX").exists()  # why it has to say so
    htmlreport.copy_mathjax(tmp_path)  # a second build rewrites the config, keeps the copy
    assert (mj / "config/local/uwm.js").read_text() == local


def test_index_when_empty(tmp_path):
    page = htmlreport.build_index(tmp_path / "e", tmp_path / "r", tmp_path / "f").read_text()
    assert "make figures" in page and "No figures yet" in page
