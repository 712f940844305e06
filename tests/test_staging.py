"""All-or-nothing notebook runs (uwm.build.staging): a failed notebook changes nothing it writes."""
from __future__ import annotations

import subprocess
import sys

import nbformat
import pytest

from uwm import paths
from uwm.build import staging

pytestmark = pytest.mark.timeout(300)

PARAMS = 'PROFILE = "paper"\nRETRAIN = False\nSEEDS = None\nDATA_DIR = "../data"\nFIGURES_DIR = "../figures"\n'


def notebook(path, *cells):
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    first = nbformat.v4.new_code_cell(PARAMS)
    first.metadata["tags"] = ["parameters"]
    nb.cells = [first] + [nbformat.v4.new_code_cell(c) for c in cells]
    nbformat.write(nb, path)
    return path


WRITE = ("from pathlib import Path\nfrom uwm import paths\n"
         "Path(FIGURES_DIR, 'table_a.md').write_text('new')\n"
         "paths.README.write_text(paths.README.read_text().replace('old block', 'new block'))")


@pytest.fixture
def tree(tmp_path):
    figs = tmp_path / "figures"
    figs.mkdir()
    (figs / "table_a.md").write_text("old")
    (figs / "table_b.md").write_text("kept")
    readme = tmp_path / "README.md"
    readme.write_text("intro\nold block\n")
    return tmp_path, figs, readme


def _run(tmp_path, nb, figs, readme):
    out = subprocess.run([sys.executable, "-m", "uwm.build.staging", str(nb), str(tmp_path / "out" / "nb.ipynb"),
                          "--figures", str(figs), "--readme", str(readme), "--no-log-output",
                          "-p", "PROFILE", "paper"], capture_output=True, text=True, cwd=paths.ROOT, timeout=240)
    return out


def _ours(stderr):
    """stderr without the kernel's own start-up warnings (ipykernel's, not ours)."""
    return [ln for ln in stderr.strip().splitlines() if not ln.startswith("[IPKernelApp]")]


def _leftovers(tmp_path):
    return sorted(p.name for p in tmp_path.rglob("*") if ".tmp" in p.name or p.name.startswith(".stage-"))


def test_success_publishes_figures_and_readme_together(tree):
    tmp_path, figs, readme = tree
    nb = notebook(tmp_path / "ok.ipynb", WRITE)
    out = _run(tmp_path, nb, figs, readme)
    assert out.returncode == 0, out.stderr
    assert (figs / "table_a.md").read_text() == "new" and (figs / "table_b.md").read_text() == "kept"
    assert readme.read_text() == "intro\nnew block\n"
    assert (tmp_path / "out" / "nb.ipynb").is_file() and not _leftovers(tmp_path)


def test_failed_cell_changes_nothing_and_says_one_sentence(tree):
    tmp_path, figs, readme = tree
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "nb.tmp.ipynb").write_text("{}")  # a killed run's leftover
    nb = notebook(tmp_path / "bad.ipynb", WRITE, "raise ValueError('task is not a dict')")
    out = _run(tmp_path, nb, figs, readme)
    assert out.returncode == 1
    assert _ours(out.stderr) == [f"{nb} failed in cell In [4] `raise ValueError('task is not a dict')` (ValueError: task is not a dict); "
                                 f"{figs} and the README are unchanged."]
    assert (figs / "table_a.md").read_text() == "old" and readme.read_text() == "intro\nold block\n"
    assert sorted(p.name for p in figs.iterdir()) == ["table_a.md", "table_b.md"]
    assert not (tmp_path / "out" / "nb.ipynb").exists() and not _leftovers(tmp_path)


def test_datafile_error_is_reported_as_its_sentence(tree, tmp_path):
    _, figs, readme = tree
    data = tmp_path / "data"
    data.mkdir()
    (data / "collapse.json").write_text('{"experiment": "collapse", "rows": [1, 2], "provenance": {}, '
                                        '"profile": "paper", "seeds": [42], "config": {}, "rule": "", "sweep": []}')
    nb = notebook(tmp_path / "load.ipynb", f"from uwm import experiments\nexperiments.load('collapse', {str(data)!r})")
    out = _run(tmp_path, nb, figs, readme)
    assert out.returncode == 1
    [line] = _ours(out.stderr)
    assert "failed in cell In [3] `from uwm import experiments` (DataFileError: " in line and "collapse.json has an empty `sweep`" in line


def test_missing_notebook_is_exit_2(tmp_path):
    out = subprocess.run([sys.executable, "-m", "uwm.build.staging", str(tmp_path / "nope.ipynb"), str(tmp_path / "x.ipynb"),
                          "--figures", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and out.stderr.strip() == f"{tmp_path / 'nope.ipynb'} is not a notebook file."


def test_value_parsing_matches_papermill_cli():
    assert [staging._value(v) for v in ("True", "False", "None", "3", "0.5", "../data")] == \
        [True, False, None, 3, 0.5, "../data"]


SHOW = ("from uwm import datafile\nprint(FIGURES_DIR)\n"
        "print(datafile.display_path(Path(FIGURES_DIR) / 'table_a.md'))\nprint(paths.README)")


def test_executed_copy_names_the_published_paths_not_the_staging_folder(tree):
    """The injected parameters, papermill's record of them and what the cells printed name the
    folder the files were published to, as if the notebook had written there directly."""
    tmp_path, figs, readme = tree
    nb = notebook(tmp_path / "ok.ipynb", WRITE, SHOW)
    out = _run(tmp_path, nb, figs, readme)
    assert out.returncode == 0, out.stderr
    executed = tmp_path / "out" / "nb.ipynb"
    assert ".stage-" not in executed.read_text(encoding="utf-8")
    ex = nbformat.read(str(executed), as_version=4)
    assert ex.metadata.papermill.parameters["FIGURES_DIR"] == "figures"  # relative to the kernel's folder
    [injected] = [c for c in ex.cells if "injected-parameters" in c.metadata.get("tags", [])]
    assert 'FIGURES_DIR = "figures"' in injected.source
    assert ex.cells[-1].outputs[0].text.splitlines() == ["figures", "figures/table_a.md", str(readme.resolve())]
    assert (figs / "table_a.md").read_text() == "new" and not _leftovers(tmp_path)  # still all published


def test_published_paths_as_the_makefile_stages_them():
    """`make figures`: kernels in notebooks/, staging under build/executed/; every form a notebook
    prints (its parameter, a repository path, an absolute one) maps to the published path."""
    stage = paths.ROOT / "build" / "executed" / ".stage-10_claim_audit"
    mapping = staging.published_paths([(stage / "figures", paths.FIGURES), (stage / "README.md", paths.ROOT / "README.md")],
                                      paths.NOTEBOOKS)
    assert mapping["../build/executed/.stage-10_claim_audit/figures"] == "../figures"
    assert mapping["build/executed/.stage-10_claim_audit/figures"] == "figures"
    assert list(mapping) == sorted(mapping, key=len, reverse=True)  # "../build/…" before its tail "build/…"
    printed = ("Wrote `build/executed/.stage-10_claim_audit/figures/claims.md`, "
               "`build/executed/.stage-10_claim_audit/README.md`.")
    assert staging._swap(printed, mapping) == "Wrote `figures/claims.md`, `README.md`."
    assert staging._swap('FIGURES_DIR = "../build/executed/.stage-10_claim_audit/figures"\n', mapping) == \
        'FIGURES_DIR = "../figures"\n'


def test_unstage_rewrites_text_only(tmp_path):
    nb = nbformat.v4.new_notebook()
    nb.metadata["papermill"] = {"parameters": {"FIGURES_DIR": "st/figures", "PROFILE": "paper"}}
    inj = nbformat.v4.new_code_cell('FIGURES_DIR = "st/figures"\n', metadata={"tags": ["injected-parameters"]})
    own = nbformat.v4.new_code_cell('print("st/figures is a string in the code")')
    own.outputs = [nbformat.v4.new_output("stream", name="stdout", text="wrote st/figures/a.md\n"),
                   nbformat.v4.new_output("display_data", data={"text/markdown": "`st/figures/b.md`",
                                                                "image/png": "c3QvZmlndXJlcw=="})]
    nb.cells = [inj, own]
    path = tmp_path / "nb.ipynb"
    nbformat.write(nb, str(path))
    staging.unstage(path, {"st/figures": "figures"})
    got = nbformat.read(str(path), as_version=4)
    assert got.metadata.papermill.parameters == {"FIGURES_DIR": "figures", "PROFILE": "paper"}
    assert got.cells[0].source == 'FIGURES_DIR = "figures"\n'
    assert got.cells[1].source == own.source  # the notebook's own code is what it is
    assert got.cells[1].outputs[0].text == "wrote figures/a.md\n"
    assert got.cells[1].outputs[1].data["text/markdown"] == "`figures/b.md`"
    assert got.cells[1].outputs[1].data["image/png"] == "c3QvZmlndXJlcw=="  # images untouched


def test_a_notebook_that_leaves_the_readme_alone_never_puts_old_blocks_back(tree):
    """Under `make -j2` notebook 10 publishes the README while another notebook runs; that one's
    unchanged staged copy must not overwrite it when it finishes (it did: the README's findings
    block went back to its old text after a full `make -j2 figures`)."""
    tmp_path, figs, readme = tree
    other = f"from pathlib import Path\nPath({str(readme)!r}).write_text('intro\\nblock published meanwhile\\n')"
    nb = notebook(tmp_path / "quiet.ipynb", other)
    out = _run(tmp_path, nb, figs, readme)
    assert out.returncode == 0, out.stderr
    assert readme.read_text() == "intro\nblock published meanwhile\n"
