"""Notebook checks: static rules for every notebook, then one smoke run of the whole sequence.

The smoke run is a single test (so pytest-xdist keeps it on one worker): 07 audits the smoke
data that 00-06 write, so the notebooks run once, in order, into a tmp dir. It starts from an
empty data folder, so the first notebook still runs the validation experiments (the search and
the tying check) before its own; their trained runs and the search's study come from the run
cache the whole test session shares (conftest's smoke validation), not from a second training.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess

import pytest

from uwm import paths

NOTEBOOKS = sorted(paths.NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))
PARAMETERS = {"PROFILE", "RETRAIN", "SEEDS", "DATA_DIR", "FIGURES_DIR"}
CELL_TIMEOUT_S = 600
NO_NOTEBOOKS = pytest.mark.skip(reason="no notebooks/NN_*.ipynb yet")
# Logic belongs in uwm/, notebooks only call it.
DEFINITION = re.compile(r"^\s*(async\s+def|def|class)\s|^\s*lambda\b|^\s*[\w.]+\s*=\s*lambda\b")

nb_params = [pytest.param(p, id=p.stem) for p in NOTEBOOKS] or [pytest.param(None, marks=NO_NOTEBOOKS)]


def read(path):
    return json.loads(path.read_text(encoding="utf-8"))


def code_cells(nb):
    return [c for c in nb["cells"] if c["cell_type"] == "code"]


def source(cell):
    s = cell["source"]
    return "".join(s) if isinstance(s, list) else s


# ------------------------------------------------------------------ static checks

@pytest.mark.parametrize("path", nb_params)
def test_committed_without_outputs(path):
    nb = read(path)
    dirty = [i for i, c in enumerate(nb["cells"]) if c["cell_type"] == "code"
             and (c.get("outputs") or c.get("execution_count") is not None)]
    assert not dirty, f"cells {dirty} carry outputs: commit the notebook stripped"
    assert "papermill" not in nb["metadata"], "an executed copy was committed (papermill metadata)"
    tags = [t for c in nb["cells"] for t in c.get("metadata", {}).get("tags", [])]
    assert "injected-parameters" not in tags, "papermill's injected cell was committed"


@pytest.mark.parametrize("path", nb_params)
def test_kernelspec_is_python3(path):
    ks = read(path)["metadata"].get("kernelspec", {})
    assert ks.get("name") == "python3", f"kernelspec {ks!r}: use `jupytext --set-kernel python3`"


@pytest.mark.parametrize("path", nb_params)
def test_parameters_cell(path):
    import papermill as pm

    nb = read(path)
    tagged = [c for c in nb["cells"] if "parameters" in c.get("metadata", {}).get("tags", [])]
    assert len(tagged) == 1, f"{len(tagged)} cells tagged `parameters`, need exactly one"
    assert tagged[0]["cell_type"] == "code"
    names = set(pm.inspect_notebook(str(path)))
    assert names == PARAMETERS, f"parameters {sorted(names)} != {sorted(PARAMETERS)}"


@pytest.mark.parametrize("path", nb_params)
def test_no_definitions_in_notebook(path):
    bad = [(i, line) for i, c in enumerate(code_cells(read(path)))
           for line in source(c).splitlines() if DEFINITION.match(line)]
    assert not bad, f"define functions in uwm/, not in the notebook: {bad}"


@pytest.mark.skipif(shutil.which("make") is None, reason="GNU make not installed")
@pytest.mark.parametrize("target", ["figures", "smoke"])
def test_make_dry_run_lists_every_notebook(target):
    if not NOTEBOOKS:
        pytest.skip("no notebooks/NN_*.ipynb yet")
    # -B: list every step even when build/ is up to date; -n: run nothing.
    env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}
    out = subprocess.run(["make", "-n", "-B", "--no-print-directory", target], cwd=paths.ROOT,
                         capture_output=True, text=True, timeout=60, env=env)
    assert out.returncode == 0, out.stderr
    for nb in NOTEBOOKS:
        assert f"notebooks/{nb.name}" in out.stdout, f"`make -n {target}` skips {nb.name}"
    runs = [ln for ln in out.stdout.splitlines() if "uwm.staging" in ln]  # papermill, staged
    assert len(runs) == len(NOTEBOOKS)
    assert "uwm run" not in out.stdout, f"`make {target}` must never chain to training"
    if target == "smoke":
        assert all("DATA_DIR ../build/smoke/data" in ln and "RETRAIN True" in ln for ln in runs)
    else:
        assert all("RETRAIN False" in ln and "PROFILE paper" in ln for ln in runs)


# ------------------------------------------------------------------ smoke execution

def _snapshot():
    """Hashes of everything the smoke run must leave alone."""
    files = [paths.README, *sorted(paths.DATA.rglob("*")), *sorted(paths.FIGURES.rglob("*"))]
    return {str(f.relative_to(paths.ROOT)): hashlib.sha256(f.read_bytes()).hexdigest()
            for f in files if f.is_file()}


@pytest.mark.notebook
@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_notebooks_smoke(tmp_path, monkeypatch, smoke_validation_runs):
    if not NOTEBOOKS:
        pytest.skip("no notebooks/NN_*.ipynb yet")
    import papermill as pm

    from uwm import papermill_runner

    monkeypatch.setenv("TQDM_DISABLE", "1")  # the kernels inherit the environment
    monkeypatch.setenv("UWM_RUNS", str(smoke_validation_runs))  # never the paper-profile run cache
    data, figures, executed = tmp_path / "data", tmp_path / "figures", tmp_path / "executed"
    for d in (data, figures, executed):
        d.mkdir()
    reference = paths.DATA / "paper_reported.json"  # committed; the audit compares against it
    if reference.exists():
        shutil.copy(reference, data / reference.name)
    before = _snapshot()

    failures = []
    for nb in NOTEBOOKS:  # sorted: 07 runs last and reads the others' smoke data
        try:  # the Makefile's runner: the kernel over IPC, the executed copy written once
            papermill_runner.run(nb, executed / nb.name, {"PROFILE": "smoke", "RETRAIN": True,
                                                          "DATA_DIR": str(data), "FIGURES_DIR": str(figures)},
                                 cwd=str(paths.NOTEBOOKS), execution_timeout=CELL_TIMEOUT_S)
        except pm.PapermillExecutionError as e:
            failures.append(f"{nb.name}: cell {e.cell_index}: {e.ename}: {e.evalue}")
        except Exception as e:  # kernel death, timeout, bad notebook JSON
            failures.append(f"{nb.name}: {type(e).__name__}: {e}")

    assert not failures, "notebooks failed (executed copies in %s):\n  %s" % (executed, "\n  ".join(failures))
    assert _snapshot() == before, "the smoke run wrote into data/, figures/ or README.md"
    written = sorted(p.name for p in data.glob("*.json"))
    assert written, "the smoke run wrote no data files"
    # the folder started empty: the first notebook ran the validation experiments itself
    assert {"lstm_tuning.json", "protocol_validation.json"} <= set(written), written
    for name in ("collapse", "action_binding"):  # the implementation check is made where the runs are
        check = json.loads((data / f"{name}.json").read_text(encoding="utf-8"))["checks"]["stop_gradient"]
        assert check["ok"] is True and check["n_models"] >= 1, (name, check)
    assert json.loads((data / "action_binding.json").read_text(encoding="utf-8"))["config"]["actions"]
