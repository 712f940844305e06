"""The executed copies committed for reading (notebooks/executed/): complete, free of run-to-run
noise, and free of machine paths, so that `make figures` leaves git clean."""
from __future__ import annotations

import json
import re

import nbformat
import pytest

from uwm import paths
from uwm.build import reading

SOURCES = sorted(paths.NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))
COPIES = paths.NOTEBOOKS / "executed"


def _executed(tmp_path, stamp: str):
    nb = nbformat.v4.new_notebook()
    nb.metadata["papermill"] = {"start_time": stamp, "end_time": stamp, "duration": 1.5,
                                "input_path": "notebooks/x.ipynb", "output_path": str(tmp_path / "x.ipynb"),
                                "parameters": {"PROFILE": "paper"}, "environment_variables": {}}
    inj = nbformat.v4.new_code_cell("PROFILE = 'paper'", metadata={"tags": ["injected-parameters"]})
    inj["id"] = stamp[-8:].replace(":", "x")
    cell = nbformat.v4.new_code_cell("1 + 1", execution_count=1, metadata={
        "execution": {"iopub.execute_input": stamp}, "papermill": {"duration": 0.1, "start_time": stamp}})
    cell["id"] = "source-cell"  # ids of the source's cells come from the committed notebook
    cell.outputs = [nbformat.v4.new_output("execute_result", {"text/plain": "2"}, execution_count=1)]
    nb.cells = [inj, cell]
    return nb


def test_strip_makes_two_runs_byte_identical(tmp_path):
    a, b = tmp_path / "a.ipynb", tmp_path / "b.ipynb"
    nbformat.write(_executed(tmp_path, "2026-01-01T00:00:00"), str(a))
    nbformat.write(_executed(tmp_path, "2026-02-02T11:11:11"), str(b))
    ra = reading.write_reading_copy(a, tmp_path / "ra.ipynb").read_bytes()
    rb = reading.write_reading_copy(b, tmp_path / "rb.ipynb").read_bytes()
    assert ra == rb
    nb = json.loads(ra)
    assert nb["metadata"]["papermill"] == {"parameters": {"PROFILE": "paper"}}
    assert "".join(nb["cells"][1]["outputs"][0]["data"]["text/plain"]) == "2"  # outputs kept


@pytest.mark.skipif(not SOURCES, reason="no notebooks yet")
def test_every_notebook_has_a_committed_reading_copy():
    missing = [p.name for p in SOURCES if not (COPIES / p.name).exists()]
    assert not missing, f"run `make figures` and commit notebooks/executed/: missing {missing}"


@pytest.mark.parametrize("path", sorted(COPIES.glob("*.ipynb")), ids=lambda p: p.stem)
def test_reading_copies_are_clean_and_have_outputs(path):
    text = path.read_text(encoding="utf-8")
    nb = json.loads(text)
    assert any(c.get("outputs") for c in nb["cells"] if c["cell_type"] == "code"), "no outputs"
    assert set(nb["metadata"].get("papermill", {})) <= {"parameters"}
    assert not re.search(r'"(start_time|end_time|duration|iopub\.[a-z_.]+)"', text)
    assert str(paths.ROOT) not in text and "/tmp/" not in text, "a machine path in the reading copy"
    assert not any(o.get("name") == "stderr" for c in nb["cells"] for o in c.get("outputs", [])), \
        "a warning leaked into the notebook"
    assert nb["metadata"]["papermill"].get("parameters", {}).get("PROFILE") == "paper"
