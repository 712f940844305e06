import json

from uwm import htmlreport, style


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
    assert "<caption>A &amp; B</caption>" in page and "<th>R² &lt;b&gt;</th>" in page
    assert "<td>0.9 ± 0.1</td>" in page
    assert "<pre>not a table &lt;script&gt;</pre>" in page
    assert 'href="../../figures/tab1.tex"' in page
    assert str(tmp_path) not in page  # opens from disk wherever the folder is moved


def test_index_when_empty(tmp_path):
    page = htmlreport.build_index(tmp_path / "e", tmp_path / "r", tmp_path / "f").read_text()
    assert "make figures" in page and "No figures yet" in page
