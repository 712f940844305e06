"""The Makefile's notebook runner: kernel over IPC (no TCP warning), one line per notebook."""
from __future__ import annotations

import subprocess
import sys

import nbformat
import pytest

from uwm.build import papermill_runner


def _nb(path, src):
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    p = nbformat.v4.new_code_cell("X = 1", metadata={"tags": ["parameters"]})
    nb.cells = [p, nbformat.v4.new_code_cell(src)]
    nbformat.write(nb, str(path))


def _run(tmp_path, src, *params):
    _nb(tmp_path / "in.ipynb", src)
    return subprocess.run([sys.executable, "-m", "uwm.build.papermill_runner", "-k", "python3", "--cwd", str(tmp_path),
                           str(tmp_path / "in.ipynb"), str(tmp_path / "out.ipynb"), *params],
                          capture_output=True, text=True, timeout=180)


@pytest.mark.slow
def test_one_quiet_line_and_parameters(tmp_path):
    r = _run(tmp_path, "print(X + 1)", "-p", "X", "41")
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("in.ipynb") and lines[0].endswith(" s"), lines
    assert "encryption" not in r.stderr.lower()
    out = nbformat.read(str(tmp_path / "out.ipynb"), as_version=4)
    assert "42" in "".join(o.get("text", "") for c in out.cells for o in c.get("outputs", []))


@pytest.mark.slow
def test_failure_is_one_sentence(tmp_path):
    r = _run(tmp_path, "raise ValueError('bad data')")
    assert r.returncode == 1
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "failed at cell" in lines[0] and "bad data" in lines[0] and "Traceback" not in r.stderr


def test_values_are_read_as_papermill_reads_them():
    assert [papermill_runner._value(v) for v in ("True", "False", "None", "3", "0.5", "../data")] == \
        [True, False, None, 3, 0.5, "../data"]


@pytest.mark.slow
def test_a_cell_longer_than_the_timeout_fails_in_one_sentence(tmp_path):
    r = _run(tmp_path, "import time; time.sleep(30)", "--timeout", "2")
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "in.ipynb failed" in r.stderr, r.stderr
